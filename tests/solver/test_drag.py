"""Straight-line test (OpenDRAG): analytic cases, plausibility on real cars, and a NumPy transcription."""

import dataclasses
import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxlap
import solver
from solver._drag import (
    DRAG_LIMIT_ACCELERATION,
    drag_limited_top_speed,
    held_gear_force,
    straight_line,
    upshift_speeds,
)
from tests.solver.reference import simple_vehicle, vehicle_from_reference

G = 9.81


def constant_force_car(**overrides):
    """One gear, flat torque 100 N*m up to 2000 rad/s, overall ratio 8, lossless, 0.25 m tyres: 3200 N.

    No drag, no rolling resistance and far more grip than force, so a = 3200 N / 400 kg = 8 m/s^2.
    """
    fields = dict(
        gear_ratios=jnp.asarray([1.0]),
        engine_speed=jnp.asarray([100.0, 2000.0]),
        engine_torque=jnp.asarray([100.0, 100.0]),
        mass=400.0,
        cd=0.0,
        cl=0.0,
        rolling_resistance=0.0,
        mu_x=10.0,
        mu_x_sensitivity=0.0,
        primary_efficiency=1.0,
        final_efficiency=1.0,
        gearbox_efficiency=1.0,
        shift_time=0.0,
    )
    fields.update(overrides)
    return simple_vehicle(**fields)


def test_constant_force_car_reaches_v_equals_a_t():
    veh = constant_force_car()
    r = straight_line(veh, t_max=5.0)
    a = 3200.0 / 400.0
    v_rev = 2000.0 / 8.0 * 0.25  # 62.5 m/s, reached at 7.8 s
    t = np.asarray(r.time)
    np.testing.assert_allclose(np.asarray(r.speed), a * t, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(np.asarray(r.distance), 0.5 * a * t**2, rtol=1e-12, atol=1e-9)
    assert float(r.time_0_100_kph) == pytest.approx(100 / 3.6 / a, abs=1e-9)
    assert float(r.time_75m) == pytest.approx(math.sqrt(2 * 75 / a), abs=1e-6)
    assert float(r.drag_limited_top_speed) == pytest.approx(v_rev, rel=1e-12)  # never drag limited: rev limit
    assert not bool(np.any(r.braking))


def test_rev_limit_ends_acceleration_then_braking_to_rest():
    veh = constant_force_car()
    r = straight_line(veh, t_max=12.0)
    v_rev = 62.5
    assert float(r.top_speed) == pytest.approx(v_rev, abs=8.0 * 1e-3)
    brake = float(
        solver._forces.braking_limit(
            solver._forces.friction(veh, 1.0), solver._forces.point_loads(veh, 0.0, solver._forces.FLAT), 400.0
        )
    )
    assert float(r.braking_distance) == pytest.approx(float(r.top_speed) ** 2 / (-2 * brake), rel=1e-3)
    assert float(r.braking_time) == pytest.approx(float(r.top_speed) / -brake, abs=2e-3)
    assert float(r.speed[-1]) == 0.0
    assert np.all(np.diff(np.asarray(r.distance)) >= 0)


def test_shift_time_cuts_engine_force():
    veh = constant_force_car(gear_ratios=jnp.asarray([2.0, 1.0]), shift_time=0.1)
    r = straight_line(veh, t_max=6.0)
    shifts = np.flatnonzero(np.diff(np.asarray(r.gear)))
    assert len(shifts) == 1
    k = shifts[0] + 1
    a = np.asarray(r.acceleration)
    assert np.all(a[k : k + 100] == 0.0) and a[k + 100] > 0  # 100 steps of 1 ms without engine force
    # First gear is left at its rev limit (its ideal range ends there): 2000 / 16 * 0.25 m/s.
    assert float(r.speed[k]) == pytest.approx(31.25, abs=16e-3)


def _numpy_drag(veh, dt, n_steps):
    """OpenDRAG's equations written out step by step (acceleration phase only)."""
    m, g_ratio = float(veh.mass), np.asarray(solver._powertrain.overall_ratios(veh))
    radius, eff = float(veh.tyre_radius), float(solver._powertrain.driveline_efficiency(veh))
    omega_curve = np.concatenate([[0.0], np.asarray(veh.engine_speed)])
    torque_curve = np.concatenate([np.asarray(veh.engine_torque[:1]), np.asarray(veh.engine_torque)])
    shift_at = np.asarray(upshift_speeds(veh, solver.tractive_table(veh)))
    q = 0.5 * float(veh.air_density * veh.frontal_area)
    cl, cd = q * float(veh.cl * veh.cl_scale), q * float(veh.cd * veh.cd_scale)
    fd, fa, wheels = 1 - float(veh.front_mass_fraction), 1 - float(veh.front_aero_fraction), 2
    mux, dmx, nx = float(veh.mu_x), float(veh.mu_x_sensitivity), float(veh.mu_x_load_rating) * G
    x = v = 0.0
    gear, shift_left = 1, 0
    xs, vs = [], []
    for _ in range(n_steps):
        xs.append(x)
        vs.append(v)
        target = 1 + int(np.sum(v >= shift_at))
        if target > gear:
            gear, shift_left = target, round(float(veh.shift_time) / dt)
        omega = v / radius * g_ratio[gear - 1]
        torque = np.interp(omega, omega_curve, torque_curve, left=0.0, right=0.0)
        power = 0.0 if shift_left > 0 else float(veh.power_factor) * torque * g_ratio[gear - 1] * eff / radius / m
        wz, down = m * G, cl * v**2
        wd = (fd * wz - fa * down) / wheels
        traction = (mux + dmx * (nx - wd)) * wd * wheels / m
        a = min(power, traction) + (cd * v**2 + float(veh.rolling_resistance) * (wz - down)) / m
        assert shift_left > 0 or a > DRAG_LIMIT_ACCELERATION
        x += v * dt + 0.5 * a * dt**2
        v += a * dt
        shift_left -= 1
    return np.array(xs), np.array(vs)


def test_scan_equals_numpy_loop(shared):
    veh = vehicle_from_reference(shared, "f1")
    dt, t_max = 1e-3, 4.0
    r = straight_line(veh, dt=dt, t_max=t_max)
    x, v = _numpy_drag(veh, dt, round(t_max / dt))
    np.testing.assert_allclose(np.asarray(r.speed[:-1]), v, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(r.distance[:-1]), x, rtol=0, atol=1e-9)


def test_reference_f1_is_traction_limited_up_to_100_kph(shared):
    veh = vehicle_from_reference(shared, "f1")
    r = straight_line(veh, t_max=20.0)
    assert 2.0 < float(r.time_0_100_kph) < 3.0
    assert 2.5 < float(r.time_75m) < 4.5
    k = int(np.argmax(np.asarray(r.speed) >= 20.0))  # above 7000 rpm in first gear, where the torque rises
    loads = solver._forces.point_loads(veh, r.speed[k], solver._forces.FLAT)
    traction = solver._forces.traction_limit(
        solver._forces.friction(veh, 1.0), loads, veh.mass, solver._forces.drive_factors(veh)
    )
    assert float(held_gear_force(veh, r.speed[k], r.gear[k]) / veh.mass) > float(traction)
    v_drag = float(r.drag_limited_top_speed)
    assert v_drag < float(solver.rev_limited_top_speed(veh))
    assert v_drag - 2.0 < float(r.top_speed) <= v_drag
    np.testing.assert_array_equal(np.unique(np.asarray(r.gear)), np.arange(1, 8))


def test_example_car_is_plausible():
    import jaxlap

    veh = jaxlap.load_vehicle(jaxlap.examples.vehicle).vehicle
    r = straight_line(veh, t_max=20.0)
    assert 3.0 < float(r.time_0_100_kph) < 6.0
    assert 3.5 < float(r.time_75m) < 5.5  # FSAE acceleration event times are about 4-5 s
    assert float(r.top_speed) <= float(r.drag_limited_top_speed) + 1e-3
    assert float(r.drag_limited_top_speed) <= float(solver.rev_limited_top_speed(veh))
    assert np.all(np.isfinite(np.asarray(r.speed)))


def test_drag_limited_below_rev_limit_when_drag_is_large(shared):
    veh = vehicle_from_reference(shared, "f1")
    v_rev = float(solver.rev_limited_top_speed(veh))
    draggy = dataclasses.replace(veh, cd_scale=3.0)
    v_drag = float(drag_limited_top_speed(draggy))
    assert v_drag < float(drag_limited_top_speed(veh)) < v_rev
    # At the crossing, engine force balances drag + rolling resistance.
    table = solver.tractive_table(draggy)
    loads = solver._forces.point_loads(draggy, v_drag, solver._forces.FLAT)
    assert float(solver.engine_force(draggy, table, v_drag)) == pytest.approx(
        -float(loads.drag + loads.rolling), rel=1e-4
    )
    slick = dataclasses.replace(veh, cd_scale=0.0)
    assert float(drag_limited_top_speed(slick)) == pytest.approx(v_rev, rel=1e-12)


def test_upshift_speeds_scale_with_the_final_drive_off_the_tables_grid():
    """A final drive c times longer scales every gear's speeds by 1/c and forces by c, so the ideal up-shift speeds
    scale exactly by 1/c (on the table's grid they would step with the grid instead); each lies at the rev limit
    of the gear it leaves (the bundled car's first gear) or where the next gear's force meets it (the others)."""
    veh = jaxlap.load_vehicle(jaxlap.examples.vehicle).vehicle
    base = np.asarray(upshift_speeds(veh, solver.tractive_table(veh)))
    for c in (1.003, 1.01, 0.97):
        longer = dataclasses.replace(veh, final_drive=veh.final_drive * c)
        shifted = np.asarray(upshift_speeds(longer, solver.tractive_table(longer)))
        np.testing.assert_allclose(shifted, base / c, rtol=1e-10)
    curves = solver.gear_curves(veh)
    forces = np.asarray(solver.gear_forces(curves, jnp.asarray(base)))
    gear = np.arange(len(base))
    assert base[0] == pytest.approx(float(np.max(curves.speed[0])), rel=1e-12)
    np.testing.assert_allclose(forces[gear + 1, gear][1:], forces[gear, gear][1:], rtol=1e-9)


def test_a_car_on_its_rev_limiter_before_75_m_holds_that_speed():
    """Short gearing (rev limit 15.625 m/s at 8 m/s^2): the car reaches the limiter after 15.3 m, then holds it
    to the end of the 75 m acceleration event, as a driver on the limiter would."""
    veh = constant_force_car(engine_speed=jnp.asarray([100.0, 500.0]))
    r = straight_line(veh, t_max=10.0)
    a, v_rev = 8.0, 500.0 / 8.0 * 0.25
    t_rev, x_rev = v_rev / a, v_rev**2 / (2 * a)
    assert float(r.time_75m) == pytest.approx(t_rev + (75.0 - x_rev) / v_rev, abs=2e-3)  # the 1 ms step's error
    assert math.isnan(float(r.time_0_100_kph))  # 56 km/h flat out: never reaches 100 km/h
