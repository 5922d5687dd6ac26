"""The lap solver against OpenLAP's reference results, a NumPy loop, analytic cases and JAX transformations."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import solver
from solver._lap import _strict_minima

from .numpy_lap import lap as numpy_lap
from .reference import case_dir, read_csv, track_from_reference, vehicle_from_reference

# Compiled once per track shape: run eagerly, a lap dispatches and compiles its operations one by one.
openlap_lap = jax.jit(lambda vehicle, track: solver.solve_lap(vehicle, track, openlap_compat=True))


@pytest.fixture(scope="module", params=["fsae", "f1"])
def case(request, shared):
    vehicle = vehicle_from_reference(shared, request.param)
    track = track_from_reference(shared, request.param)
    folder = case_dir(shared, request.param)
    n_sectors = int(track.sector.max())
    # OpenLAP's own envelope (its quirk 10: the FSAE car's envelope exceeds its reachable speed at 365 corner
    # points; the lap is the same in both modes, see test_envelope.py).
    sol = jax.jit(lambda v, t: solver.solve_lap(v, t, n_sectors=n_sectors, openlap_compat=True))(vehicle, track)
    return vehicle, track, folder, sol


def test_reference_lap_and_sector_times(case):
    """Lap time within 5e-5 s of OpenLAP (the reference solver is float32; the doc expects ~1e-5 s)."""
    _, _, folder, sol = case
    ref = json.loads((folder / "summary.json").read_text())["results"]
    assert abs(float(sol.lap_time) - ref["laptime_s"]) < 5e-5
    np.testing.assert_allclose(sol.sector_times_openlap, ref["sector_times_s_OpenLAP"], atol=1e-4)
    np.testing.assert_allclose(sol.sector_times, ref["sector_times_s_boundary_split_derived"], atol=1e-4)
    assert float(jnp.sum(sol.sector_times)) == pytest.approx(float(sol.lap_time), rel=1e-12)
    assert bool(sol.ok)


def test_reference_speed_trace(case):
    """Speed trace: RMS relative difference far below the 1 % goal, and the envelope to float32 round-off."""
    _, _, folder, sol = case
    ref = read_csv(folder / "speed_trace.csv")
    v = np.asarray(sol.channels["speed"])
    rms = np.sqrt(np.mean(((v - ref["speed_mps"]) / ref["speed_mps"]) ** 2))
    assert rms < 1e-4
    assert np.max(np.abs(v - ref["speed_mps"])) < 5e-3
    np.testing.assert_allclose(sol.channels["speed_envelope"], ref["speed_max_lat_mps"], rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(sol.channels["time"], ref["time_s"], atol=1e-4)
    np.testing.assert_allclose(sol.channels["gear"], ref["gear"])


def test_reference_channels(case):
    """Post-processed channels match OpenLAP. At the few points where both passes tie (to float32 round-off)
    OpenLAP and jaxlap may take throttle/brake/acceleration from different passes, so those channels are
    compared on 97 % of points; forces and steering everywhere (to 0.1 %, the size of the largest single-point
    speed difference)."""
    _, _, folder, sol = case
    ref = read_csv(folder / "speed_trace.csv")
    ch = {k: np.asarray(v) for k, v in sol.channels.items()}
    for name, col, rtol in [
        ("aero_drag_force", "Fx_aero_N", 1e-3),
        ("aero_lift_force", "Fz_aero_N", 1e-3),
        ("weight_normal_force", "Fz_mass_N", 1e-9),
        ("steering_angle", "steering_deg", 1e-3),
        ("body_slip_angle", "beta_deg", 1e-3),
        ("yaw_rate", "yaw_rate_radps", 1e-3),
        ("engine_speed", "engine_speed_rpm", 1e-3),
    ]:
        np.testing.assert_allclose(ch[name], ref[col], rtol=rtol, atol=rtol * np.abs(ref[col]).max(), err_msg=name)
    for name, col in [
        ("throttle", "throttle"),
        ("long_acc", "long_acc_mps2"),
        ("brake_pressure", "brake_pres_Pa"),
    ]:
        scale = max(1.0, np.abs(ref[col]).max())
        agree = np.abs(ch[name] - ref[col]) <= 1e-3 * scale
        assert agree.mean() > 0.97, name


def test_reference_apexes(case):
    """The envelope's strict local minima are OpenLAP's solver apexes."""
    _, _, folder, sol = case
    ref = read_csv(folder / "solver_apexes.csv")
    apex = np.nonzero(np.asarray(_strict_minima(sol.channels["speed_envelope"])))[0]
    assert sorted(apex + 1) == sorted(ref["i"].astype(int))


def _apexes_by_loop(v, rtol=1e-12):
    """Strict local minima by walking: a point below its predecessor whose next different value is higher."""
    tol = rtol * np.abs(v)
    found = []
    for i in range(1, len(v) - 1):
        if not v[i] < v[i - 1] - tol[i]:
            continue
        k = i
        while k < len(v) - 1 and abs(v[k + 1] - v[k]) <= tol[k]:
            k += 1
        if k < len(v) - 1 and v[k + 1] > v[k]:
            found.append(i)
    return found


_apexes_jit = jax.jit(_strict_minima)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=24, max_size=24))
def test_apexes_equal_a_walking_loop(levels):
    """The vectorised apex finder equals a point-by-point walk over plateaus (values drawn from 4 levels)."""
    v = 10.0 + np.asarray(levels, float)
    assert np.nonzero(np.asarray(_apexes_jit(jnp.asarray(v))))[0].tolist() == _apexes_by_loop(v)


def test_scan_equals_numpy_loop(case):
    """The two lax.scan passes equal a plain Python loop of the same algorithm to round-off."""
    vehicle, track, _, sol = case
    table = solver.tractive_table(vehicle)
    apex = _strict_minima(sol.channels["speed_envelope"])
    for closed in (True, False):
        t = track.replace(closed=closed)
        ref_v, ref_t = numpy_lap(
            vehicle,
            t,
            np.asarray(sol.channels["speed_envelope"]),
            np.asarray(table.speed),
            np.asarray(table.force),
            np.asarray(apex),
        )
        got = openlap_lap(vehicle, t)
        np.testing.assert_allclose(got.channels["speed"], ref_v, rtol=1e-11, atol=1e-11)
        assert float(got.lap_time) == pytest.approx(ref_t, rel=1e-12)


def test_mirrored_track_same_lap_time(case):
    vehicle, track, _, sol = case
    mirrored = eqx.tree_at(lambda t: t.curvature, track, -track.curvature)
    lap = openlap_lap(vehicle, mirrored).lap_time
    assert float(lap) == pytest.approx(float(sol.lap_time), rel=1e-12)


def test_vmap_equals_loop_and_no_retrace(shared):
    vehicle = vehicle_from_reference(shared, "fsae")
    track = track_from_reference(shared, "fsae")
    masses = jnp.array([230.0, 250.0, 280.0])
    traces = []

    @jax.jit
    def lap_time(v, t):
        traces.append(1)
        return solver.solve_lap(v, t).lap_time

    looped = [float(lap_time(eqx.tree_at(lambda v: v.mass, vehicle, m), track)) for m in masses]
    assert len(traces) == 1  # new values of leaves, and a track of the same size, do not recompile
    longer = eqx.tree_at(lambda t: t.dx, track, track.dx * 1.01)
    lap_time(eqx.tree_at(lambda v: v.mass, vehicle, masses[0]), longer)
    assert len(traces) == 1
    batched = jax.jit(jax.vmap(lambda m: lap_time(eqx.tree_at(lambda v: v.mass, vehicle, m), track)))(masses)
    np.testing.assert_allclose(batched, looped, rtol=1e-12)
    assert looped[0] < looped[1] < looped[2]


def test_without_channels_the_times_and_their_gradient_are_the_same(case):
    """`channels=False` (lap and sector times only) computes the same times and the same gradient."""
    vehicle, track, _, sol = case
    n_sectors = sol.sector_times.shape[0]

    def times(v, channels):
        s = solver.solve_lap(v, track, n_sectors=n_sectors, openlap_compat=True, channels=channels)
        return jnp.concatenate([s.lap_time[None], s.sector_times]), s.channels

    lean = jax.jit(lambda v: times(v, False))(vehicle)
    assert lean[1] == {} and set(sol.channels) >= {"speed", "time", "gear"}
    np.testing.assert_allclose(lean[0], jnp.concatenate([sol.lap_time[None], sol.sector_times]), rtol=1e-14)
    grad = jax.jit(jax.grad(lambda m, c: times(eqx.tree_at(lambda v: v.mass, vehicle, m), c)[0][0]), static_argnums=1)
    assert float(grad(vehicle.mass, False)) == pytest.approx(float(grad(vehicle.mass, True)), rel=1e-13)


def test_the_mesh_road_is_derived_from_its_angles():
    """The road's cosines and sines follow the grade and bank when a mesh is built, eagerly (NumPy) or under
    `jit`, and again after `replace`."""
    n = 5
    grade, bank = np.linspace(-0.1, 0.1, n), np.linspace(0.0, 0.2, n)

    def build(grade, bank):
        return solver.Mesh(
            distance=jnp.arange(n, dtype=float),
            dx=jnp.ones(n),
            curvature=jnp.zeros(n),
            elevation=jnp.zeros(n),
            inclination=grade,
            banking=bank,
            grip=jnp.ones(n),
            sector=jnp.ones(n, int),
        )

    want = np.stack([np.cos(grade), np.sin(grade), np.cos(bank), np.sin(bank)])
    mesh = build(jnp.asarray(grade), jnp.asarray(bank))
    np.testing.assert_allclose(np.stack(mesh.road), want, rtol=1e-15)
    traced = jax.jit(lambda g, b: build(g, b).road)(jnp.asarray(grade), jnp.asarray(bank))
    np.testing.assert_allclose(np.stack(traced), want, rtol=1e-15)
    flat = mesh.replace(inclination=jnp.zeros(n), closed=False)
    assert not flat.closed
    np.testing.assert_array_equal(np.asarray(flat.road.sin_grade), 0.0)
    np.testing.assert_array_equal(np.asarray(flat.road.sin_bank), np.sin(bank))
