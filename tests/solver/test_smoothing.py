"""Powertrain smoothing (`smoothing`, m/s): exact at 0, converges to the exact force as it shrinks, C1 in speed,
finite gradients at the corners it rounds (torque-curve points, shift points, rev limits)."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver
from solver._powertrain import _soft_max, shift_blend_width
from tests.solver.reference import simple_vehicle

# Three gears, torque-curve points at 100, 400, 800 and 1200 rad/s; first gear's limit (12.5 m/s) is a shift at
# the limiter (second gear pulls less there), the others cross below it.
VEHICLE = simple_vehicle(gear_ratios=(3.0, 2.0, 1.5), torque=(100.0, 120.0, 110.0, 80.0))
CURVES = solver.gear_curves(VEHICLE)
SPEEDS = jnp.linspace(float(jnp.min(CURVES.speed)), float(jnp.max(CURVES.speed)), 4001)  # m/s, first to top gear


def exact_force(speed):
    return solver.best_gear(CURVES, speed)[0]


def smooth_force(speed, s):
    return solver.best_gear(CURVES, speed, s)[0]


def test_zero_is_the_exact_model():
    """smoothing=0 is the unchanged code path: the same table and the same lap, bit for bit."""
    np.testing.assert_array_equal(solver.tractive_table(VEHICLE, 0.0).force, solver.tractive_table(VEHICLE).force)
    np.testing.assert_array_equal(smooth_force(SPEEDS, 0.0), exact_force(SPEEDS))


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_bad_smoothing_is_a_value_error(bad):
    with pytest.raises(ValueError, match="smoothing"):
        solver.tractive_table(VEHICLE, bad)


def test_force_converges_to_the_exact_one():
    """The mean difference from the exact force falls monotonically, and in proportion, as smoothing -> 0;
    points further than the smoothing from every corner, where one gear leads by more than the soft maximum's
    width, are exact."""
    exact = np.asarray(exact_force(SPEEDS))
    errors = []
    for s in (1.0, 0.3, 0.1, 0.03, 0.01):
        diff = np.abs(np.asarray(smooth_force(SPEEDS, s)) - exact)
        errors.append(diff.mean())
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-2 * errors[0]
    # Far from every knot (in every gear) and every gear's limit, one gear pulls clearly: exact.
    s = 0.1
    corners = np.asarray(CURVES.speed).ravel()
    far = np.min(np.abs(np.asarray(SPEEDS)[:, None] - corners[None, :]), axis=1) > s
    per_gear = np.sort(np.asarray(solver.gear_forces(CURVES, SPEEDS)), axis=0)
    clear = (per_gear[-1] - per_gear[-2]) > float(shift_blend_width(CURVES, s))
    np.testing.assert_allclose(np.asarray(smooth_force(SPEEDS, s))[far & clear], exact[far & clear], rtol=1e-12)


def test_smoothed_force_is_c1_in_speed():
    """The exact force jumps at first gear's limit (a shift at the limiter) and its slope dF/dv jumps at every
    corner; the smoothed force and slope are continuous: they change by next to nothing across +-10 nm/s at
    every corner and every sample between first gear's lowest speed and the top speed."""
    corners = np.asarray(CURVES.speed).ravel()
    low = float(SPEEDS[0])  # first gear's lowest speed, where the force starts (the table holds it below)
    at = jnp.asarray(np.concatenate([np.asarray(SPEEDS[1:-1]), corners[(corners > low) & (corners < SPEEDS[-1])]]))
    eps = 1e-8  # m/s

    def jumps(force):
        slope = jax.vmap(jax.grad(force))
        return (
            np.max(np.abs(np.asarray(force(at + eps) - force(at - eps)))),
            np.max(np.abs(np.asarray(slope(at + eps) - slope(at - eps)))),
        )

    force_jump, slope_jump = jumps(exact_force)
    assert force_jump > 100.0 and slope_jump > 100.0  # N, N/(m/s)
    for s in (0.3, 1.0):
        force_jump, slope_jump = jumps(lambda v: smooth_force(v, s))
        assert force_jump < 1e-3 and slope_jump < 1.0, (s, force_jump, slope_jump)


def test_soft_max_bounds():
    """Exact where one gear pulls (0 where none does) or leads by the blend width or more, never below the
    maximum, at most width / 4 above it (at a tie)."""
    width = 10.0  # N
    forces = jnp.asarray([[0.0, 500.0, 300.0, 200.0, 96.0, 50.0], [0.0, 0.0, 300.0, 195.0, 100.0, 60.0]])
    forces = jnp.concatenate([forces, jnp.asarray([[0.0, 0.0, 0.0, 205.0, 0.0, 0.0]])])
    soft = np.asarray(_soft_max(forces, width))
    top = np.asarray(jnp.max(forces, axis=0))
    assert soft[0] == 0.0 and soft[1] == 500.0 and soft[5] == 60.0
    assert np.all(soft >= top) and np.all(soft <= top + width / 4)

    def blend(second, lead):
        w = width * second / (second + width)
        return second + (lead + w) ** 2 / (4 * w)

    np.testing.assert_allclose(soft[2:5], [blend(300.0, 0.0), blend(200.0, 5.0), blend(96.0, 4.0)], rtol=1e-14)
    assert np.all(np.isfinite(np.asarray(jax.jacfwd(lambda f: _soft_max(f, width))(forces))))


@pytest.mark.parametrize("s", [0.01, 0.3, 1.0])
def test_gradients_finite_at_the_corners(s):
    """d force / d(speed, final drive, torque) is finite exactly at torque-curve points, gear limits (the rev
    limiter of each gear, the top speed) and the table's ends, and the speed derivative is zero beyond them."""
    corners = np.asarray(CURVES.speed).ravel()
    speeds = jnp.asarray(np.concatenate([corners, corners - s / 2, corners + s / 2, [0.0, 1e-9]]))

    def force(vehicle, v):
        return solver.engine_force(vehicle, solver.tractive_table(vehicle, s), v)

    d_speed = jax.jit(jax.vmap(jax.grad(force, argnums=1), (None, 0)))(VEHICLE, speeds)
    d_vehicle = jax.jit(jax.vmap(jax.grad(force), (None, 0)))(VEHICLE, speeds)
    assert np.all(np.isfinite(np.asarray(d_speed)))
    for name in ("final_drive", "engine_torque", "engine_speed", "gear_ratios", "tyre_radius"):
        assert np.all(np.isfinite(np.asarray(getattr(d_vehicle, name)))), name


def test_table_gradient_matches_central_differences():
    """d(table force)/d(final drive) of the smoothed table equals central differences of it."""
    s = 1.0
    probe = jnp.linspace(1.0, 15.0, 57) + 0.0123  # m/s, off the table nodes (where the table has kinks)

    def force(fd):
        vehicle = eqx.tree_at(lambda v: v.final_drive, VEHICLE, fd)
        return solver.engine_force(vehicle, solver.tractive_table(vehicle, s), probe)

    fd, h = 4.0, 1e-6
    ad = np.asarray(jax.jit(jax.jacfwd(force))(fd))
    fd_diff = (np.asarray(jax.jit(force)(fd + h)) - np.asarray(jax.jit(force)(fd - h))) / (2 * h)
    np.testing.assert_allclose(ad, fd_diff, rtol=1e-5, atol=1e-4)


def test_table_interpolation_is_c1_at_the_table_speeds():
    """The exact table's slope jumps at its table speeds (its linear pieces move with the ratios); with
    smoothing each corner is rounded, so the slope is continuous there and at the interval midpoints."""
    eps = 1e-8  # m/s

    def slope_jump(s):
        table = solver.tractive_table(VEHICLE, s)
        nodes = table.speed[2:-1]
        at = jnp.concatenate([nodes, 0.5 * (nodes[1:] + nodes[:-1])])
        slope = jax.vmap(jax.grad(lambda v: solver.engine_force(VEHICLE, table, v)))
        return np.max(np.abs(np.asarray(slope(at + eps) - slope(at - eps))))

    assert slope_jump(0.0) > 100.0  # N/(m/s)
    for s in (0.01, 1.0):
        assert slope_jump(s) < 1.0, s
