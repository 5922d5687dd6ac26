"""A pass under `vmap` (the cases step through the points together, `solver._passes._common_point_speeds`)
equals the same pass run case by case, with their own start points and start speeds, and so do its tangents."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver
import solver._lap as lap
import solver._passes as passes

from . import reference
from .test_passes_jvp import hilly_track


@pytest.fixture(scope="module")
def setting():
    """The bundled reference car on a closed hilly track: its tractive table, top speed and envelope."""
    vehicle = jax.tree.map(lambda x: jnp.asarray(x, float), reference.simple_vehicle())
    track = hilly_track(closed=True)

    @jax.jit  # one compilation, where run eagerly each operation compiles on its own
    def envelope(vehicle, track):
        table = solver.tractive_table(vehicle)
        top_speed = solver.rev_limited_top_speed(vehicle)
        return table, top_speed, solver.cornering_envelope(vehicle, track, table, top_speed).speed

    return vehicle, track, *envelope(vehicle, track)


@jax.jit
def pass_inputs(track, v_max):
    """Both passes' inputs (mesh order, stacked forward, backward) over the envelope `v_max` (m/s)."""
    apex = lap._strict_minima(v_max)
    both = [lap._mesh_inputs(track, v_max, apex, backward=m == -1) for m in passes.MODES]
    return jax.tree.map(lambda *a: jnp.stack(a), *both)


def one_pass(setting, mode: int, flat_apex: bool):
    """The pass's speeds (mesh order) as a function of (mass, start point, start speed): the row of `mode` of
    both passes run from that point at that speed."""
    vehicle, track, table, top_speed, v_max = setting
    inputs = pass_inputs(track, v_max)

    def run(mass, start, v_start):
        car = eqx.tree_at(lambda v: v.mass, vehicle, mass)
        speeds = passes.run_passes(car, table, top_speed, inputs, [start, start], [v_start, v_start], flat_apex)
        return speeds[passes.MODES.index(mode)]

    return run


@pytest.mark.parametrize("mode, flat_apex", [(1, True), (-1, True), (1, False), (-1, False)])
def test_batched_pass_equals_case_by_case(setting, mode, flat_apex):
    """Cases with different start points (either side of the loop's first point, one a full lap round), start
    speeds and masses; one case per start and two sharing one."""
    run = one_pass(setting, mode, flat_apex)
    v_max = setting[4]
    start = jnp.asarray([5, 200, 5, 120, 239, 0])
    mass = jnp.asarray([240.0, 250.0, 260.0, 255.0, 245.0, 250.0])
    v_start = v_max[start] * jnp.asarray([1.0, 0.9, 1.0, 0.8, 1.0, 0.95])
    batched = np.asarray(jax.jit(jax.vmap(run))(mass, start, v_start))
    single = np.stack([np.asarray(jax.jit(run)(m, s, v)) for m, s, v in zip(mass, start, v_start)])
    assert batched.shape == single.shape
    np.testing.assert_allclose(batched, single, rtol=1e-14, atol=0)
    # Each case is its own pass: it starts at its own point with its own speed.
    assert np.all(batched[np.arange(len(start)), np.asarray(start)] == np.asarray(v_start))


def test_batched_pass_with_a_shared_start(setting):
    """Cases that share an unbatched start point are mapped as usual."""
    run = one_pass(setting, 1, True)
    v_max = setting[4]
    mass = jnp.asarray([240.0, 260.0])
    batched = np.asarray(jax.jit(jax.vmap(run, in_axes=(0, None, None)))(mass, 17, v_max[17]))
    single = np.stack([np.asarray(jax.jit(run)(m, 17, v_max[17])) for m in mass])
    np.testing.assert_allclose(batched, single, rtol=1e-14, atol=0)


def test_batched_tangents_equal_case_by_case(setting):
    """The pass's tangent rule under `vmap` (its primal pass is the batched one)."""
    run = one_pass(setting, -1, True)
    v_max = setting[4]
    start = jnp.asarray([30, 150, 220])
    mass = jnp.asarray([240.0, 250.0, 260.0])

    def tangent(m, s):
        return jax.jvp(lambda m: run(m, s, v_max[s]), (m,), (jnp.ones_like(m),))[1]

    batched = np.asarray(jax.jit(jax.vmap(tangent))(mass, start))
    single = np.stack([np.asarray(jax.jit(tangent)(m, s)) for m, s in zip(mass, start)])
    assert np.abs(single).max() > 0
    np.testing.assert_allclose(batched, single, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("backward", [False, True])
def test_pass_order_is_a_rotation_that_mesh_order_undoes(backward):
    """`_pass_order` with a traced start visits the points as `jnp.roll` (onwards) or backwards from the start
    would, for starts inside and beyond the mesh and negative ones, and `_mesh_order` puts them back."""
    a = jnp.arange(2 * 7.0).reshape(2, 7)
    last = a.shape[-1] - 1
    for start in (0, 3, 6, 9, -2):
        got = jax.jit(lambda a, s: passes._pass_order(a, s, backward))(a, start)
        want = np.roll(np.asarray(a)[..., ::-1], start - last, axis=-1) if backward else np.roll(a, -start, axis=-1)
        np.testing.assert_array_equal(got, want)
        back = jax.jit(lambda a, s: passes._mesh_order(a, s, backward))(got, start)
        np.testing.assert_array_equal(back, a)
