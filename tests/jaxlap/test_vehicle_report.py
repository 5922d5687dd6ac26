"""Vehicle report (figures and text) and the vehicle report figures."""

import dataclasses
import math

import pytest

import jaxlap
import solver
from jaxlap._vehicle_report import format_vehicle_report, vehicle_report, workbook_grip_warnings
from jaxlap.plots.vehicle import plot_vehicle


@pytest.fixture(scope="module")
def car():
    return jaxlap.load_vehicle(jaxlap.examples.vehicle)


@pytest.fixture(scope="module")
def report(car):
    return vehicle_report(car)


def test_report_fields(car, report):
    veh = car.vehicle
    assert report["name"] == car.name
    assert report["mass_kg"] == pytest.approx(float(veh.mass))
    assert report["front_mass_pct"] == pytest.approx(100 * float(veh.front_mass_fraction))
    assert report["cl_a_m2"] == pytest.approx(float(veh.cl * veh.cl_scale * veh.frontal_area))
    assert report["cd_a_m2"] == pytest.approx(float(veh.cd * veh.cd_scale * veh.frontal_area))
    assert report["front_aero_pct"] == pytest.approx(100 * float(veh.front_aero_fraction))
    assert report["cg_height_m"] == float(car.cg_height) and report["tyre_radius_m"] == float(veh.tyre_radius)
    assert report["drive"] == veh.drive
    assert report["rev_limited_top_speed_mps"] == pytest.approx(float(solver.rev_limited_top_speed(veh)))
    assert 0 < report["top_speed_reached_mps"] <= report["drag_limited_top_speed_mps"] + 1e-3
    assert report["drag_limited_top_speed_mps"] <= report["rev_limited_top_speed_mps"] + 1e-6
    assert 0 < report["time_0_100_kph_s"] < report["time_75m_s"] < 10
    assert report["braking_distance_m"] > 0
    assert report["peak_power_W"] >= max(float(t * w) for t, w in zip(veh.engine_torque, veh.engine_speed)) * (1 - 1e-6)
    assert report["peak_torque_Nm"] == pytest.approx(float(max(veh.engine_torque)))


def test_report_gears(car, report):
    gears = report["gears"]
    assert [g["gear"] for g in gears] == list(range(1, car.vehicle.n_gears + 1))
    assert gears[-1]["upshift_speed_mps"] is None
    shifts = gears[:-1]
    speeds = [g["upshift_speed_mps"] for g in shifts]
    assert speeds == sorted(speeds)
    for g in shifts:
        assert g["rpm_after"] < g["rpm_before"] <= report["max_rpm"] * (1 + 1e-6)
        overall = float(car.vehicle.primary_drive * car.vehicle.final_drive) * g["ratio"]
        assert g["overall_ratio"] == pytest.approx(overall)
        wheel_rpm = g["upshift_speed_mps"] / float(car.vehicle.tyre_radius) * 60 / (2 * math.pi)
        assert g["rpm_before"] == pytest.approx(wheel_rpm * overall, rel=0.02)


def test_formatted_report_has_units(report):
    text = format_vehicle_report(report)
    assert report["name"] in text
    for unit in ("kg", "m^2", "N*m", "kW", "rpm", "m/s", "km/h", " s", " m "):
        assert unit in text
    assert f"{report['time_0_100_kph_s']:.3f} s" in text
    assert len(text.splitlines()) == 19 + len(report["gears"])
    assert "CG height               280 mm" in text and "tyre radius             228.0 mm" in text
    # The straight-line figures use the workbook's friction rows, which a tyre-based lap does not: it says so.
    assert "grip                    workbook friction rows (OpenDRAG): mu_x 1.500, mu_y 1.600" in text
    assert "the lap uses the tyre models' steady-state mu instead" in text
    side = "FSAE_Defaults.tir (a left tyre: a car mirrors it for its right wheels), both axles"
    assert f"tyres                   {side}" in text and "tyre pressure           83.0 kPa, both axles" in text
    grid_rear = {**report["tyres"], "rear": {"name": "coefficient grid", "tyre_side": None, "tyre_pressure_Pa": 95e3}}
    split = format_vehicle_report({**report, "tyres": grid_rear})
    assert "; rear coefficient grid\n" in split and "tyre pressure           front 83.0 kPa; rear 95.0 kPa" in split
    plain = format_vehicle_report({**report, "tyres": None})  # an OpenLAP car without tyre models
    assert "tyres" not in plain and len(plain.splitlines()) == 17 + len(report["gears"])


def test_a_figure_the_straight_line_test_never_reaches_says_so(car, report):
    # A final drive of 40 caps the car below 100 km/h: the solver's NaN becomes None (JSON null), the text says so.
    slow = vehicle_report(jaxlap.with_params(car, final_drive=40.0))
    assert slow["rev_limited_top_speed_mps"] < 100 / 3.6 and slow["time_0_100_kph_s"] is None
    assert "0-100 km/h              not reached" in format_vehicle_report(slow)
    assert "nan" not in format_vehicle_report({**report, "braking_distance_m": None}).lower()


def test_gears_out_of_order_warn_and_the_straight_line_test_still_runs(car, report):
    # Gear 2 shorter than gear 1: the car pulls away in gear 2 (no shift standing still, where the rolling
    # resistance used to push it backwards and end the run at 0 km/h).
    with pytest.warns(UserWarning, match=r"'gear_ratios': gear 2 \(2\.75\) is not taller than gear 1 \(2\)"):
        swapped = jaxlap.with_params(car, gear_ratios=[2.0, 2.75, 1.67, 1.44, 1.3, 1.21])
    drag = vehicle_report(swapped)
    assert drag["top_speed_reached_mps"] == pytest.approx(report["top_speed_reached_mps"], rel=1e-3)
    # The shift table says where the ideal gear choice goes (gear 2 pulls best from rest, then 1, then 3).
    assert [g["upshift_to_gear"] for g in report["gears"]] == [2, 3, 4, 5, 6, None]
    assert "(into gear" not in format_vehicle_report(report)
    assert "(into gear" in format_vehicle_report(drag)
    assert drag["time_0_100_kph_s"] == pytest.approx(report["time_0_100_kph_s"], rel=0.02)


def test_a_car_without_workbook_grip_at_its_weight_is_named(car):
    # 5000 kg on the bundled car's load-sensitive workbook friction: mu turns negative at its tyre load, so the
    # straight-line test never moves off; named, and "not reached" rather than nan.
    with pytest.warns(UserWarning, match="usual span"):
        heavy = jaxlap.with_params(car, mass=5000.0)
    with pytest.warns(UserWarning, match=r"the workbook's mu_x at the car's static tyre load \(12262 N\) is -1\.94"):
        report = vehicle_report(heavy)
    assert report["top_speed_reached_mps"] is None
    assert "top speed reached       not reached" in format_vehicle_report(report)
    assert workbook_grip_warnings(car) == []  # the bundled car at its own mass


def test_plot_vehicle_writes_pngs(car, tmp_path):
    paths = plot_vehicle(car, tmp_path / "figures")
    assert [p.name for p in paths] == ["vehicle_tractive_force.png", "vehicle_engine.png", "vehicle_ggv.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size > 10_000


def test_the_straight_line_test_on_the_tyre_models_grip(car, report, capsys, tmp_path):
    """--friction tyre runs the test on the steady-state mu the lap uses (jaxlap.steady_mu's, load-independent):
    less grip than the bundled workbook's rows, so a longer stop from the same top speed."""
    from jaxlap.cli import main

    tyred = vehicle_report(car, "tyre")
    mu_y = float(jaxlap.steady_mu(car).mu)
    assert f"mu_y {mu_y:.3f}" in tyred["grip"] and tyred["grip"].startswith("tyre models' steady-state mu")
    assert mu_y < float(car.mu_y) and tyred["braking_distance_m"] > report["braking_distance_m"]
    assert "(--friction tyre)" in report["grip"]
    assert main(["vehicle", "--friction", "tyre", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"mu_y {mu_y:.3f}" in out and (tmp_path / "vehicle_ggv.png").exists()
    with pytest.raises(ValueError, match="has no tyre models"):
        vehicle_report(dataclasses.replace(car, tyre_front=None, tyre_rear=None), "tyre")
    with pytest.raises(ValueError, match="found no steady-state friction coefficient"):  # as the lap says, not mu 0
        vehicle_report(jaxlap.with_params(car, **{"tyre.LMUY": 0.001}), "tyre")
