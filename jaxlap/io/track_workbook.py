"""Reader for the OpenTRACK shape-data workbook (sheets Info, Shape, Elevation, Banking, Grip Factors,
Sectors).

The layout is OpenLAP's (`openlap.md` §A2): Info holds seven values in column B by position, Shape holds one
segment per row (Type, Section Length [m], Corner Radius [m]) under a header row, and the four point sheets
hold (position [m], value) pairs under a header row. Rows whose cells are all empty are ignored, as OpenLAP
does; a Shape row with a blank cell is an error (OpenLAP drops it, silently shortening the track) and a point
row with a blank cell is dropped with a warning.
"""

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np

from .._parameters import MULTIPLIER
from .._track import TrackInfo
from ._cells import finite_number, open_workbook

SEGMENT_TYPES = {"straight": 0, "left": 1, "right": -1}
INFO_FIELDS = ("name", "country", "city", "type", "config", "direction", "mirror")
INFO_LABELS = ("Name", "Country", "City", "Type", "Configuration", "Direction", "Mirror")
INFO_CHOICES = {"config": ("Closed", "Open"), "direction": ("Forward", "Backward"), "mirror": ("On", "Off")}


@dataclasses.dataclass(frozen=True)
class ShapeData:
    """The contents of a shape-data workbook, as plain NumPy arrays in the workbook's units.

    Attributes:
      info: Name, country, city, type, configuration, direction and mirror from the Info sheet.
      segment_type: Segment type per Shape row: 0 straight, +1 left, -1 right, shape (m,).
      length: Section length per segment, m, shape (m,).
      radius: Corner radius per segment, m (`inf` for straights), shape (m,).
      elevation: (point [m], elevation [m]) pairs, shape (k, 2).
      banking: (point [m], banking [deg]) pairs, shape (k, 2).
      grip: (start point [m], grip factor [-]) pairs, shape (k, 2).
      sectors: (start point [m], sector number) pairs, shape (k, 2).
    """

    info: TrackInfo
    segment_type: np.ndarray
    length: np.ndarray
    radius: np.ndarray
    elevation: np.ndarray
    banking: np.ndarray
    grip: np.ndarray
    sectors: np.ndarray


def check_choice(value, choices: tuple[str, ...], where: str) -> str:
    """Return `value` spelled as in `choices` (case-insensitive), or raise a ValueError naming `where`."""
    text = "" if value is None else str(value).strip()
    for choice in choices:
        if text.lower() == choice.lower():
            return choice
    got = "a blank cell" if not text else repr(value)
    raise ValueError(f"{where}: got {got}, expected one of {', '.join(map(repr, choices))}")


def _data_rows(sheet, columns: tuple[str, ...], where: str, blank_is_error: bool):
    """Yield (spreadsheet row number, cells) for the rows below the header that are not entirely empty.

    A row with some but not all of its cells empty (`columns` names them) is an error if `blank_is_error`, and
    otherwise skipped with a warning; OpenLAP omits it silently.
    """
    width = len(columns)
    for row_number, row in enumerate(sheet.iter_rows(min_row=2, max_col=width, values_only=True), start=2):
        cells = tuple(row) + (None,) * (width - len(row))
        empty = [c is None or (isinstance(c, str) and not c.strip()) for c in cells]
        if all(empty):
            continue
        if any(empty):
            blank = ", ".join(f"column {'ABC'[i]} ({name})" for i, name in enumerate(columns) if empty[i])
            if blank_is_error:
                raise ValueError(f"{where}, row {row_number}: blank {blank}; fill it in or delete the row")
            warnings.warn(f"{where}, row {row_number}: blank {blank}; row ignored", UserWarning, stacklevel=3)
            continue
        yield row_number, cells


BANKING_LIMIT_DEG = 90.0  # a road banked this far is a wall: a larger figure is a typo
MAX_GRADE = 0.3  # rise per metre: the steepest circuits climb about 0.2 (Eau Rouge 0.18); more is a typo


def _warn_of_steep_grades(elevation: np.ndarray, where: str) -> None:
    """A warning where the elevation between two consecutive points climbs or falls more than `MAX_GRADE`."""
    if elevation.shape[0] < 2:
        return
    grades = np.diff(elevation[:, 1]) / np.diff(elevation[:, 0])
    k = int(np.argmax(np.abs(grades)))
    if abs(grades[k]) > MAX_GRADE:
        (x0, z0), (x1, z1) = elevation[k], elevation[k + 1]
        warnings.warn(
            f"{where}: the elevation goes from {z0:g} m at point {x0:g} m to {z1:g} m at point {x1:g} m, a grade of "
            f"{100 * grades[k]:.0f} % (circuits stay within about 20 %): a typo, or millimetres?",
            UserWarning,
            stacklevel=4,
        )


def _read_info(sheet, where: str, path: Path) -> TrackInfo:
    rows = list(sheet.iter_rows(min_row=1, max_row=7, max_col=2, values_only=True))
    values = [(row[1] if len(row) > 1 else None) for row in rows] + [None] * (7 - len(rows))
    fields = {}
    for row_number, (field, label, value) in enumerate(zip(INFO_FIELDS, INFO_LABELS, values), start=1):
        cell = f"{where}, row {row_number} (cell B{row_number}), parameter {label}"
        if field in INFO_CHOICES:
            fields[field] = check_choice(value, INFO_CHOICES[field], cell)
        else:
            fields[field] = "" if value is None else str(value).strip()
    fields["name"] = fields["name"] or path.stem
    return TrackInfo(**fields, source=str(path), mode="shape data")


def _read_points(sheet, where: str, label: str) -> np.ndarray:
    points = []
    for row_number, (a, b) in _data_rows(sheet, ("point [m]", label), where, blank_is_error=False):
        cell = f"{where}, row {row_number}"
        value = finite_number(b, f"{cell}, column B ({label})")
        if label == "Grip Factor [-]" and not MULTIPLIER.contains(value):
            raise ValueError(f"{cell}, column B ({label}): expected a grip factor {MULTIPLIER.describe()}, got {value}")
        if label == "Banking [deg]" and not abs(value) < BANKING_LIMIT_DEG:
            raise ValueError(
                f"{cell}, column B ({label}): expected a banking angle in degrees within "
                f"(-{BANKING_LIMIT_DEG:g}, {BANKING_LIMIT_DEG:g}), got {value}"
            )
        if label == "Sector" and (value < 1 or value != round(value)):
            raise ValueError(f"{cell}, column B ({label}): expected a positive integer, got {value}")
        if label == "Sector" and value - (points[-1][1] if points else 0.0) not in (0.0, 1.0):
            before = f"after sector {points[-1][1]:g}" if points else "in the first row"
            raise ValueError(
                f"{cell}, column B ({label}): sector {value:g} {before}; sectors are numbered 1, 2, 3, ... in order "
                "along the track"
            )
        points.append((finite_number(a, f"{cell}, column A (point [m])"), value))
        if len(points) > 1 and points[-1][0] <= points[-2][0]:
            raise ValueError(
                f"{cell}: point {points[-1][0]} m must be greater than the previous point {points[-2][0]} m"
            )
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


#: Corner radii below this are far tighter than any car turns (an FSAE hairpin is about 4.5 m; the 2019 endurance
#: track's tightest pieces are 1.3 m), m: most likely a unit or typing mistake.
MIN_CORNER_RADIUS = 0.5


def _read_shape(sheet, where: str):
    types, lengths, radii = [], [], []
    columns = ("segment Type", "Section Length [m]", "Corner Radius [m]")
    for row_number, (kind, length, radius) in _data_rows(sheet, columns, where, blank_is_error=True):
        cell = f"{where}, row {row_number}"
        seg = check_choice(kind, ("Straight", "Left", "Right"), f"{cell}, column A (segment Type)").lower()
        length = finite_number(length, f"{cell}, column B (Section Length [m])")
        radius = finite_number(radius, f"{cell}, column C (Corner Radius [m])")
        if length <= 0:
            raise ValueError(f"{cell}, column B (Section Length [m]): expected a length > 0 m, got {length}")
        if seg == "straight":
            if radius != 0:
                warnings.warn(
                    f"{cell}: Straight with Corner Radius {radius} m (expected 0); treated as a straight",
                    UserWarning,
                    stacklevel=3,
                )
            radius = math.inf
        elif radius <= 0:
            raise ValueError(
                f"{cell}, column C (Corner Radius [m]): a {seg.capitalize()} corner needs a radius > 0 m, got {radius}"
            )
        elif radius < MIN_CORNER_RADIUS:
            warnings.warn(
                f"{cell}, column C (Corner Radius [m]): a radius of {radius:g} m is tighter than any car turns (below "
                f"{MIN_CORNER_RADIUS:g} m): check the unit (metres) and the row",
                UserWarning,
                stacklevel=3,
            )
        types.append(SEGMENT_TYPES[seg])
        lengths.append(length)
        radii.append(radius)
    if not types:
        raise ValueError(f"{where}: empty Shape sheet; expected at least one segment row (Type, Length, Radius)")
    return np.asarray(types, dtype=np.int64), np.asarray(lengths), np.asarray(radii)


def read_track_workbook(path: str | Path) -> ShapeData:
    """Read an OpenTRACK shape-data workbook.

    Empty Elevation, Banking, Grip Factors or Sectors sheets default to a flat, unbanked track with grip 1
    and a single sector.

    Args:
      path: The .xlsx file.

    Returns:
      The workbook contents (`ShapeData`), banking still in degrees.

    Raises:
      ValueError: A file that is not a readable .xlsx workbook, a missing sheet, a Shape row with a blank cell,
        an Info value other than Closed/Open, Forward/Backward, On/Off, an unknown segment type, a section length
        <= 0, a corner radius <= 0, an empty Shape sheet, a non-numeric cell, point positions that do not
        increase, a grip factor outside (0, 5], a banking of 90 deg or more, or a sector that is not a positive
        integer or out of order (1, 2, 3, ... along the track).
        The message names the file, sheet, row and parameter.
    """
    path = Path(path)
    workbook = open_workbook(path)
    try:
        if "Torque Curve" in workbook.sheetnames and "Shape" not in workbook.sheetnames:
            raise ValueError(
                f"{path}: a vehicle workbook (sheet 'Torque Curve', no sheet 'Shape'), not a track: the vehicle comes "
                "first, then the track"
            )
        sheets = {}
        for name in ("Info", "Shape", "Elevation", "Banking", "Grip Factors", "Sectors"):
            if name not in workbook.sheetnames:
                raise ValueError(
                    f"{path}: missing sheet {name!r} (found {workbook.sheetnames}); "
                    "not an OpenTRACK shape-data workbook?"
                )
            sheets[name] = workbook[name]
        info = _read_info(sheets["Info"], f"{path}: sheet 'Info'", path)
        segment_type, length, radius = _read_shape(sheets["Shape"], f"{path}: sheet 'Shape'")
        points = {
            name: _read_points(sheets[name], f"{path}: sheet {name!r}", label)
            for name, label in (
                ("Elevation", "Elevation [m]"),
                ("Banking", "Banking [deg]"),
                ("Grip Factors", "Grip Factor [-]"),
                ("Sectors", "Sector"),
            )
        }
    finally:
        workbook.close()
    _warn_of_steep_grades(points["Elevation"], f"{path}: sheet 'Elevation'")
    defaults = {"Elevation": 0.0, "Banking": 0.0, "Grip Factors": 1.0, "Sectors": 1.0}
    for name, value in defaults.items():
        if points[name].shape[0] == 0:
            points[name] = np.array([[0.0, value]])
    return ShapeData(
        info=info,
        segment_type=segment_type,
        length=length,
        radius=radius,
        elevation=points["Elevation"],
        banking=points["Banking"],
        grip=points["Grip Factors"],
        sectors=points["Sectors"],
    )
