"""Read an OpenLAP vehicle workbook (sheets ``Info`` and ``Torque Curve``) into a `jaxlap.Car`.

Unlike OpenLAP, which takes the ``Info`` rows by position, parameters are found **by name** (the Description
column, compared case- and whitespace-insensitively, with the aliases and canonical names of the parameter table
`jaxlap._parameters.PARAMETERS`), so a missing or extra row never shifts the others. Values are converted to SI
as the Unit column says and range-checked by the table. Rows the reader does not know are kept in
`Car.extra_rows` and reported with one warning.

Besides OpenLAP's rows, the reader takes jaxlap's four-wheel rows (CG height, track widths, roll stiffness, roll
centres, tyre pressures, camber and camber gain, tyre grip factor: see the table), text rows ``Front Tyre File``
and ``Rear Tyre File`` (or ``Tyre File`` for both axles: a ``.tir`` file or a saved coefficient grid ``.npz``,
relative to the workbook) and ``Tyre Grip Scaling`` ("friction" or "force"), ``Centre of Pressure`` (m behind
the front axle) as an alternative to ``Front Aero Distribution``, and ``Tyre Pressure`` (all four tyres) as an
alternative to ``Front Tyre Pressure`` and ``Rear Tyre Pressure``.
"""

import dataclasses
import difflib
import math
import re
import warnings
from pathlib import Path

import jax
import numpy as np

import solver
import tyre
from jaxlap._car import Car
from jaxlap._parameters import AXLE_PAIRS, PARAMETERS, SHEET_UNITS, TABLE, Parameter, Range, unit_key
from jaxlap._params import as_leaf, gear_order_note, range_message, unusual_value_note
from jaxlap._ymd import tested_range_warnings
from jaxlap.io._cells import finite_number, input_file, open_workbook

_GEAR = re.compile(r"^(\d+)\s*(?:st|nd|rd|th)?\s+gear(?:\s+ratio)?$|^gear\s+(\d+)(?:\s+ratio)?$")
_TEXT_ROWS = {
    "name": "name",
    "type": "type",
    "drive type": "drive",
    "drive": "drive",
    "tyre file": "tyre_file",
    "tire file": "tyre_file",
    "front tyre file": "tyre_front",
    "front tire file": "tyre_front",
    "rear tyre file": "tyre_rear",
    "rear tire file": "tyre_rear",
    "tyre grip scaling": "grip_scaling",
    "tire grip scaling": "grip_scaling",
}
#: Centre of pressure, m behind the front axle: read instead of the front aero distribution.
CENTRE_OF_PRESSURE = Parameter(
    "centre_of_pressure", "m", TABLE["wheelbase"].range, "Centre of pressure behind the front axle.",
    "Aerodynamics", 0.01, row="Centre of Pressure", kind="length", sheet_unit="mm",
    aliases=("Center of Pressure", "Aero Centre of Pressure", "Aero Center of Pressure"),
)  # fmt: skip
#: Rev-limited top speeds of race cars, m/s (54..540 km/h): one outside is most likely a ratio, tyre radius or
#: engine speed in the wrong unit (rad/s for rpm divides it by 9.5; a final drive of 35 for 3.5 by 10).
USUAL_TOP_SPEED = Range(15.0, 150.0)


def _key(text) -> str:
    """Normalised row description: lower case, underscores as spaces, single spaces."""
    return " ".join(str(text).replace("_", " ").lower().split())


_ROW_PARAMETERS = (*PARAMETERS, CENTRE_OF_PRESSURE, *(entry for entry, _ in AXLE_PAIRS.values()))
_LOOKUP = {_key(name): p for p in _ROW_PARAMETERS if p.row for name in (p.row, p.name, *p.aliases)}


def _empty(value) -> bool:
    return value is None or (isinstance(value, str) and not value.strip())


def _sheet(workbook, name: str, path: Path):
    if name not in workbook.sheetnames:
        raise ValueError(f"{path}: missing sheet {name!r} (sheets found: {workbook.sheetnames})")
    return workbook[name]


def _read_number(param: Parameter, value, unit, where: str) -> float:
    """The SI value of one numeric row, range-checked by the table."""
    units = SHEET_UNITS[param.kind]
    key = unit_key(unit) or next(iter(units))
    if key not in units:
        raise ValueError(f"{where} ({param.name}): unit {unit!r} not understood, expected one of {list(units)}")
    number = finite_number(value, f"{where} ({param.name})", "a number" if key == "-" else f"a number in {key}")
    si = number * units[key]
    if not param.range.contains(np.asarray(si)):
        in_cell = "" if units[key] == 1 else f": {param.range.in_unit(units[key]).describe(key)}"
        raise ValueError(f"{where}: {range_message(param.name, si)} (cell: {value!r} {key}{in_cell})")
    note = unusual_value_note(param, si)
    if note:
        warnings.warn(f"{where} ({param.name}): {note} (cell: {value!r} {key})", UserWarning, stacklevel=5)
    return si


def _read_info(sheet, path: Path):
    """Parse the ``Info`` sheet: SI values by name, text rows, gear ratios, unknown rows, and the rows of known
    parameters left blank (name -> row number)."""
    values: dict[str, float] = {}
    blank: dict[str, int] = {}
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
            elif not _empty(description) and _key(description) in _LOOKUP:
                blank[_LOOKUP[_key(description)].name] = row_number
            continue
        key = _key(description)
        where = f"{path}: sheet 'Info', row {row_number}, {str(description).strip()!r}"
        if key in seen:
            raise ValueError(f"{where}: parameter already given in row {seen[key]}")
        seen[key] = row_number
        if key in _TEXT_ROWS:
            text[_TEXT_ROWS[key]] = (str(value).strip(), row_number)
        elif gear := _GEAR.match(key):
            ratio = _read_number(TABLE["gear_ratios"], value, "-", where)
            gears.append((int(gear.group(1) or gear.group(3)), ratio, row_number))
        elif key in _LOOKUP:
            param = _LOOKUP[key]
            values[param.name] = _read_number(param, value, unit, where)
        else:
            extra.append((str(description).strip(), str(value), "" if unit is None else str(unit)))
    return values, text, gears, extra, blank


def _aero_balance(values: dict, path: Path) -> None:
    """Turn a centre of pressure into `front_aero_fraction` (the one aero balance parameter)."""
    if CENTRE_OF_PRESSURE.name not in values:
        return
    if "front_aero_fraction" in values:
        raise ValueError(
            f"{path}: sheet 'Info': give either 'Front Aero Distribution' or 'Centre of Pressure', not both"
        )
    x_cp = values.pop(CENTRE_OF_PRESSURE.name)
    if x_cp > values["wheelbase"]:
        raise ValueError(
            f"{path}: sheet 'Info': 'Centre of Pressure' {x_cp:g} m lies behind the rear axle "
            f"(wheelbase {values['wheelbase']:g} m); expected 0..wheelbase"
        )
    values["front_aero_fraction"] = 1.0 - x_cp / values["wheelbase"]


def _axle_pairs(values: dict, path: Path) -> None:
    """Turn a row for both axles (`AXLE_PAIRS`: 'Tyre Pressure') into the front and rear parameters it sets."""
    for name, (entry, pair) in AXLE_PAIRS.items():
        if name not in values:
            continue
        if any(p in values for p in pair):
            rows = " and ".join(repr(TABLE[p].row) for p in pair)
            raise ValueError(f"{path}: sheet 'Info': give either {entry.row!r} (both axles) or {rows}, not both")
        values |= dict.fromkeys(pair, values.pop(name))


def _tyre_file_pressures(values: dict, tyres: dict) -> None:
    """An axle given no tyre pressure takes its .tir file's INFLPRES (else the table's default)."""
    for axle in ("front", "rear"):
        model = tyres.get(f"tyre_{axle}")
        if isinstance(model, tyre.MagicFormula) and f"tyre_pressure_{axle}" not in values:
            values[f"tyre_pressure_{axle}"] = float(model["INFLPRES"])  # the file's inflation pressure


def _load_tyre(name: str, row_number: int, path: Path):
    """A tyre model named by a workbook row: a .tir file or a saved coefficient grid, relative to the workbook."""
    where = f"{path}: sheet 'Info', row {row_number}, tyre file {name!r}"
    try:
        file = input_file((path.parent / name).resolve(), "tyre")
        if file.suffix.lower() == ".tir":
            return tyre.load_tir(file)
        if file.suffix.lower() == ".npz":
            return tyre.load_grid(file)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    raise ValueError(f"{where}: expected a .tir file or a coefficient grid .npz")


def _tyres(text: dict, path: Path) -> dict:
    """`tyre_front`, `tyre_rear` and `grip_scaling` from the text rows (none for a plain OpenLAP car)."""
    both = text.get("tyre_file")
    front, rear = text.get("tyre_front", both), text.get("tyre_rear", both)
    out = {}
    if (front is None) != (rear is None):
        given = "Front" if front else "Rear"
        raise ValueError(f"{path}: sheet 'Info': '{given} Tyre File' given without the other axle's tyre file")
    if front is not None:
        out["tyre_front"] = _load_tyre(*front, path)
        with warnings.catch_warnings():  # one file named for both axles warns once (its own model per axle)
            if (path.parent / front[0]).resolve() == (path.parent / rear[0]).resolve():
                warnings.simplefilter("ignore")
            out["tyre_rear"] = _load_tyre(*rear, path)
    if "grip_scaling" in text:
        mode, row_number = text["grip_scaling"]
        if mode.lower() not in ("force", "friction"):
            raise ValueError(
                f"{path}: sheet 'Info', row {row_number}, 'Tyre Grip Scaling': expected 'friction' or 'force', "
                f"got {mode!r}"
            )
        out["grip_scaling"] = mode.lower()
    return out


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


def _warn_of_unusual_gearing(car: Car, path: Path) -> None:
    """A warning where the car's rev-limited top speed (top gear at the torque curve's last engine speed) is
    outside `USUAL_TOP_SPEED`, naming the rows that set it, and where its gear ratios do not fall from gear to
    gear (`gear_order_note`)."""
    order = gear_order_note(car.gear_ratios)
    if order:
        warnings.warn(f"{path}: sheet 'Info', the Gear rows: {order}", UserWarning, stacklevel=3)
    top = float(solver.rev_limited_top_speed(jax.tree.map(np.asarray, car.vehicle)))
    if not USUAL_TOP_SPEED.contains(np.asarray(top)):
        warnings.warn(
            f"{path}: the gearing gives a rev-limited top speed of {top:.3g} m/s ({top * 3.6:.3g} km/h), outside "
            f"{USUAL_TOP_SPEED.low:g}..{USUAL_TOP_SPEED.high:g} m/s, the usual span of race cars: check the gear "
            "ratios, 'Primary Gear Reduction', 'Final Gear Reduction', 'Tyre Radius' and the engine speed unit "
            "of sheet 'Torque Curve'",
            UserWarning,
            stacklevel=3,
        )


def _header_unit(header, default: str) -> str:
    """The unit in brackets in a column header, e.g. 'Engine Speed [rpm]' -> 'rpm'."""
    found = re.search(r"\[([^\]]*)\]", "" if header is None else str(header))
    return unit_key(found.group(1)) if found else default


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


def _unrecognised(description: str, defaulted: list[Parameter]) -> str:
    """An unrecognised row's description, with the defaulted row it most likely misspells and that default."""
    rows = {name.lower(): param for param in defaulted for name in (param.row, *param.aliases)}
    close = difflib.get_close_matches(str(description).strip().lower(), list(rows), n=1, cutoff=0.8)
    if not close:
        return repr(description)
    param = rows[close[0]]
    unit = "" if param.sheet_unit == "-" else f" {param.sheet_unit}"
    return (
        f"{description!r} (did you mean {param.row!r}? it took its default, {param.default * param.sheet_factor:g}"
        f"{unit})"
    )


def load_vehicle(path) -> Car:
    """Read a vehicle workbook.

    Required ``Info`` rows: every parameter of the table without a default (mass, mass distribution,
    wheelbase, aero, tyre radius, rolling resistance, the six friction rows, efficiencies, primary and final
    reduction), Drive Type and at least a "1st Gear Ratio". Optional rows get the table's defaults (none of them
    changes a plain OpenLAP car's lap). Name defaults to the file name, Type to "".

    Args:
      path: The .xlsx file.

    Returns:
      The car; `Car.speed_grid_points` is OpenLAP's grid length for these ratios.

    Raises:
      ValueError: A missing sheet or required row, a non-numeric or out-of-range value, an unknown unit or
        drive type, no gear ratios, a torque curve with fewer than 2 points, negative torque or engine speeds
        that do not increase strictly, or a missing tyre file. The message names the file, sheet, row and
        parameter.
    """
    path = Path(path)
    workbook = open_workbook(path)
    try:
        if "Shape" in workbook.sheetnames and "Torque Curve" not in workbook.sheetnames:
            raise ValueError(
                f"{path}: a track workbook (sheet 'Shape', no sheet 'Torque Curve'), not a vehicle: the vehicle comes "
                "first, then the track"
            )
        values, text, gears, extra, blank = _read_info(_sheet(workbook, "Info", path), path)
        _aero_balance(values, path)
        _axle_pairs(values, path)
        tyres = _tyres(text, path)
        _tyre_file_pressures(values, tyres)
        defaulted = []  # the optional rows that took the table's default
        for param in PARAMETERS:
            if param.name in values or param.vector:
                continue
            if param.default is None:
                what = f"required parameter {param.row!r} ({param.name})"
                where = f", row {blank[param.name]}: {what} is blank" if param.name in blank else f": missing {what}"
                raise ValueError(f"{path}: sheet 'Info'{where}, expected {param.range.describe(param.sheet_unit)}")
            values[param.name] = param.default
            defaulted.append(param)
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
            f"{path}: sheet 'Info': rows not recognised (kept as the car's extra rows, unused): "
            + ", ".join(_unrecognised(d, defaulted) for d, _, _ in extra),
            stacklevel=2,
        )
    car = Car(
        **{name: as_leaf(value) for name, value in values.items()},
        gear_ratios=as_leaf(ratios),
        engine_speed=as_leaf(engine_speed),
        engine_torque=as_leaf(engine_torque),
        **tyres,
        drive=drive.upper(),
        name=text.get("name", (path.stem,))[0],
        type=text.get("type", ("",))[0],
        extra_rows=tuple(extra),
        source=str(path),
    )
    if car.tyre_front is not None:
        for note in tested_range_warnings(car):
            warnings.warn(f"{path}: {note}", stacklevel=2)
    _warn_of_unusual_gearing(car, path)
    points = solver.speed_grid_points(car.vehicle)
    if points < 2:
        raise ValueError(
            f"{path}: sheet 'Torque Curve': the engine speed range gives a vehicle speed range under "
            f"{2 * solver.SPEED_STEP:.3f} m/s; expected a wider torque curve"
        )
    return dataclasses.replace(car, speed_grid_points=points)
