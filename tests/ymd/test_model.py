"""Four-wheel steady-state model: the linear bicycle model at trim, mirror symmetry, implicit derivatives."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver._numerics
import tyre
import ymd
import ymd._chassis as ymd_chassis
import ymd._model as ymd_model

from .cars import BASE, chassis, fsae_tyre

OPTIONS = ymd.Options()
SPEED = 16.0


@pytest.fixture(scope="module")
def point_fn():
    return jax.jit(ymd.steady_state, static_argnums=4)


@pytest.fixture(scope="module")
def derivative_fn():
    return jax.jit(ymd.derivatives, static_argnums=4)


def _bicycle(car: ymd.Chassis, speed: float, model: tyre.MagicFormula, force_factor: float) -> dict:
    """Trim derivatives of the linear two-axle model from the tyre's cornering stiffness at the static loads."""
    m, length, w = BASE["mass"], BASE["wheelbase"], BASE["front_mass_fraction"]
    a, b = (1 - w) * length, w * length
    down = -0.5 * BASE["air_density"] * BASE["cl"] * BASE["frontal_area"] * speed**2
    load_f = m * ymd.G * w + BASE["front_aero_fraction"] * down
    load_r = m * ymd.G * (1 - w) + (1 - BASE["front_aero_fraction"]) * down

    def axle_stiffness(load):  # N/rad, two tyres (negative in ISO-W: Fy = C·α)
        return 2 * force_factor * tyre.forces(model, load / 2, 0.0, 0.0, 0.0, BASE["tyre_pressure_front"]).kya

    c_f, c_r = float(axle_stiffness(load_f)), float(axle_stiffness(load_r))
    den = m - (a * c_f - b * c_r) / speed**2
    day_dbeta, day_ddelta = (c_f + c_r) / den, -c_f / den
    inertia_term = (a**2 * c_f + b**2 * c_r) / speed**2
    return {
        "dAy_dbeta": day_dbeta,
        "dAy_ddelta": day_ddelta,
        "dN_dbeta": a * c_f - b * c_r + inertia_term * day_dbeta,
        "dN_ddelta": -a * c_f + inertia_term * day_ddelta,
    }


@pytest.mark.parametrize("grip_scaling", ["friction", "force"])
@pytest.mark.parametrize("speed", [8.0, 25.0])
def test_trim_derivatives_equal_the_bicycle_model(derivative_fn, grip_scaling, speed):
    # Zero camber and camber gain: at trim the tyres then only see slip (load transfer and roll are second order).
    model = fsae_tyre()
    car = chassis(model, grip_scaling, camber_front=0.0, camber_rear=0.0, camber_gain_front=0.0, camber_gain_rear=0.0)
    got = derivative_fn(car, speed, 0.0, 0.0, OPTIONS)
    factor = BASE["tyre_grip_factor"] if grip_scaling == "force" else 1.0
    want = _bicycle(car, speed, model, factor)
    for name in ymd.DERIVATIVE_NAMES:
        np.testing.assert_allclose(got[name], want[name], rtol=1e-9, err_msg=name)
    assert want["dN_dbeta"] > 0 and want["dAy_ddelta"] > 0  # a stable car; steering left accelerates left


def test_mirror_symmetry_with_an_asymmetric_tyre():
    # Shifts make one tyre asymmetric; the left tyres are its mirror image, so the car is symmetric.
    car = chassis(fsae_tyre(PHY1=0.004, PVY1=0.03, PHY2=0.002))
    steer = jnp.array([-0.12, 0.03, 0.1])
    slip = jnp.array([-0.06, 0.0, 0.025])
    grid = jax.jit(ymd.grid, static_argnums=4)
    both = grid(car, SPEED, jnp.concatenate([steer, -steer]), jnp.concatenate([slip, -slip]), OPTIONS)
    n, m = steer.shape[0], slip.shape[0]
    assert bool(jnp.all(both.converged))
    for field in ("yaw_moment", "lat_acc", "mu"):
        value = getattr(both, field)
        np.testing.assert_allclose(value[n:, m:], -value[:n, :m], rtol=1e-10, atol=1e-8, err_msg=field)
    assert abs(float(tyre.forces(car.tyre_front, 700.0, 0.0, 0.0, 0.0).fy)) > 10.0  # the tyre is asymmetric


def test_a_tyre_measured_on_the_left_is_mirrored_for_the_right_wheels():
    # TYRESIDE 'LEFT' puts the data as measured on the left wheels and its mirror image on the right ones: the car
    # an unlabelled (right-hand) tyre's explicit mirror image gives, not the one its label 'RIGHT' gives.
    asymmetric = fsae_tyre(PHY1=0.004, PVY1=0.03, PHY2=0.002)
    left, right, unlabelled = (
        chassis(dataclasses.replace(asymmetric, tyreside=side)) for side in ("LEFT", "RIGHT", "UNKNOWN")
    )
    mirrored = chassis(tyre.mirror(dataclasses.replace(asymmetric, tyreside="UNKNOWN")))
    steer = jnp.array([-0.12, 0.03, 0.1, 0.12, -0.03, -0.1])
    slip = jnp.array([-0.06, 0.0, 0.025, 0.06, 0.0, -0.025])
    grid = jax.jit(ymd.grid, static_argnums=4)
    on = {
        name: grid(car, SPEED, steer, slip, OPTIONS)
        for name, car in [("left", left), ("mirrored", mirrored), ("right", right), ("unlabelled", unlabelled)]
    }
    assert all(bool(jnp.all(out.converged)) for out in on.values())
    for field in ("yaw_moment", "lat_acc", "mu"):
        np.testing.assert_array_equal(getattr(on["left"], field), getattr(on["mirrored"], field), err_msg=field)
        np.testing.assert_array_equal(getattr(on["right"], field), getattr(on["unlabelled"], field), err_msg=field)
    assert float(jnp.max(jnp.abs(on["left"].yaw_moment - on["right"].yaw_moment))) > 1.0  # N m: the side matters


def _params(car):
    return jnp.stack(
        [car.cg_height, car.roll_stiffness_front, car.track_front, car.camber_front, car.tyre_pressure_rear,
         car.tyre_front.params["LMUY"]]
    )  # fmt: skip


def _with(car, p):
    fields = lambda c: (c.cg_height, c.roll_stiffness_front, c.track_front, c.camber_front, c.tyre_pressure_rear)  # noqa: E731
    car = eqx.tree_at(fields, car, tuple(p[:5]))
    return eqx.tree_at(lambda c: c.tyre_front.params["LMUY"], car, p[5])


def test_implicit_derivatives_match_central_differences(derivative_fn):
    car = chassis()

    def outputs(p, steer, slip):
        point = ymd.steady_state(_with(car, p), SPEED, steer, slip, OPTIONS)
        return jnp.stack([point.lat_acc, point.yaw_moment, point.mu])

    p0 = _params(car)
    jac = jax.jit(jax.jacfwd(outputs))(p0, 0.06, -0.02)
    f = jax.jit(outputs)
    for i in range(p0.shape[0]):
        h = 1e-6 * max(abs(float(p0[i])), 1e-2)
        e = jnp.zeros_like(p0).at[i].set(h)
        fd = (f(p0 + e, 0.06, -0.02) - f(p0 - e, 0.06, -0.02)) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=2e-6, atol=1e-6 * np.abs(fd).max(), err_msg=str(i))
    # the steer/slip derivatives (stability and control derivatives) likewise
    got = derivative_fn(car, SPEED, 0.06, -0.02, OPTIONS)
    h = 1e-6
    d_delta = (f(p0, 0.06 + h, -0.02) - f(p0, 0.06 - h, -0.02)) / (2 * h)
    d_beta = (f(p0, 0.06, -0.02 + h) - f(p0, 0.06, -0.02 - h)) / (2 * h)
    np.testing.assert_allclose([got["dAy_ddelta"], got["dN_ddelta"]], d_delta[:2], rtol=1e-6)
    np.testing.assert_allclose([got["dAy_dbeta"], got["dN_dbeta"]], d_beta[:2], rtol=1e-6)


def test_fixed_point_is_converged_and_self_consistent(point_fn):
    car = chassis()
    point = point_fn(car, SPEED, 0.08, -0.03, OPTIONS)
    assert bool(point.converged) and abs(float(point.residual)) < 1e-9
    assert not bool(point_fn(car, 4.0, 0.08, -0.03, OPTIONS).converged)  # below 5 m/s: flagged inside jit
    out = jax.jit(ymd.evaluate)(car, SPEED, 0.08, -0.03, point.lat_acc)
    np.testing.assert_allclose(out.lat_acc, point.lat_acc, rtol=1e-12)
    np.testing.assert_allclose(point.mu, point.lat_acc / (ymd.G + float(-0.5 * 1.2 * -3.0 * 1.1 * SPEED**2) / 280.0))


def test_no_root_gives_the_least_error_point_flagged(point_fn):
    # Far past the limit at 5 m/s with full lock and a large slip, the residual has no sign change on a tiny
    # bracket (±2 m/s²): the least-error point is returned and flagged.
    car = chassis()
    tiny = OPTIONS._replace(bracket_max=2.0, bracket_points=5)
    point = point_fn(car, 20.0, 0.2, 0.0, tiny)
    assert not bool(point.converged)
    assert abs(float(point.residual)) > 1.0


def test_constants_and_labels():
    assert ymd.G == solver._numerics.G
    car = chassis()
    assert car.tyre_front.name == "" and car.tyre_front.source is None  # labels stripped: no retrace on names
    renamed = eqx.tree_at(lambda c: c.tyre_front, car, car.tyre_front)
    assert jax.tree.structure(renamed) == jax.tree.structure(chassis(fsae_tyre()))
    with pytest.raises(ValueError, match="grip_scaling"):
        chassis(grip_scaling="both")
    with pytest.raises(ValueError, match="tyre.MagicFormula"):
        ymd.Chassis(**BASE, tyre_front=None, tyre_rear=None)
    assert "5 m/s" in ymd.speed_error(4.0) and ymd.speed_error(5.0) is None


def _wheel_loads(car: ymd.Chassis, lat_acc: float):
    """Corner loads (N, (front, rear) x (left, right)), whether it rolls over, and the axles, at rest (no aero)."""
    axle = ymd_chassis.axles(car, 0.0)
    fz, rolls_over = ymd_model.wheel_loads(axle, lat_acc)
    return np.asarray(fz), bool(rolls_over), axle


def _roll_moment(fz, axle) -> float:
    """The corner loads' moment about the car's centre line, N m (right side loaded for Ay > 0)."""
    return float(np.sum((fz[:, 1] - fz[:, 0]) / 2 * np.asarray(axle.track)))


@pytest.mark.parametrize(
    "overrides, lat_acc, lifted",
    [
        ({}, 12.0, ()),  # an FSAE car at its grip limit keeps all four wheels down
        ({"cg_height": 0.9, "roll_stiffness_front": 60000.0, "roll_stiffness_rear": 2000.0}, 5.0, ((0, 0),)),
        ({"cg_height": 0.9}, -7.0, ((0, 1), (1, 1))),  # a left turn past the tipping point (6.5 m/s^2)
    ],
)
def test_wheel_loads_keep_the_weight_and_the_roll_moment(overrides, lat_acc, lifted):
    car = chassis(**overrides)
    fz, rolls_over, axle = _wheel_loads(car, lat_acc)
    np.testing.assert_allclose(fz.sum(axis=1), np.asarray(axle.static_load), rtol=1e-12)
    assert (fz >= 0).all() and all(fz[i, j] == 0 for i, j in lifted) and rolls_over == (len(lifted) == 2)
    if not rolls_over:  # the load transfer reacts m Ay h exactly, however the axles share it
        np.testing.assert_allclose(_roll_moment(fz, axle), car.mass * lat_acc * car.cg_height, rtol=1e-12)


def test_the_car_rolls_over_at_the_static_tipping_acceleration(point_fn):
    car = chassis(cg_height=0.9, cl=0.0)
    w, t_f, t_r, h = BASE["front_mass_fraction"], BASE["track_front"], BASE["track_rear"], 0.9
    tipping = ymd.G * (w * t_f + (1 - w) * t_r) / (2 * h)  # m Ay h = the weight's moment about the outer wheels
    assert not _wheel_loads(car, 0.999 * tipping)[1] and _wheel_loads(car, 1.001 * tipping)[1]
    # The tyres would hold about 15 m/s^2 here; the steady state lies beyond the tipping point, so it is flagged.
    point = point_fn(car, SPEED, 0.1, -0.04, OPTIONS)
    assert float(point.lat_acc) > tipping and not bool(point.converged)
    assert bool(point_fn(chassis(cl=0.0), SPEED, 0.1, -0.04, OPTIONS).converged)
