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

from jaxlap._car import Car
from jaxlap._track import TrackInfo

# (category, description, field, unit, factor from SI to the sheet unit, help). Fields "name", "type" and
# "drive" are text rows; the numeric ones are scaled by the factor.
_VEHICLE_ROWS = (
    ("General", "Name", "name", "-", None, "Car name, used in reports."),
    ("", "Type", "type", "-", None, "Car class, e.g. Open Wheel."),
    ("Inertia", "Total Mass", "mass", "kg", 1.0, "Car with driver and fluids."),
    (
        "",
        "Front Mass Distribution",
        "front_mass_fraction",
        "%",
        100.0,
        "Share of the static weight on the front axle.",
    ),
    ("Dimensions", "Wheelbase", "wheelbase", "mm", 1e3, "Front to rear axle distance."),
    (
        "Steering",
        "Steering Rack Ratio",
        "steering_rack_ratio",
        "-",
        1.0,
        "Steering-wheel angle per road-wheel angle.",
    ),
    ("Aerodynamics", "Lift Coefficient CL", "cl", "-", 1.0, "Negative means downforce."),
    ("", "Drag Coefficient CD", "cd", "-", 1.0, "Negative (drag opposes motion)."),
    ("", "CL Scale Multiplier", "cl_scale", "-", 1.0, "Scales CL; 1 leaves it unchanged."),
    ("", "CD Scale Multiplier", "cd_scale", "-", 1.0, "Scales CD; 1 leaves it unchanged."),
    (
        "",
        "Front Aero Distribution",
        "front_aero_fraction",
        "%",
        100.0,
        "Share of the downforce on the front axle.",
    ),
    ("", "Frontal Area", "frontal_area", "m2", 1.0, "Reference area of CL and CD."),
    ("", "Air Density", "air_density", "kg/m3", 1.0, "About 1.225 at sea level and 15 degC."),
    (
        "Brakes",
        "Disc Outer Diameter",
        "brake_disc_diameter",
        "mm",
        1e3,
        "Same on every corner; reports only.",
    ),
    ("", "Pad Height", "brake_pad_height", "mm", 1e3, "Radial pad height; reports only."),
    ("", "Pad Friction Coefficient", "brake_pad_mu", "-", 1.0, "Pad on disc, typically 0.4-0.5."),
    ("", "Caliper Number of Pistons", "brake_pistons", "-", 1.0, "Pistons per calliper."),
    ("", "Caliper Piston Diameter", "brake_piston_diameter", "mm", 1e3, "Same for every piston."),
    ("", "Master Cylinder Piston Diameter", "master_cylinder_diameter", "mm", 1e3, "Same front and rear."),
    ("", "Pedal Ratio", "pedal_ratio", "-", 1.0, "Foot lever arm over master-cylinder lever arm."),
    (
        "Tyres",
        "Grip Factor Multiplier",
        "grip_factor",
        "-",
        1.0,
        "Scales friction coefficients and sensitivities.",
    ),
    ("", "Tyre Radius", "tyre_radius", "mm", 1e3, "Loaded rolling radius, all four tyres."),
    ("", "Rolling Resistance", "rolling_resistance", "-", 1.0, "Negative; about -0.01 for racing slicks."),
    (
        "",
        "Longitudinal Friction Coefficient",
        "mu_x",
        "-",
        1.0,
        "Peak braking/traction mu at the rated load.",
    ),
    (
        "",
        "Longitudinal Friction Load Rating",
        "mu_x_load_rating",
        "kg",
        1.0,
        "Load per tyre where mu_x holds.",
    ),
    (
        "",
        "Longitudinal Friction Sensitivity",
        "mu_x_sensitivity",
        "1/N",
        1.0,
        "Drop of mu per N above the rated load; positive.",
    ),
    ("", "Lateral Friction Coefficient", "mu_y", "-", 1.0, "Peak cornering mu at the rated load."),
    ("", "Lateral Friction Load Rating", "mu_y_load_rating", "kg", 1.0, "Load per tyre where mu_y holds."),
    (
        "",
        "Lateral Friction Sensitivity",
        "mu_y_sensitivity",
        "1/N",
        1.0,
        "Drop of mu per N above the rated load; positive.",
    ),
    (
        "",
        "Front Cornering Stiffness",
        "front_cornering_stiffness",
        "N/deg",
        math.pi / 180,
        "Per tyre; steering reports only.",
    ),
    (
        "",
        "Rear Cornering Stiffness",
        "rear_cornering_stiffness",
        "N/deg",
        math.pi / 180,
        "Per tyre; steering reports only.",
    ),
    (
        "Engine",
        "Power Factor Multiplier",
        "power_factor",
        "-",
        1.0,
        "Scales engine force; 1 leaves it unchanged.",
    ),
    (
        "",
        "Thermal Efficiency",
        "thermal_efficiency",
        "-",
        1.0,
        "Fuel energy to work, 0..1; fuel reports only.",
    ),
    ("", "Fuel Lower Heating Value", "fuel_lhv", "J/kg", 1.0, "About 4.4e7 for petrol; fuel reports only."),
    ("Transmission", "Drive Type", "drive", "-", None, "RWD, FWD or AWD."),
    ("", "Gear Shift Time", "shift_time", "s", 1.0, "Straight-line test only; the lap shifts instantly."),
    ("", "Primary Gear Efficiency", "primary_efficiency", "-", 1.0, "0..1; about 0.98 for spur gears."),
    ("", "Final Gear Efficiency", "final_efficiency", "-", 1.0, "0..1; about 0.95 for a chain."),
    ("", "Gearbox Efficiency", "gearbox_efficiency", "-", 1.0, "0..1; about 0.97."),
    ("", "Primary Gear Reduction", "primary_drive", "-", 1.0, "Crankshaft to gearbox input shaft."),
    ("", "Final Gear Reduction", "final_drive", "-", 1.0, "Gearbox output to wheels."),
)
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


def write_vehicle_workbook(path, car: Car | None = None) -> Path:
    """Write a vehicle workbook in the OpenLAP layout (sheets ``Info`` and ``Torque Curve``).

    Args:
      path: The .xlsx file to write (overwritten).
      car: The car to write; None writes a blank template (multipliers 1, ten empty gear rows, empty torque
        curve). Values are written in the sheet units (mm, %, N/deg, rpm); unknown rows of `car.extra_rows`
        follow the gear ratios.

    Returns:
      The path written.
    """
    path = Path(path)
    workbook = openpyxl.Workbook()
    info = workbook.active
    info.title = "Info"
    _header(info, ("Category", "Description", "Value", "Unit", "Comment"), (14, 34, 14, 8, 60))
    vehicle = None if car is None else car.vehicle
    for category, description, field, unit, factor, help_text in _VEHICLE_ROWS:
        if vehicle is None:
            value = 1 if field in _BLANK_ONES else None
        elif field in ("name", "type"):
            value = getattr(car, field)
        elif field == "drive":
            value = vehicle.drive
        else:
            value = _float(getattr(vehicle, field)) * factor
        info.append([category or None, description, value, unit, help_text])
    ratios = [None] * _BLANK_GEARS if vehicle is None else [_float(r) for r in np.asarray(vehicle.gear_ratios)]
    for gear, ratio in enumerate(ratios, start=1):
        help_text = "Gearbox ratio; add rows for more gears, leave empty for fewer." if gear == 1 else None
        info.append([None, f"{_ordinal(gear)} Gear Ratio", ratio, "-", help_text])
    for description, value, unit in () if car is None else car.extra_rows:
        info.append(["Other", description, value, unit, "Not used by jaxlap's point-mass model."])

    curve = workbook.create_sheet("Torque Curve")
    _header(curve, ("Engine Speed [rpm]", "Torque [Nm]"), (20, 14))
    if vehicle is not None:
        rpm = np.asarray(vehicle.engine_speed, dtype=float) * 60 / (2 * math.pi)
        for speed, torque in zip(rpm, np.asarray(vehicle.engine_torque, dtype=float), strict=True):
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
    _header(sheet, ("Type", "Section Length", "Corner Radius"), (12, 16, 16))
    sheet["A1"].comment = Comment(
        "One row per section in driving order: Straight, Left or Right; length in m along the centreline; "
        "corner radius in m (0 for straights). Split a constant-radius corner into a short entry piece, a "
        "long "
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
