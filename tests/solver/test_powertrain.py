"""Driveline: gear curves, the ideal-gear tractive table, rev limit and shift points (OpenVEHICLE)."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import solver
from tests.solver.reference import CASES, case_dir, read_csv, simple_vehicle, vehicle_from_reference

RPM = 2 * math.pi / 60  # rad/s per rpm


def test_gear_curve_force_is_torque_times_ratio_and_efficiency_over_radius():
    veh = simple_vehicle()
    curves = solver.gear_curves(veh)
    eff = 0.9 * 0.95 * 0.8
    for i, gear_ratio in enumerate((3.0, 2.0, 1.5)):
        overall = 2.0 * gear_ratio * 4.0
        for j, (omega, torque) in enumerate(zip((100.0, 400.0, 800.0, 1200.0), (100.0, 120.0, 110.0, 80.0))):
            assert float(curves.force[i, j]) == pytest.approx(torque * overall * eff / 0.25, rel=1e-12)
            assert float(curves.speed[i, j]) == pytest.approx(omega / overall * 0.25, rel=1e-12)
    # One point by hand: 120 N*m in first gear (overall 24) at 400 rad/s.
    assert float(curves.force[0, 1]) == pytest.approx(120 * 24 * 0.684 / 0.25, rel=1e-12)
    assert float(curves.speed[0, 1]) == pytest.approx(400 / 24 * 0.25, rel=1e-12)


def test_table_force_is_the_max_over_gears_with_zero_outside_each_range():
    veh = simple_vehicle()
    curves = solver.gear_curves(veh)
    table = solver.tractive_table(veh)
    speed = np.asarray(table.speed)
    per_gear = np.stack(
        [
            np.interp(speed, s, f, left=0.0, right=0.0)
            for s, f in zip(np.asarray(curves.speed), np.asarray(curves.force))
        ]
    )
    per_gear[:, 0] = per_gear[:, 1]  # the v = 0 point copies the first grid point
    np.testing.assert_allclose(np.asarray(table.force), per_gear.max(axis=0), rtol=1e-12)
    np.testing.assert_array_equal(np.asarray(table.gear), per_gear.argmax(axis=0) + 1)
    assert table.speed.shape == (veh.speed_grid_points + 1,)
    assert float(table.speed[0]) == 0.0
    assert set(np.unique(np.asarray(table.gear))) == {1, 2, 3}


def test_first_gear_wins_ties():
    table = solver.tractive_table(simple_vehicle(gear_ratios=(2.0, 2.0)))
    np.testing.assert_array_equal(np.asarray(table.gear), 1)
    force, gear = solver.best_gear(solver.gear_curves(simple_vehicle(gear_ratios=(2.0, 2.0))), jnp.asarray([5.0]))
    assert int(gear[0]) == 1 and float(force[0]) > 0


def test_rev_limited_top_speed_is_max_engine_speed_in_top_gear():
    veh = simple_vehicle()
    assert float(solver.rev_limited_top_speed(veh)) == pytest.approx(1200.0 / (2.0 * 1.5 * 4.0) * 0.25, rel=1e-12)
    table = solver.tractive_table(veh)
    assert float(table.speed[-1]) == pytest.approx(float(solver.rev_limited_top_speed(veh)), rel=1e-12)


@pytest.mark.parametrize("case", sorted(CASES))
def test_tractive_force_matches_openvehicle(shared, case):
    veh = vehicle_from_reference(shared, case)
    ref = read_csv(case_dir(shared, case) / "vehicle_tractive_force.csv")
    table = solver.tractive_table(veh)
    np.testing.assert_allclose(np.asarray(table.speed), ref["vehicle_speed_mps"], rtol=1e-8, atol=1e-8)
    # The reference stores 10 significant digits; 1e-8 is far inside the 0.5 % the lap solver needs.
    np.testing.assert_allclose(np.asarray(table.force), ref["fx_engine_N"], rtol=1e-8)
    np.testing.assert_array_equal(np.asarray(table.gear), ref["gear"])
    omega, torque, _ = solver.engine_state(veh, table)
    np.testing.assert_allclose(np.asarray(omega) / RPM, ref["engine_speed_rpm"], rtol=1e-8, atol=1e-4)
    np.testing.assert_allclose(np.asarray(torque), ref["engine_torque_Nm"], rtol=1e-8)
    assert float(solver.rev_limited_top_speed(veh)) == pytest.approx(float(np.max(ref["vehicle_speed_mps"])), rel=1e-9)


def test_shift_points_are_sensible(shared):
    veh = vehicle_from_reference(shared, "f1")
    table = solver.tractive_table(veh)
    shifts = solver.shift_points(veh, table)
    assert [(s["from_gear"], s["to_gear"]) for s in shifts] == [(g, g + 1) for g in range(1, veh.n_gears)]
    speeds = [s["speed"] for s in shifts]
    assert speeds == sorted(speeds)
    top_rpm = float(veh.engine_speed[-1])
    for s in shifts:
        assert float(table.speed[1]) < s["speed"] < float(table.speed[-1])
        assert s["engine_speed_after"] < s["engine_speed_before"] <= top_rpm * (1 + 1e-9)
    # Each change keeps the engine speed ratio of the two gears, at the speed where the next gear pulls as hard as
    # the one it leaves (between the table's speeds), or at the rev limit of the one it leaves.
    ratios = np.asarray(veh.gear_ratios)
    curves = solver.gear_curves(veh)
    rev = np.asarray(curves.speed).max(axis=1)
    for s in shifts:
        expected = ratios[s["to_gear"] - 1] / ratios[s["from_gear"] - 1]
        assert s["engine_speed_after"] / s["engine_speed_before"] == pytest.approx(expected, rel=1e-12)
        own, below, above = (
            np.asarray(solver.gear_forces(curves, jnp.asarray(s["speed"] + dv)))[[s["from_gear"] - 1, s["to_gear"] - 1]]
            for dv in (0.0, -1e-6, 1e-6)
        )
        at_rev = s["speed"] == pytest.approx(rev[s["from_gear"] - 1], rel=1e-12)
        assert at_rev or (own[1] == pytest.approx(own[0], rel=1e-9) and below[1] < below[0] and above[1] > above[0])
    assert any(np.min(np.abs(np.asarray(table.speed) - s["speed"])) > 1e-6 for s in shifts)  # off the table's grid
    assert (
        solver.shift_points(
            vehicle_from_reference(shared, "fsae"),
            solver.tractive_table(vehicle_from_reference(shared, "fsae")),
        )
        == []
    )
