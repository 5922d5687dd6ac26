"""Tests of the OpenLAP vehicle workbook reader."""

import json
import math
import warnings

import numpy as np
import openpyxl
import pytest

from jaxlap.io.vehicle_workbook import load_vehicle

# Our own test car, in OpenLAP sheet units: (description, value, unit).
ROWS = [
    ("Name", "Test Car", "-"),
    ("Type", "Open Wheel", "-"),
    ("Total Mass", 280, "kg"),
    ("Front Mass Distribution", 46, "%"),
    ("Wheelbase", 1530, "mm"),
    ("Steering Rack Ratio", 4.8, "-"),
    ("Lift Coefficient CL", -3.1, "-"),
    ("Drag Coefficient CD", -1.25, "-"),
    ("CL Scale Multiplier", 1, "-"),
    ("CD Scale Multiplier", 1, "-"),
    ("Front Aero Distribution", 44, "%"),
    ("Frontal Area", 1.05, "m2"),
    ("Air Density", 1.2, "kg/m3"),
    ("Disc Outer Diameter", 210, "mm"),
    ("Pad Height", 28, "mm"),
    ("Pad Friction Coefficient", 0.42, "-"),
    ("Caliper Number of Pistons", 2, "-"),
    ("Caliper Piston Diameter", 30, "mm"),
    ("Master Cylinder Piston Diameter", 16, "mm"),
    ("Pedal Ratio", 5, "-"),
    ("Grip Factor Multiplier", 1, "-"),
    ("Tyre Radius", 230, "mm"),
    ("Rolling Resistance", -0.01, "-"),
    ("Longitudinal Friction Coefficient", 1.45, "-"),
    ("Longitudinal Friction Load Rating", 75, "kg"),
    ("Longitudinal Friction Sensitivity", 0.0002, "1/N"),
    ("Lateral Friction Coefficient", 1.55, "-"),
    ("Lateral Friction Load Rating", 75, "kg"),
    ("Lateral Friction Sensitivity", 0.00025, "1/N"),
    ("Front Cornering Stiffness", 310, "N/deg"),
    ("Rear Cornering Stiffness", 340, "N/deg"),
    ("Power Factor Multiplier", 1, "-"),
    ("Thermal Efficiency", 0.28, "-"),
    ("Fuel Lower Heating Value", 4.3e7, "J/kg"),
    ("Drive Type", "RWD", "-"),
    ("Gear Shift Time", 0.04, "s"),
    ("Primary Gear Efficiency", 0.98, "-"),
    ("Final Gear Efficiency", 0.94, "-"),
    ("Gearbox Efficiency", 0.97, "-"),
    ("Primary Gear Reduction", 2.0, "-"),
    ("Final Gear Reduction", 3.2, "-"),
    ("1st Gear Ratio", 2.6, "-"),
    ("2nd Gear Ratio", 1.9, "-"),
    ("3rd Gear Ratio", 1.5, "-"),
    ("4th Gear Ratio", 1.25, "-"),
]
TORQUE = [(4000, 40.0), (8000, 58.0), (12000, 48.0)]


def write(path, rows=ROWS, torque=TORQUE, sheets=("Info", "Torque Curve"), torque_header=None):
    """Write a small vehicle workbook in the OpenLAP layout."""
    workbook = openpyxl.Workbook()
    workbook.remove(workbook.active)
    if "Info" in sheets:
        info = workbook.create_sheet("Info")
        info.append(["Category", "Description", "Value", "Unit", "Comment"])
        for description, value, unit in rows:
            info.append([None, description, value, unit, None])
    if "Torque Curve" in sheets:
        curve = workbook.create_sheet("Torque Curve")
        curve.append(list(torque_header or ("Engine Speed [rpm]", "Torque [Nm]")))
        for row in torque:
            curve.append(list(row))
    workbook.save(path)
    return path


def replace(description, value, unit=None, rows=ROWS):
    """ROWS with one value (and optionally its unit) changed."""
    return [(d, value, unit or u) if d == description else (d, v, u) for d, v, u in rows]


def without(description, rows=ROWS):
    return [row for row in rows if row[0] != description]


def test_reads_by_name_and_converts_to_si(tmp_path):
    car = load_vehicle(write(tmp_path / "car.xlsx"))
    v = car.vehicle
    assert (car.name, car.type, v.drive, car.extra_rows) == ("Test Car", "Open Wheel", "RWD", ())
    assert float(v.front_mass_fraction) == pytest.approx(0.46)
    assert float(v.wheelbase) == pytest.approx(1.53)
    assert float(v.brake_piston_diameter) == pytest.approx(0.030)
    assert float(v.master_cylinder_diameter) == pytest.approx(0.016)
    assert float(v.front_cornering_stiffness) == pytest.approx(310 * 180 / math.pi)
    np.testing.assert_allclose(v.engine_speed, np.array([4000, 8000, 12000]) * 2 * math.pi / 60)
    np.testing.assert_allclose(v.gear_ratios, [2.6, 1.9, 1.5, 1.25])
    speeds = np.array([4000, 12000]) * 2 * math.pi / 60 * 0.23 / (2.0 * 3.2 * np.array([2.6, 1.25]))
    assert v.speed_grid_points == math.floor((speeds[1] - speeds[0]) / (0.5 / 3.6))


def test_missing_and_extra_rows_do_not_shift_parameters(tmp_path):
    reference = load_vehicle(write(tmp_path / "full.xlsx")).vehicle
    rows = without("Pedal Ratio")
    rows.insert(5, ("Seat Colour", "red", "-"))
    rows.insert(20, ("Anti-roll Bar Stiffness", 120, "N*m/deg"))
    rows.insert(21, ("Pedal Ratoi", 5, "-"))  # a misspelt optional row: its parameter takes the default
    with pytest.warns(UserWarning, match="Seat Colour.*Anti-roll Bar Stiffness") as record:
        car = load_vehicle(write(tmp_path / "edited.xlsx", rows=rows))
    assert "'Pedal Ratoi' (did you mean 'Pedal Ratio'? it took its default, 4)" in str(record[0].message)
    assert car.extra_rows == (
        ("Seat Colour", "red", "-"),
        ("Anti-roll Bar Stiffness", "120", "N*m/deg"),
        ("Pedal Ratoi", "5", "-"),
    )
    assert float(car.vehicle.pedal_ratio) == 4.0  # documented default
    for field in (
        "tyre_radius",
        "mu_x",
        "final_drive",
        "mass",
        "gearbox_efficiency",
        "rear_cornering_stiffness",
    ):
        assert float(getattr(car.vehicle, field)) == float(getattr(reference, field)), field
    np.testing.assert_array_equal(car.vehicle.gear_ratios, reference.gear_ratios)


def test_order_case_whitespace_aliases_and_units(tmp_path):
    rows = list(reversed(ROWS))
    rows = replace("Total Mass", 280, rows=rows)
    rows = [("  total   MASS ", v, u) if d == "Total Mass" else (d, v, u) for d, v, u in rows]
    rows = [("Tire Radius", 0.23, "m") if d == "Tyre Radius" else (d, v, u) for d, v, u in rows]
    rows = replace("Front Cornering Stiffness", 310 * 180 / math.pi, "N/rad", rows)
    rows = replace("Drive Type", "awd", rows=rows)
    reference = load_vehicle(write(tmp_path / "ref.xlsx")).vehicle
    vehicle = load_vehicle(write(tmp_path / "car.xlsx", rows=rows)).vehicle
    assert vehicle.drive == "AWD"
    for field in ("mass", "tyre_radius", "front_cornering_stiffness"):
        assert float(getattr(vehicle, field)) == pytest.approx(float(getattr(reference, field)), rel=1e-12)
    np.testing.assert_array_equal(vehicle.gear_ratios, reference.gear_ratios)


def test_optional_rows_get_defaults_and_any_number_of_gears(tmp_path):
    optional = ("Disc Outer Diameter", "Gear Shift Time", "Fuel Lower Heating Value", "CL Scale Multiplier")
    rows = [row for row in ROWS if row[0] not in optional]
    rows += [(f"{n}th Gear Ratio", 1.2 - 0.01 * n, "-") for n in range(5, 13)]
    vehicle = load_vehicle(write(tmp_path / "car.xlsx", rows=rows)).vehicle
    assert float(vehicle.brake_disc_diameter) == 0.25 and float(vehicle.shift_time) == 0.01
    assert float(vehicle.fuel_lhv) == 4.72e7 and float(vehicle.cl_scale) == 1.0
    assert vehicle.n_gears == 12


def test_empty_gear_rows_are_dropped(tmp_path):
    rows = ROWS + [("5th Gear Ratio", None, "-"), ("6th Gear Ratio", None, "-")]
    assert load_vehicle(write(tmp_path / "car.xlsx", rows=rows)).vehicle.n_gears == 4


@pytest.mark.parametrize(
    ("rows", "torque", "match"),
    [
        (without("Air Density"), TORQUE, r"missing required parameter 'Air Density'.*kg/m3"),
        (without("Drive Type"), TORQUE, r"missing required parameter 'Drive Type'"),
        (replace("Total Mass", "heavy"), TORQUE, r"row 4, 'Total Mass' \(mass\): expected a number in kg, got 'heavy'"),
        (replace("Total Mass", "300,5"), TORQUE, r"got '300,5'; write the decimal point as '\.'"),
        (
            replace("Total Mass", None),
            TORQUE,
            r"row 4: required parameter 'Total Mass' \(mass\) is blank, expected > 0",
        ),
        (replace("Total Mass", 0), TORQUE, r"row 4, 'Total Mass': parameter 'mass' must be > 0 kg, got 0"),
        (replace("Total Mass", -5), TORQUE, r"row 4.*mass"),
        (
            replace("Front Mass Distribution", 120),
            TORQUE,
            r"row 5.*'front_mass_fraction' must be within 0\.\.1, got 1\.2 \(cell: 120 %: within 0\.\.100 %\)",
        ),
        (replace("Front Mass Distribution", -1), TORQUE, r"row 5.*front_mass_fraction"),
        (replace("Tyre Radius", 0), TORQUE, r"row 23, 'Tyre Radius': parameter 'tyre_radius' must be > 0 m, got 0"),
        (replace("Gearbox Efficiency", 0), TORQUE, r"row 40.*gearbox_efficiency.*\(0, 1\]"),
        (replace("Final Gear Efficiency", 1.2), TORQUE, r"row 39.*final_efficiency.*\(0, 1\]"),
        (replace("Primary Gear Reduction", 0), TORQUE, r"row 41.*primary_drive.*> 0"),
        (
            replace("2nd Gear Ratio", -1.9),
            TORQUE,
            r"row 44, '2nd Gear Ratio': parameter 'gear_ratios' must be > 0",
        ),
        (replace("2nd Gear Ratio", "x"), TORQUE, r"row 44, '2nd Gear Ratio' \(gear_ratios\): expected a number, got"),
        (without("2nd Gear Ratio"), TORQUE, r"gear 3 given but gear 2 is missing"),
        ([r for r in ROWS if "Gear Ratio" not in r[0]], TORQUE, r"no gear ratios"),
        (
            replace("Drive Type", "4WD"),
            TORQUE,
            r"row 36, 'Drive Type' \(drive\): expected 'RWD', 'FWD' or 'AWD'",
        ),
        (replace("Wheelbase", 1.5, "ft"), TORQUE, r"row 6.*wheelbase.*unit 'ft'"),
        (ROWS + [("Total Mass", 300, "kg")], TORQUE, r"'Total Mass': parameter already given in row 4"),
        (ROWS, [(4000, 40.0), (4000, 50.0)], r"'Torque Curve', row 3, engine speed.*strictly increasing"),
        (ROWS, [(4000, 40.0), (3000, 50.0)], r"'Torque Curve', row 3.*strictly increasing"),
        (ROWS, [(4000, 40.0), (8000, -1.0)], r"'Torque Curve', row 3, torque.*>= 0"),
        (ROWS, [(4000, 40.0), (8000, None), (9000, 30.0)], r"'Torque Curve', row 3, torque.*got a blank cell"),
        (ROWS, [(4000, 40.0), ("fast", 1.0)], r"'Torque Curve', row 3, engine speed"),
        (ROWS, [(4000, 40.0)], r"'Torque Curve': expected at least 2 points"),
    ],
)
def test_bad_input(tmp_path, rows, torque, match):
    path = write(tmp_path / "bad.xlsx", rows=rows, torque=torque)
    with pytest.raises(ValueError, match=match) as info:
        load_vehicle(path)
    assert "bad.xlsx" in str(info.value)


@pytest.mark.parametrize("sheet", ["Info", "Torque Curve"])
def test_missing_sheet(tmp_path, sheet):
    path = write(tmp_path / "bad.xlsx", sheets=({"Info", "Torque Curve"} - {sheet}))
    with pytest.raises(ValueError, match=rf"bad.xlsx: missing sheet '{sheet}'"):
        load_vehicle(path)


def test_torque_curve_units(tmp_path):
    header = ("Engine Speed [rad/s]", "Torque [N m]")
    torque = [(100.0, 40.0), (1000.0, 50.0)]
    vehicle = load_vehicle(write(tmp_path / "car.xlsx", torque=torque, torque_header=header)).vehicle
    np.testing.assert_allclose(vehicle.engine_speed, [100.0, 1000.0])
    with pytest.raises(ValueError, match=r"row 1: engine speed unit 'rps'"):
        load_vehicle(write(tmp_path / "bad.xlsx", torque=torque, torque_header=("Speed [rps]", "Torque [Nm]")))


# summary.json key -> (Vehicle field, factor from the summary's unit to SI)
SUMMARY = {
    "M": ("mass", 1),
    "df": ("front_mass_fraction", 1),
    "L": ("wheelbase", 1),
    "rack": ("steering_rack_ratio", 1),
    "Cl": ("cl", 1),
    "Cd": ("cd", 1),
    "factor_Cl": ("cl_scale", 1),
    "factor_Cd": ("cd_scale", 1),
    "da": ("front_aero_fraction", 1),
    "A": ("frontal_area", 1),
    "rho": ("air_density", 1),
    "br_disc_d": ("brake_disc_diameter", 1),
    "br_pad_h": ("brake_pad_height", 1),
    "br_pad_mu": ("brake_pad_mu", 1),
    "br_nop": ("brake_pistons", 1),
    "br_pist_d": ("brake_piston_diameter", 1e-3),
    "br_mast_d": ("master_cylinder_diameter", 1e-3),
    "br_ped_r": ("pedal_ratio", 1),
    "factor_grip": ("grip_factor", 1),
    "tyre_radius": ("tyre_radius", 1),
    "Cr": ("rolling_resistance", 1),
    "mu_x": ("mu_x", 1),
    "mu_x_M": ("mu_x_load_rating", 1),
    "sens_x": ("mu_x_sensitivity", 1),
    "mu_y": ("mu_y", 1),
    "mu_y_M": ("mu_y_load_rating", 1),
    "sens_y": ("mu_y_sensitivity", 1),
    "CF": ("front_cornering_stiffness", 180 / math.pi),
    "CR": ("rear_cornering_stiffness", 180 / math.pi),
    "factor_power": ("power_factor", 1),
    "n_thermal": ("thermal_efficiency", 1),
    "fuel_LHV": ("fuel_lhv", 1),
    "shift_time": ("shift_time", 1),
    "n_primary": ("primary_efficiency", 1),
    "n_final": ("final_efficiency", 1),
    "n_gearbox": ("gearbox_efficiency", 1),
    "ratio_primary": ("primary_drive", 1),
    "ratio_final": ("final_drive", 1),
}
CASES = [
    ("Formula 1.xlsx", "Formula_1__Spa-Francorchamps"),
    ("caltech-fsae/FSAE Car.xlsx", "FSAE_Car__2019_Endurance"),
]


@pytest.mark.parametrize(("workbook", "case"), CASES)
def test_reference_vehicles(shared, workbook, case):
    reference = json.loads((shared / "reference/openlap" / case / "summary.json").read_text())["vehicle"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        car = load_vehicle(shared / "data/openlap" / workbook)
    v = car.vehicle
    for key, (field, factor) in SUMMARY.items():
        assert float(getattr(v, field)) == pytest.approx(reference[key] * factor, rel=1e-12), key
    np.testing.assert_allclose(v.gear_ratios, np.atleast_1d(reference["ratio_gearbox"]), rtol=1e-12)
    assert v.n_gears == reference["nog"]
    assert (car.name, car.type, v.drive) == (reference["name"], reference["type"], reference["drive"])
    speed = np.outer(1 / (v.primary_drive * v.gear_ratios * v.final_drive), v.engine_speed) * v.tyre_radius
    assert speed.min() == pytest.approx(reference["v_min"], rel=1e-12)
    assert speed.max() == pytest.approx(reference["v_max"], rel=1e-12)
    grid = np.loadtxt(
        shared / "reference/openlap" / case / "vehicle_tractive_force.csv",
        delimiter=",",
        skiprows=1,
        usecols=0,
    )
    assert v.speed_grid_points == grid.shape[0] - 1  # the reference grid has the extra v = 0 point


def test_a_value_outside_the_usual_span_of_race_cars_warns(tmp_path):
    """Most often a unit mistake: 1800 with the unit m instead of mm."""
    path = write(tmp_path / "car.xlsx", rows=replace("Wheelbase", 1800, "m"))
    with pytest.warns(UserWarning, match=r"'Wheelbase' \(wheelbase\): 1800 m is outside 0.5..5 m, the usual span"):
        assert float(load_vehicle(path).wheelbase) == 1800.0


def test_a_gearing_outside_the_usual_top_speeds_warns(tmp_path):
    """A final drive of 32 for 3.2: top gear at 12000 rpm gives 1256.6 rad/s / (2.0 * 32 * 1.25) * 0.23 m = 3.61 m/s."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_vehicle(write(tmp_path / "car.xlsx"))  # 36.1 m/s
    path = write(tmp_path / "slow.xlsx", rows=replace("Final Gear Reduction", 32))
    with pytest.warns(UserWarning, match=r"slow\.xlsx: the gearing gives a rev-limited top speed of 3\.61 m/s \(13"):
        load_vehicle(path)


def test_one_tyre_file_for_both_axles_warns_once(tmp_path):
    from jaxlap import examples

    text = examples.tyre.read_text()
    side = next(line for line in text.splitlines() if line.split("=")[0].strip() == "TYRESIDE")
    (tmp_path / "t.tir").write_text(text.replace(side, "TYRESIDE = 'MIDDLE'"))
    path = write(tmp_path / "car.xlsx", rows=[*ROWS, ("Tyre File", "t.tir", "-")])
    with pytest.warns(UserWarning) as record:
        car = load_vehicle(path)
    assert sum("TYRESIDE" in str(w.message) for w in record) == 1
    assert car.tyre_front is not car.tyre_rear
