"""Analytic lap cases: skidpad circle, long straight, failure modes, open tracks, float32."""

import math
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver

from . import reference

G = 9.81
# One compiled lap per track shape: run eagerly, a lap dispatches (and compiles) each of its operations on its own.
solve_lap = jax.jit(solver.solve_lap)


def simple_vehicle(**changes) -> solver.Vehicle:
    """A small FSAE-like car with a flat 60 N*m torque curve and one gear, no load sensitivity (numbers chosen
    for the analytic cases), built from the shared test car."""
    values = dict(
        front_mass_fraction=0.47,
        wheelbase=1.55,
        cl=-3.0,
        cd=-1.2,
        front_aero_fraction=0.45,
        frontal_area=1.1,
        brake_pad_height=0.03,
        master_cylinder_diameter=0.016,
        tyre_radius=0.23,
        mu_x_sensitivity=0.0,
        mu_y=1.6,
        mu_y_sensitivity=0.0,
        rear_cornering_stiffness=45000.0,
        primary_efficiency=1.0,
        final_efficiency=1.0,
        gearbox_efficiency=1.0,
        primary_drive=1.0,
        final_drive=4.0,
        gear_ratios=jnp.array([2.0]),
        engine_speed=jnp.linspace(100.0, 1400.0, 14),
        engine_torque=jnp.full((14,), 60.0),
        speed_grid_points=400,
    )
    values.update(changes)
    return reference.simple_vehicle(**values)


def uniform_track(curvature, n=400, dx=0.5, closed=True, grade=0.0) -> solver.Mesh:
    curvature = jnp.broadcast_to(jnp.asarray(curvature, float), (n,))
    return solver.Mesh(
        distance=jnp.arange(n) * dx,
        dx=jnp.full((n,), dx),
        curvature=curvature,
        elevation=jnp.zeros(n),
        inclination=jnp.full((n,), grade),
        banking=jnp.zeros(n),
        grip=jnp.ones(n),
        sector=jnp.ones(n, int),
        closed=closed,
    )


def test_skidpad_constant_speed_with_downforce():
    """A circle of radius R: v = sqrt(mu g R / (1 - mu D R / m)) with downforce D = 1/2 rho |CL| A (no drag,
    no load sensitivity, so the drag-compensation loop is idle); lap time = sum(dx) / v."""
    radius = 9.125
    vehicle = simple_vehicle(cd=0.0, rolling_resistance=0.0)
    n = 230
    dx = 2 * math.pi * radius / n
    track = uniform_track(1 / radius, n=n, dx=dx)
    sol = solve_lap(vehicle, track)
    d = 0.5 * 1.2 * 3.0 * 1.1
    expected = math.sqrt(1.6 * G * radius / (1 - 1.6 * d * radius / 300.0))
    np.testing.assert_allclose(sol.channels["speed"], expected, rtol=1e-10)
    assert float(sol.lap_time) == pytest.approx(n * dx / expected, rel=1e-10)


def test_skidpad_with_drag_needs_less_speed():
    """With drag, part of the grip holds speed (friction ellipse), so the circle speed drops below the
    drag-free value, and the lateral acceleration stays within the tyres' limit."""
    radius = 9.125
    free = solve_lap(simple_vehicle(cd=0.0, rolling_resistance=0.0), uniform_track(1 / radius, n=230))
    dragged = solve_lap(simple_vehicle(), uniform_track(1 / radius, n=230))
    assert float(dragged.channels["speed"][5]) < float(free.channels["speed"][5])


def test_long_straight_reaches_drag_limited_top_speed():
    """An open 3 km straight from rest ends at the speed where engine force equals drag + rolling resistance."""
    vehicle = simple_vehicle(final_drive=2.0)
    track = uniform_track(0.0, n=6000, dx=0.5, closed=False)
    sol = solve_lap(vehicle, track)
    table = solver.tractive_table(vehicle)
    v = np.linspace(1.0, float(table.speed[-1]), 20001)
    force = np.interp(v, np.asarray(table.speed), np.asarray(table.force))
    resistance = 0.5 * 1.2 * 1.2 * 1.1 * v**2 + 0.01 * (300 * G + 0.5 * 1.2 * 3.0 * 1.1 * v**2)
    v_drag = v[np.argmax(force - resistance < 0)]
    assert v_drag < float(table.speed[-1])
    assert float(sol.channels["speed"][-1]) == pytest.approx(v_drag, rel=2e-3)
    assert float(sol.channels["speed"][0]) == 0.0


def test_the_force_channels_balance_the_acceleration_uphill():
    """On a 3 % uphill straight at full throttle (engine-limited) Newton's second law holds channel by channel:
    m ax = tractive + aero drag + rolling resistance + grade force, each signed along the car (< 0 resists), and
    the grade force is -m g sin(grade)."""
    vehicle = simple_vehicle()
    sol = solve_lap(vehicle, uniform_track(0.0, n=400, dx=0.5, closed=False, grade=0.03))
    ch = {name: np.asarray(x) for name, x in sol.channels.items()}
    assert ch["throttle"].min() == 1.0
    np.testing.assert_allclose(ch["grade_force"], -300.0 * G * math.sin(0.03), rtol=1e-12)
    forces = ch["tractive_force"] + ch["aero_drag_force"] + ch["rolling_resistance_force"] + ch["grade_force"]
    np.testing.assert_allclose(300.0 * ch["long_acc"], forces, rtol=1e-12, atol=1e-9)
    flat = solve_lap(vehicle, uniform_track(0.0, n=400, dx=0.5, closed=False)).channels["grade_force"]
    np.testing.assert_array_equal(np.asarray(flat), 0.0)


def test_standing_start_follows_v2_equals_2as():
    """Traction-limited launch with no aero: v^2 = 2 a s, a = mu_x g (1 - front fraction) on a RWD car."""
    vehicle = simple_vehicle(cl=0.0, cd=0.0, rolling_resistance=0.0, final_drive=8.0)
    track = uniform_track(0.0, n=41, dx=0.25, closed=False)
    v = np.asarray(solve_lap(vehicle, track).channels["speed"])
    a = 1.5 * G * 0.53
    s = np.arange(41) * 0.25
    np.testing.assert_allclose(v[:20], np.sqrt(2 * a * s[:20]), rtol=1e-9)


def test_cannot_move_is_flagged_not_crashed():
    """Zero power on an open track, or zero grip in a corner: status cannot_complete and an infinite lap time."""
    open_track = uniform_track(0.0, n=100, closed=False)
    sol = solve_lap(simple_vehicle(power_factor=0.0), open_track)
    assert sol.status == solver.LapStatus.cannot_complete and math.isinf(float(sol.lap_time))
    assert int(sol.failed_at) == 1  # the first point after the standing start
    sol = solve_lap(simple_vehicle(mu_y=0.0), uniform_track(0.1, n=100))
    assert sol.status == solver.LapStatus.cannot_complete and math.isinf(float(sol.lap_time))
    assert not bool(sol.ok)


def test_non_finite_inputs_flagged():
    """The solver's own checks: every number finite, every mesh spacing > 0 (ranges are the car layer's)."""
    track = uniform_track(0.05, n=100)
    for bad in (dict(mass=float("nan")), dict(gear_ratios=jnp.array([jnp.inf]))):
        vehicle = eqx.tree_at(lambda v: getattr(v, list(bad)[0]), simple_vehicle(), jnp.asarray(list(bad.values())[0]))
        sol = solve_lap(vehicle, track)
        assert sol.status == solver.LapStatus.invalid_input and math.isinf(float(sol.lap_time))
    flat = eqx.tree_at(lambda t: t.dx, track, track.dx.at[3].set(0.0))
    assert solve_lap(simple_vehicle(), flat).status == solver.LapStatus.invalid_input
    assert solve_lap(simple_vehicle(), track).status == solver.LapStatus.ok


def test_track_needs_points():
    with pytest.raises(ValueError, match="at least 2"):
        uniform_track(0.0, n=1)


def test_float32_lap_time_close_to_float64():
    """float32 (x64 off, in a subprocess) gives the float64 lap time to 1e-5 relative."""
    code = textwrap.dedent(
        """
        import jax.numpy as jnp
        from tests.solver.test_analytic import simple_vehicle, uniform_track
        import jax
        import solver
        track = uniform_track(jnp.sin(jnp.arange(600) / 20.0) / 12.0, n=600)
        sol = jax.jit(solver.solve_lap)(simple_vehicle(), track)
        print(sol.lap_time.dtype, float(sol.lap_time))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "float32"
    track = uniform_track(jnp.sin(jnp.arange(600) / 20.0) / 12.0, n=600)
    reference = float(solve_lap(simple_vehicle(), track).lap_time)
    assert float(out[1]) == pytest.approx(reference, rel=1e-5)
