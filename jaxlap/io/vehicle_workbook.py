"""Read an OpenLAP vehicle workbook (sheets ``Info`` and ``Torque Curve``) into a `jaxlap.Car`.

Unlike OpenLAP, which takes the ``Info`` rows by position, parameters are found **by name** (the Description
column, compared case- and whitespace-insensitively, with a few aliases and the `solver.Vehicle` field names
themselves), so a missing or extra row never shifts the others. Values are converted to SI as the Unit column
says. Rows the reader does not know are kept in `Car.extra_rows` and reported with one warning.
"""

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import openpyxl

import solver
from jaxlap._car import Car
from jaxlap.io._cells import finite_number

#: Speed step of OpenLAP's tractive-force grid, m/s (0.5 km/h).
SPEED_GRID_STEP = 0.5 / 3.6

# Unit strings (normalised: lower case, no spaces, "^"/"²"/"³" removed) to SI factors, per kind of quantity.
# The first unit of each kind is the one OpenLAP workbooks use.
_UNITS: dict[str, dict[str, float]] = {
    "-": {"-": 1.0},
    "mass": {"kg": 1.0},
    "percent": {"%": 0.01, "-": 1.0},
    "length": {"mm": 1e-3, "cm": 1e-2, "m": 1.0},
    "area": {"m2": 1.0},
    "density": {"kg/m3": 1.0},
    "1/N": {"1/n": 1.0},
    "stiffness": {"n/deg": 180.0 / math.pi, "n/rad": 1.0},
    "energy": {"j/kg": 1.0, "kj/kg": 1e3, "mj/kg": 1e6},
    "time": {"s": 1.0, "ms": 1e-3},
}


@dataclass(frozen=True)
class Param:
    """One scalar row of the ``Info`` sheet.

    Attributes:
      field: `solver.Vehicle` field name.
      description: Description in OpenLAP workbooks.
      kind: Key of `_UNITS`: which units the row may have.
      check: Allowed range: "positive" (> 0), "fraction" (0..1), "efficiency" (0 < x <= 1) or "" (any).
      default: SI value used when the row is absent; None = required.
      aliases: Other accepted descriptions.
      unit: Unit written in new workbooks (one of the kind's units, as displayed).
      help: One-line help written in the Comment column of new workbooks.
      category: Category column of new workbooks (on the first row of each group).
    """

    field: str
    description: str
    kind: str = "-"
    check: str = ""
    default: float | None = None
    aliases: tuple[str, ...] = ()
    unit: str = "-"
    help: str = ""
    category: str = ""

    @property
    def sheet_factor(self) -> float:
        """Factor from the SI value to the value in `unit`."""
        return 1.0 / _UNITS[self.kind][_unit_key(self.unit)]


#: The numeric ``Info`` rows, in OpenLAP order. Rows with a default are optional because they do not change
#: the lap: brakes (post-processing only), cornering stiffness (steering post-processing), fuel
#: (post-processing), shift time (straight-line test only), and the scale multipliers (a missing multiplier
#: means no scaling).
PARAMS: tuple[Param, ...] = (
    Param(
        "mass",
        "Total Mass",
        "mass",
        "positive",
        aliases=("Mass", "Vehicle Mass"),
        unit="kg",
        help="Car with driver and fluids.",
        category="Inertia",
    ),
    Param(
        "front_mass_fraction",
        "Front Mass Distribution",
        "percent",
        "fraction",
        aliases=("Front Weight Distribution", "Weight Distribution Front"),
        unit="%",
        help="Share of the static weight on the front axle.",
    ),
    Param(
        "wheelbase",
        "Wheelbase",
        "length",
        "positive",
        unit="mm",
        help="Front to rear axle distance.",
        category="Dimensions",
    ),
    Param(
        "steering_rack_ratio",
        "Steering Rack Ratio",
        "-",
        "positive",
        aliases=("Steering Ratio",),
        unit="-",
        help="Steering-wheel angle per road-wheel angle.",
        category="Steering",
    ),
    Param(
        "cl",
        "Lift Coefficient CL",
        "-",
        aliases=("Lift Coefficient", "CL"),
        unit="-",
        help="Negative means downforce.",
        category="Aerodynamics",
    ),
    Param(
        "cd",
        "Drag Coefficient CD",
        "-",
        aliases=("Drag Coefficient", "CD"),
        unit="-",
        help="Negative (drag opposes motion).",
    ),
    Param("cl_scale", "CL Scale Multiplier", "-", default=1.0, unit="-", help="Scales CL; 1 leaves it unchanged."),
    Param("cd_scale", "CD Scale Multiplier", "-", default=1.0, unit="-", help="Scales CD; 1 leaves it unchanged."),
    Param(
        "front_aero_fraction",
        "Front Aero Distribution",
        "percent",
        "fraction",
        unit="%",
        help="Share of the downforce on the front axle.",
    ),
    Param("frontal_area", "Frontal Area", "area", "positive", unit="m2", help="Reference area of CL and CD."),
    Param(
        "air_density", "Air Density", "density", "positive", unit="kg/m3", help="About 1.225 at sea level and 15 degC."
    ),
    Param(
        "brake_disc_diameter",
        "Disc Outer Diameter",
        "length",
        "positive",
        0.25,
        unit="mm",
        help="Same on every corner; reports only.",
        category="Brakes",
    ),
    Param(
        "brake_pad_height", "Pad Height", "length", "positive", 0.04, unit="mm", help="Radial pad height; reports only."
    ),
    Param(
        "brake_pad_mu",
        "Pad Friction Coefficient",
        "-",
        "positive",
        0.45,
        unit="-",
        help="Pad on disc, typically 0.4-0.5.",
    ),
    Param(
        "brake_pistons",
        "Caliper Number of Pistons",
        "-",
        "positive",
        6.0,
        aliases=("Calliper Number of Pistons",),
        unit="-",
        help="Pistons per calliper.",
    ),
    Param(
        "brake_piston_diameter",
        "Caliper Piston Diameter",
        "length",
        "positive",
        0.04,
        aliases=("Calliper Piston Diameter",),
        unit="mm",
        help="Same for every piston.",
    ),
    Param(
        "master_cylinder_diameter",
        "Master Cylinder Piston Diameter",
        "length",
        "positive",
        0.025,
        aliases=("Master Cylinder Diameter",),
        unit="mm",
        help="Same front and rear.",
    ),
    Param(
        "pedal_ratio",
        "Pedal Ratio",
        "-",
        "positive",
        4.0,
        unit="-",
        help="Foot lever arm over master-cylinder lever arm.",
    ),
    Param(
        "grip_factor",
        "Grip Factor Multiplier",
        "-",
        "positive",
        1.0,
        unit="-",
        help="Scales friction coefficients and sensitivities.",
        category="Tyres",
    ),
    Param(
        "tyre_radius",
        "Tyre Radius",
        "length",
        "positive",
        aliases=("Tire Radius", "Wheel Radius"),
        unit="mm",
        help="Loaded rolling radius, all four tyres.",
    ),
    Param(
        "rolling_resistance",
        "Rolling Resistance",
        "-",
        aliases=("Rolling Resistance Coefficient",),
        unit="-",
        help="Negative; about -0.01 for racing slicks.",
    ),
    Param(
        "mu_x",
        "Longitudinal Friction Coefficient",
        "-",
        "positive",
        unit="-",
        help="Peak braking/traction mu at the rated load.",
    ),
    Param(
        "mu_x_load_rating",
        "Longitudinal Friction Load Rating",
        "mass",
        "positive",
        unit="kg",
        help="Load per tyre where mu_x holds.",
    ),
    Param(
        "mu_x_sensitivity",
        "Longitudinal Friction Sensitivity",
        "1/N",
        unit="1/N",
        help="Drop of mu per N above the rated load; positive.",
    ),
    Param(
        "mu_y", "Lateral Friction Coefficient", "-", "positive", unit="-", help="Peak cornering mu at the rated load."
    ),
    Param(
        "mu_y_load_rating",
        "Lateral Friction Load Rating",
        "mass",
        "positive",
        unit="kg",
        help="Load per tyre where mu_y holds.",
    ),
    Param(
        "mu_y_sensitivity",
        "Lateral Friction Sensitivity",
        "1/N",
        unit="1/N",
        help="Drop of mu per N above the rated load; positive.",
    ),
    Param(
        "front_cornering_stiffness",
        "Front Cornering Stiffness",
        "stiffness",
        "positive",
        900.0 * 180 / math.pi,
        unit="N/deg",
        help="Per tyre; steering reports only.",
    ),
    Param(
        "rear_cornering_stiffness",
        "Rear Cornering Stiffness",
        "stiffness",
        "positive",
        900.0 * 180 / math.pi,
        unit="N/deg",
        help="Per tyre; steering reports only.",
    ),
    Param(
        "power_factor",
        "Power Factor Multiplier",
        "-",
        "positive",
        1.0,
        unit="-",
        help="Scales engine force; 1 leaves it unchanged.",
        category="Engine",
    ),
    Param(
        "thermal_efficiency",
        "Thermal Efficiency",
        "-",
        "efficiency",
        0.3,
        unit="-",
        help="Fuel energy to work, 0..1; fuel reports only.",
    ),
    Param(
        "fuel_lhv",
        "Fuel Lower Heating Value",
        "energy",
        "positive",
        4.72e7,
        aliases=("Fuel LHV",),
        unit="J/kg",
        help="About 4.4e7 for petrol; fuel reports only.",
    ),
    Param(
        "shift_time",
        "Gear Shift Time",
        "time",
        default=0.01,
        aliases=("Shift Time",),
        unit="s",
        help="Straight-line test only; the lap shifts instantly.",
    ),
    Param(
        "primary_efficiency",
        "Primary Gear Efficiency",
        "-",
        "efficiency",
        unit="-",
        help="0..1; about 0.98 for spur gears.",
    ),
    Param(
        "final_efficiency",
        "Final Gear Efficiency",
        "-",
        "efficiency",
        aliases=("Final Drive Efficiency",),
        unit="-",
        help="0..1; about 0.95 for a chain.",
    ),
    Param("gearbox_efficiency", "Gearbox Efficiency", "-", "efficiency", unit="-", help="0..1; about 0.97."),
    Param(
        "primary_drive",
        "Primary Gear Reduction",
        "-",
        "positive",
        aliases=("Primary Reduction",),
        unit="-",
        help="Crankshaft to gearbox input shaft.",
    ),
    Param(
        "final_drive",
        "Final Gear Reduction",
        "-",
        "positive",
        aliases=("Final Drive Ratio", "Final Drive"),
        unit="-",
        help="Gearbox output to wheels.",
    ),
)

_CHECKS = {
    "positive": (lambda x: x > 0, "a number > 0"),
    "fraction": (lambda x: 0 <= x <= 1, "a number in 0..100 %"),
    "efficiency": (lambda x: 0 < x <= 1, "a number in (0, 1]"),
    "": (math.isfinite, "a finite number"),
}
_GEAR = re.compile(r"^(\d+)\s*(?:st|nd|rd|th)?\s+gear(?:\s+ratio)?$|^gear\s+(\d+)(?:\s+ratio)?$")
_TEXT_ROWS = {"name": "name", "type": "type", "drive type": "drive", "drive": "drive"}


def _key(text) -> str:
    """Normalised row description: lower case, underscores as spaces, single spaces."""
    return " ".join(str(text).replace("_", " ").lower().split())


def _unit_key(unit) -> str:
    """Normalised unit string ('' for an empty cell)."""
    text = "" if unit is None else str(unit).lower()
    return text.replace(" ", "").replace("^", "").replace("²", "2").replace("³", "3").replace("·", "")


_LOOKUP = {_key(name): p for p in PARAMS for name in (p.description, p.field, *p.aliases)}


def _empty(value) -> bool:
    return value is None or (isinstance(value, str) and not value.strip())


def _sheet(workbook, name: str, path: Path):
    if name not in workbook.sheetnames:
        raise ValueError(f"{path}: missing sheet {name!r} (sheets found: {workbook.sheetnames})")
    return workbook[name]


def _read_info(sheet, path: Path):
    """Parse the ``Info`` sheet: SI values by field, text rows, gear ratios and unknown rows."""
    values: dict[str, float] = {}
    seen: dict[str, int] = {}
    text: dict[str, tuple[str, int]] = {}
    gears: list[tuple[int, float, int]] = []
    extra: list[tuple[str, str, str]] = []
    for row_number, row in enumerate(sheet.iter_rows(min_row=2, max_col=4, values_only=True), start=2):
        row = tuple(row) + (None,) * (4 - len(row))
        _, description, value, unit = row[:4]
        if _empty(value) or _empty(description):
            if not _empty(value):
                extra.append(("", str(value), "" if unit is None else str(unit)))
            continue
        key = _key(description)
        where = f"{path}: sheet 'Info', row {row_number}, {str(description).strip()!r}"
        if key in seen:
            raise ValueError(f"{where}: parameter already given in row {seen[key]}")
        seen[key] = row_number
        if key in _TEXT_ROWS:
            text[_TEXT_ROWS[key]] = (str(value).strip(), row_number)
        elif gear := _GEAR.match(key):
            ratio = finite_number(value, f"{where} (gear ratio)", "a gear ratio > 0")
            if ratio <= 0:
                raise ValueError(f"{where} (gear ratio): expected a gear ratio > 0, got {value!r}")
            gears.append((int(gear.group(1) or gear.group(3)), ratio, row_number))
        elif key in _LOOKUP:
            param = _LOOKUP[key]
            units = _UNITS[param.kind]
            unit_key = _unit_key(unit) or next(iter(units))
            if unit_key not in units:
                raise ValueError(
                    f"{where} ({param.field}): unit {unit!r} not understood, expected one of {list(units)}"
                )
            check, expected = _CHECKS[param.check]
            number = finite_number(value, f"{where} ({param.field})", f"{expected} in {unit_key}")
            si = number * units[unit_key]
            if not check(si):
                raise ValueError(f"{where} ({param.field}): expected {expected}, got {value!r} {unit_key}")
            values[param.field] = si
        else:
            extra.append((str(description).strip(), str(value), "" if unit is None else str(unit)))
    return values, text, gears, extra


def _gear_ratios(gears: list[tuple[int, float, int]], path: Path) -> list[float]:
    """Gear ratios in gear order; the gear numbers must be 1..n."""
    if not gears:
        raise ValueError(
            f"{path}: sheet 'Info': no gear ratios (rows '1st Gear Ratio', '2nd Gear Ratio', ...; "
            "expected at least one number > 0)"
        )
    gears = sorted(gears)
    for expected, (number, _, row_number) in enumerate(gears, start=1):
        if number != expected:
            raise ValueError(
                f"{path}: sheet 'Info', row {row_number}: gear {number} given but gear {expected} "
                "is missing (gears must be numbered 1..n)"
            )
    return [ratio for _, ratio, _ in gears]


def _header_unit(header, default: str) -> str:
    """The unit in brackets in a column header, e.g. 'Engine Speed [rpm]' -> 'rpm'."""
    found = re.search(r"\[([^\]]*)\]", "" if header is None else str(header))
    return _unit_key(found.group(1)) if found else default


def _read_torque_curve(sheet, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Engine speeds (rad/s) and torques (N*m) of the ``Torque Curve`` sheet."""
    rows = sheet.iter_rows(max_col=2, values_only=True)
    header = tuple(next(rows, ())) + (None, None)
    speed_unit = _header_unit(header[0], "rpm")
    speed_factors = {"rpm": 2 * math.pi / 60, "rad/s": 1.0}
    if speed_unit not in speed_factors:
        raise ValueError(
            f"{path}: sheet 'Torque Curve', row 1: engine speed unit {speed_unit!r} not understood, "
            "expected 'rpm' or 'rad/s'"
        )
    if _header_unit(header[1], "nm") not in ("nm", "n*m", "n.m", "n-m"):
        raise ValueError(f"{path}: sheet 'Torque Curve', row 1: torque unit must be N*m, got {header[1]!r}")
    speeds, torques = [], []
    for row_number, row in enumerate(rows, start=2):
        row = tuple(row) + (None, None)
        if _empty(row[0]) and _empty(row[1]):
            continue
        where = f"{path}: sheet 'Torque Curve', row {row_number}"
        speed = finite_number(row[0], f"{where}, engine speed", f"an engine speed in {speed_unit}")
        torque = finite_number(row[1], f"{where}, torque", "a torque >= 0 in N*m")
        if torque < 0:
            raise ValueError(f"{where}, torque: expected a torque >= 0 in N*m, got {row[1]!r}")
        if speeds and speed * speed_factors[speed_unit] <= speeds[-1]:
            raise ValueError(
                f"{where}, engine speed: expected engine speeds strictly increasing, got {row[0]!r} "
                "after a larger or equal value"
            )
        speeds.append(speed * speed_factors[speed_unit])
        torques.append(torque)
    if len(speeds) < 2:
        raise ValueError(
            f"{path}: sheet 'Torque Curve': expected at least 2 points (engine speed, torque), got {len(speeds)}"
        )
    return np.asarray(speeds), np.asarray(torques)


def speed_grid_points(
    engine_speed: np.ndarray,
    gear_ratios: np.ndarray,
    primary_drive: float,
    final_drive: float,
    tyre_radius: float,
) -> int:
    """Length of OpenLAP's tractive-force speed grid (without the v = 0 point).

    Args:
      engine_speed: Torque-curve engine speeds, rad/s.
      gear_ratios: Gearbox ratios, -.
      primary_drive: Primary reduction, -.
      final_drive: Final drive reduction, -.
      tyre_radius: Tyre radius, m.

    Returns:
      floor((v_max - v_min) / (0.5 km/h)), with v_min and v_max the lowest and highest vehicle speed over all
      gears and torque-curve points.
    """
    speed = np.outer(1.0 / (primary_drive * np.asarray(gear_ratios) * final_drive), engine_speed) * tyre_radius
    return math.floor((speed.max() - speed.min()) / SPEED_GRID_STEP)


def load_vehicle(path) -> Car:
    """Read an OpenLAP vehicle workbook.

    Required ``Info`` rows: Total Mass, Front Mass Distribution, Wheelbase, Steering Rack Ratio, Lift and Drag
    Coefficient, Front Aero Distribution, Frontal Area, Air Density, Tyre Radius, Rolling Resistance, the six
    friction rows, Drive Type, the three efficiencies, Primary and Final Gear Reduction and at least a "1st
    Gear Ratio". Optional rows and their defaults (none changes the lap): CL/CD Scale, Grip Factor and Power
    Factor Multiplier 1; Disc Outer Diameter 250 mm, Pad Height 40 mm, Pad Friction Coefficient 0.45, Caliper
    Number of Pistons 6, Caliper Piston Diameter 40 mm, Master Cylinder Piston Diameter 25 mm, Pedal Ratio 4;
    Front/Rear Cornering Stiffness 900 N/deg; Thermal Efficiency 0.3, Fuel Lower Heating Value 4.72e7 J/kg;
    Gear Shift Time 0.01 s. Name defaults to the file name, Type to "".

    Args:
      path: The .xlsx file.

    Returns:
      The car; `Car.vehicle.speed_grid_points` is OpenLAP's grid length for these ratios.

    Raises:
      ValueError: A missing sheet or required row, a non-numeric or out-of-range value, an unknown unit or
        drive type, no gear ratios, or a torque curve with fewer than 2 points, negative torque or engine
        speeds that do not increase strictly. The message names the file, sheet, row and parameter.
    """
    path = Path(path)
    workbook = openpyxl.load_workbook(path, read_only=True, data_only=True)
    try:
        values, text, gears, extra = _read_info(_sheet(workbook, "Info", path), path)
        for param in PARAMS:
            if param.field not in values:
                if param.default is None:
                    unit = next(iter(_UNITS[param.kind]))
                    raise ValueError(
                        f"{path}: sheet 'Info': missing required parameter {param.description!r} "
                        f"({param.field}), expected {_CHECKS[param.check][1]} in {unit}"
                    )
                values[param.field] = param.default
        if "drive" not in text:
            raise ValueError(
                f"{path}: sheet 'Info': missing required parameter 'Drive Type' (drive), expected 'RWD', 'FWD' or 'AWD'"
            )
        drive, row_number = text["drive"]
        if drive.upper() not in ("RWD", "FWD", "AWD"):
            raise ValueError(
                f"{path}: sheet 'Info', row {row_number}, 'Drive Type' (drive): expected 'RWD', 'FWD' "
                f"or 'AWD', got {drive!r}"
            )
        ratios = _gear_ratios(gears, path)
        engine_speed, engine_torque = _read_torque_curve(_sheet(workbook, "Torque Curve", path), path)
    finally:
        workbook.close()
    if extra:
        warnings.warn(
            f"{path}: sheet 'Info': rows not recognised, kept in Car.extra_rows: "
            + ", ".join(f"{d!r}" for d, _, _ in extra),
            stacklevel=2,
        )
    points = speed_grid_points(
        engine_speed,
        np.asarray(ratios),
        values["primary_drive"],
        values["final_drive"],
        values["tyre_radius"],
    )
    if points < 2:
        raise ValueError(
            f"{path}: sheet 'Torque Curve': the engine speed range gives a vehicle speed range under "
            f"{2 * SPEED_GRID_STEP:.3f} m/s; expected a wider torque curve"
        )
    vehicle = solver.Vehicle(
        **{name: jnp.asarray(value) for name, value in values.items()},
        gear_ratios=jnp.asarray(ratios),
        engine_speed=jnp.asarray(engine_speed),
        engine_torque=jnp.asarray(engine_torque),
        drive=drive.upper(),
        speed_grid_points=points,
    )
    return Car(
        vehicle=vehicle,
        name=text.get("name", (path.stem,))[0],
        type=text.get("type", ("",))[0],
        extra_rows=tuple(extra),
        source=str(path),
    )
