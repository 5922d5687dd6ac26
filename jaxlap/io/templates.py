"""Write OpenLAP-layout workbooks: blank templates, or filled from a `jaxlap.Car` or from track shape data.

The sheets, columns and header rows are those of OpenLAP's own workbooks, so OpenLAP can read the files too
(as long as every vehicle row is present, since OpenLAP reads them by position). Each vehicle row has a
one-line help text in the Comment column. Track help lives where track readers do not look: column C of the
``Info`` sheet and cell comments on the header rows of the data sheets.
"""

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import openpyxl
from openpyxl.comments import Comment
from openpyxl.styles import Font

import tyre
from jaxlap._car import Car
from jaxlap._parameters import PARAMETERS
from jaxlap._track import TrackInfo

# The text rows of the Info sheet (the numeric ones, with units and help, come from the parameter table):
# field -> (category, description, help). "drive" goes before the gear shift time, as in OpenLAP; the tyre
# files after the four-wheel numbers.
_TEXT_ROWS = {
    "name": ("General", "Name", "Car name, used in reports."),
    "type": ("", "Type", "Car class, e.g. Open Wheel."),
    "drive": ("Transmission", "Drive Type", "RWD, FWD or AWD."),
    "tyre_front": ("Tyre Model", "Front Tyre File", "Magic Formula .tir (or grid .npz) relative to this file."),
    "tyre_rear": ("", "Rear Tyre File", "Empty for both: the lap uses the friction rows above."),
    "grip_scaling": ("", "Tyre Grip Scaling", "How Tyre Grip Factor scales the tyre data: friction or force."),
}
_BLANK_ONES = ("cl_scale", "cd_scale", "grip_factor", "power_factor")
_BLANK_GEARS = 10
_HEADER_FONT = Font(bold=True)


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _float(x) -> float:
    return float(np.asarray(x))


def _header(sheet, titles: Iterable[str], widths: Iterable[float]) -> None:
    sheet.append(list(titles))
    for cell, width in zip(sheet[1], widths, strict=True):
        cell.font = _HEADER_FONT
        sheet.column_dimensions[cell.column_letter].width = width


def _tyre_files(car: Car | None, path: Path, given: tuple[str, str] | None) -> dict:
    """The tyre rows' values: the `given` file names, or the car's models written beside the workbook (blank
    for a car without tyre models)."""
    if car is None or not car.has_tyre_models:
        return {"tyre_front": None, "tyre_rear": None, "grip_scaling": None if car is None else car.grip_scaling}
    if given is not None:
        return {"tyre_front": given[0], "tyre_rear": given[1], "grip_scaling": car.grip_scaling}
    names = {}
    for axle, file in tyre_file_paths(car, path).items():
        model = getattr(car, axle)
        names[axle] = (tyre.save_tir if isinstance(model, tyre.MagicFormula) else tyre.save_grid)(model, file).name
    return names | {"grip_scaling": car.grip_scaling}


def tyre_file_paths(car: Car, path: Path) -> dict:
    """Where `write_vehicle_workbook` writes `car`'s tyre models beside the workbook `path`: axle ->
    ``<stem>_tyre_front.tir`` and ``<stem>_tyre_rear.tir`` (``.npz`` for grids); empty for a car without them."""
    if not car.has_tyre_models:
        return {}
    return {
        axle: path.with_name(
            f"{path.stem}_{axle}{'.tir' if isinstance(getattr(car, axle), tyre.MagicFormula) else '.npz'}"
        )
        for axle in ("tyre_front", "tyre_rear")
    }


def _append_params(info, params, car: Car | None, text: dict) -> None:
    """Numeric rows in sheet units (blank for a template), the category on the first row of each group."""
    category = None
    for param in params:
        if param.name == "shift_time":
            info.append([*_TEXT_ROWS["drive"][:2], text["drive"], "-", _TEXT_ROWS["drive"][2]])
        if car is None:
            value = 1 if param.name in _BLANK_ONES else None
        else:
            value = _float(getattr(car, param.name)) * param.sheet_factor
        shown = param.category if param.category != category else None
        category = param.category
        info.append([shown, param.row, value, param.sheet_unit, param.help])


def write_vehicle_workbook(path, car: Car | None = None, tyre_files: tuple[str, str] | None = None) -> Path:
    """Write a vehicle workbook in the OpenLAP layout (sheets ``Info`` and ``Torque Curve``).

    Args:
      path: The .xlsx file to write (overwritten).
      car: The car to write; None writes a blank template (multipliers 1, ten empty gear rows, empty torque
        curve). Values are written in the sheet units (mm, %, N/deg, rpm); unknown rows of `car.extra_rows`
        follow. The four-wheel rows (chassis, tyre pressure and camber, tyre files) follow the gear ratios, and
        only for a template or a car with tyre models, so a plain car's workbook stays readable by OpenLAP (which
        takes the Info rows by position and every row after the first gear as a gear). Tyre models are written
        beside the workbook as ``<stem>_tyre_front.tir`` and ``<stem>_tyre_rear.tir`` (``.npz`` for grids).
      tyre_files: (front, rear) tyre file names, relative to the workbook, to write in the tyre rows instead
        of copies of the car's models (the files must hold those models).

    Returns:
      The path written.
    """
    path = Path(path)
    workbook = openpyxl.Workbook()
    info = workbook.active
    info.title = "Info"
    _header(info, ("Category", "Description", "Value", "Unit", "Comment"), (14, 34, 14, 8, 60))
    text = {"name": None, "type": None, "drive": None} if car is None else {f: getattr(car, f) for f in _TEXT_ROWS}
    text |= _tyre_files(car, path, tyre_files)
    for field in ("name", "type"):
        category, description, help_text = _TEXT_ROWS[field]
        info.append([category or None, description, text[field], "-", help_text])
    openlap_rows = [p for p in PARAMETERS if p.row and p.openlap_row]
    _append_params(info, openlap_rows, car, text)
    ratios = [None] * _BLANK_GEARS if car is None else [_float(r) for r in np.asarray(car.gear_ratios)]
    for gear, ratio in enumerate(ratios, start=1):
        help_text = "Gearbox ratio; add rows for more gears, leave empty for fewer." if gear == 1 else None
        info.append([None, f"{_ordinal(gear)} Gear Ratio", ratio, "-", help_text])
    if car is None or car.has_tyre_models:
        _append_params(info, [p for p in PARAMETERS if p.row and not p.openlap_row], car, text)
        for field in ("tyre_front", "tyre_rear", "grip_scaling"):
            row_category, description, help_text = _TEXT_ROWS[field]
            info.append([row_category or None, description, text[field], "-", help_text])
    for description, value, unit in () if car is None else car.extra_rows:
        info.append(["Other", description, value, unit, "Not used by jaxlap."])

    curve = workbook.create_sheet("Torque Curve")
    _header(curve, ("Engine Speed [rpm]", "Torque [Nm]"), (20, 14))
    if car is not None:
        rpm = np.asarray(car.engine_speed, dtype=float) * 60 / (2 * math.pi)
        for speed, torque in zip(rpm, np.asarray(car.engine_torque, dtype=float), strict=True):
            curve.append([float(speed), float(torque)])
    curve["A1"].comment = Comment(
        "Full-load torque curve, one row per point, engine speed strictly increasing.", "jaxlap"
    )
    workbook.save(path)
    return path


_TRACK_INFO = (
    ("Name", "name", "Track name."),
    ("Country", "country", "Country."),
    ("City", "city", "City or venue."),
    ("Type", "type", "E.g. Permanent or Temporary."),
    ("Configuration", "config", "Closed (a lap) or Open (start to finish)."),
    ("Direction", "direction", "Forward or Backward (drive the shape in reverse)."),
    ("Mirror", "mirror", "On swaps left and right, Off keeps them."),
)
_TRACK_SHEETS = (
    (
        "Elevation",
        ("Point [m]", "Elevation [m]"),
        "elevation",
        "Elevation at distances from the start; linear in between.",
    ),
    (
        "Banking",
        ("Point [m]", "Banking [deg]"),
        "banking",
        "Banking angle at distances from the start; linear in between.",
    ),
    (
        "Grip Factors",
        ("Start Point [m]", "Grip Factor [-]"),
        "grip",
        "Track grip multiplier at distances from the start; linear in between.",
    ),
    ("Sectors", ("Start Point [m]", "Sector"), "sectors", "Distance where each sector (1, 2, ...) starts."),
)


def write_track_workbook(
    path,
    shape: Iterable[tuple[str, float, float]] | None = None,
    elevation: Iterable[tuple[float, float]] | None = None,
    banking: Iterable[tuple[float, float]] | None = None,
    grip: Iterable[tuple[float, float]] | None = None,
    sectors: Iterable[tuple[float, int]] | None = None,
    info: Mapping[str, str] | TrackInfo | None = None,
) -> Path:
    """Write a track workbook in OpenLAP's shape-data layout (sheets ``Info``, ``Shape``, ``Elevation``,
    ``Banking``, ``Grip Factors`` and ``Sectors``).

    Args:
      path: The .xlsx file to write (overwritten).
      shape: Sections as (type, length [m], radius [m]), type "Straight", "Left" or "Right", radius 0 for a
        straight. None writes a blank template (headers only, every argument ignored but `info`).
      elevation: (distance [m], elevation [m]) points; None: flat.
      banking: (distance [m], banking [deg]) points; None: no banking.
      grip: (distance [m], grip factor [-]) points; None: 1 everywhere.
      sectors: (start distance [m], sector number) rows; None: one sector.
      info: Name, country, city, type, config, direction and mirror (a `TrackInfo` or a mapping with those
        keys); None: the `TrackInfo` defaults for a filled workbook, empty cells for a blank template.

    Returns:
      The path written.
    """
    path = Path(path)
    shape = None if shape is None else [(str(t), float(length), float(radius)) for t, length, radius in shape]
    if isinstance(info, TrackInfo):
        info = {field: getattr(info, field) for _, field, _ in _TRACK_INFO}
    elif info is None:
        info = {} if shape is None else {field: getattr(TrackInfo(), field) for _, field, _ in _TRACK_INFO}
    workbook = openpyxl.Workbook()
    sheet = workbook.active
    sheet.title = "Info"
    for label, field, help_text in _TRACK_INFO:
        sheet.append([label, info.get(field), help_text])
    sheet.column_dimensions["A"].width = 16
    sheet.column_dimensions["B"].width = 24
    sheet.column_dimensions["C"].width = 50

    sheet = workbook.create_sheet("Shape")
    _header(sheet, ("Type", "Section Length", "Corner Radius"), (12, 16, 16))  # OpenLAP's own headers
    sheet["A1"].comment = Comment(
        "One row per section in driving order: Straight, Left or Right; length in m along the centreline; "
        "corner radius in m (0 for straights). Split a constant-radius corner into a short entry piece, a long "
        "middle piece and a short exit piece so the curvature is constant in the middle.",
        "jaxlap",
    )
    for row in shape or ():
        sheet.append(list(row))

    length = sum(row[1] for row in shape) if shape else 0.0
    defaults = {
        "elevation": [(0.0, 0.0), (length, 0.0)],
        "banking": [(0.0, 0.0), (length, 0.0)],
        "grip": [(0.0, 1.0), (length, 1.0)],
        "sectors": [(0.0, 1)],
    }
    given = {"elevation": elevation, "banking": banking, "grip": grip, "sectors": sectors}
    for title, headers, key, help_text in _TRACK_SHEETS:
        sheet = workbook.create_sheet(title)
        _header(sheet, headers, (16, 16))
        sheet["A1"].comment = Comment(help_text, "jaxlap")
        if shape is not None:
            rows = defaults[key] if given[key] is None else given[key]
            for point, value in rows:
                sheet.append([float(point), int(value) if key == "sectors" else float(value)])
    workbook.save(path)
    return path
