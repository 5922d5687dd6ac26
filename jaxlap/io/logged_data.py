"""Reader for the OpenTRACK logged-data CSV and its pre-processing into coarse track channels.

File layout (`openlap.md` §A3): lines 1-12 are a header whose value is the second field (2 Name, 3 Country, 4
City, 5 Type, 6 Config, 7 Direction, 8 Mirror, 9 Export Frequency [Hz]; line 12 holds the units), line 13 is
skipped, and line 14 onwards holds the data columns by position: distance, speed, yaw velocity, lateral
acceleration, elevation, banking, grip factor, sector. CRLF and LF line endings are both accepted.
"""

import csv
import dataclasses
import io
import math
import warnings
from pathlib import Path

import numpy as np

from solver import G

from .._parameters import MULTIPLIER
from .._track import TrackInfo
from ._cells import finite_number
from .track_workbook import BANKING_LIMIT_DEG, INFO_CHOICES, MAX_GRADE, check_choice

#: Default moving-average window of a logged-data track, s.
FILTER_DT = 0.1

# Curvature source by accepted spelling: "latacc" (a_y / v^2, the default) or "yaw" (yaw rate / v), and OpenLAP's.
LOG_MODES = {"latacc": "latacc", "yaw": "yaw", "speed & latacc": "latacc", "speed & yaw": "yaw"}
# A distance step is implausible when it exceeds JUMP_FACTOR times what the faster of its two samples covers in
# one sample period, plus JUMP_SLACK for the rounding of logged distances (the shared logs stay below 3x + 1 m).
JUMP_FACTOR = 3.0
JUMP_SLACK = 10.0  # m
_LENGTH = {"m": 1.0, "km": 1000.0, "miles": 1609.344, "ft": 0.3048}
# (channel, factor to SI per accepted unit) for the first six data columns.
UNITS = (
    ("distance", _LENGTH),
    ("speed", {"m/s": 1.0, "km/h": 1 / 3.6, "kph": 1 / 3.6, "mph": 1609.344 / 3600}),
    ("yaw velocity", {"rad/s": 1.0, "deg/s": math.pi / 180, "rpm": 2 * math.pi / 60, "rps": 2 * math.pi}),
    ("lateral acceleration", {"m/s/s": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "G": G, "ft/s/s": 0.3048, "ft/s^2": 0.3048}),
    ("elevation", _LENGTH),
    ("banking", {"deg": math.pi / 180, "rad": 1.0}),
)
CHANNELS = tuple(channel for channel, _ in UNITS) + ("grip factor", "sector")  # the data columns in order
N_COLUMNS = len(CHANNELS)
FIRST_DATA_LINE = 14
GRADE_BASELINE = 10.0  # m: the grade check's run, long enough that sample-to-sample altitude noise averages out


@dataclasses.dataclass(frozen=True)
class LoggedTrack:
    """Smoothed logged channels at the unique logged distances (SI units, radians).

    Attributes:
      info: Header values (name, country, city, type, config, direction, mirror).
      distance: Unique logged distance, shifted to start at 0, m, shape (k,).
      curvature: Curvature from the chosen log mode, smoothed twice, mirrored if Mirror is On, 1/m, shape
        (k,).
      elevation: Smoothed elevation, m, shape (k,).
      banking: Smoothed banking, rad, shape (k,).
      grip: Grip factor (not smoothed), -, shape (k,).
      sector: Sector number (not smoothed), shape (k,).
      frequency: Export frequency, Hz.
    """

    info: TrackInfo
    distance: np.ndarray
    curvature: np.ndarray
    elevation: np.ndarray
    banking: np.ndarray
    grip: np.ndarray
    sector: np.ndarray
    frequency: float


def moving_average(y: np.ndarray, span: int) -> np.ndarray:
    """Moving average with MATLAB `smooth(y, span)` semantics.

    An even span is reduced by one; near the ends the window shrinks symmetrically (1, 3, 5, ... points), so
    the first and last samples are unchanged.

    Args:
      y: Samples, shape (k,).
      span: Window length in samples (>= 1).

    Returns:
      The smoothed samples, shape (k,).
    """
    y = np.asarray(y, dtype=np.float64)
    n = y.shape[0]
    half = (max(int(span), 1) - 1) // 2
    if half == 0 or n < 3:
        return y.copy()
    half = min(half, (n - 1) // 2)
    out = y.copy()
    out[half : n - half] = np.lib.stride_tricks.sliding_window_view(y, 2 * half + 1).mean(axis=1)
    for k in range(1, half):
        out[k] = y[: 2 * k + 1].mean()
        out[n - 1 - k] = y[n - 2 * k - 1 :].mean()
    return out


def log_mode_name(log_mode: str | None) -> str:
    """The canonical curvature source, "latacc" or "yaw", of any accepted spelling (None: the default)."""
    if log_mode is None:
        return "latacc"
    name = LOG_MODES.get(str(log_mode).strip().lower())
    if name is None:
        raise ValueError(f"log_mode must be one of {', '.join(map(repr, LOG_MODES))}, got {log_mode!r}")
    return name


def _read_lines(path: Path) -> list[list[str]]:
    """The CSV's fields per line; UTF-8 (with or without BOM) or, failing that, Latin-1 text."""
    data = path.read_bytes()
    if b"\0" in data:
        raise ValueError(f"{path}: not a readable .csv text file (binary data)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        lines = list(reader)
    except csv.Error as err:
        raise ValueError(f"{path}, line {reader.line_num}: not a readable CSV line ({err})") from None
    if lines and len(lines[0]) == 1 and ";" in lines[0][0]:
        raise ValueError(
            f"{path}, line 1: semicolon-separated (saved in a decimal-comma locale?); an OpenTRACK CSV separates its "
            "fields by commas and its decimals by points"
        )
    return lines


def _check_distance(path: Path, distance: np.ndarray, speed: np.ndarray, frequency: float, lines: list[int]):
    """Raise at the first logged distance that decreases or jumps implausibly far (see JUMP_FACTOR)."""
    step = np.diff(distance)
    reach = JUMP_FACTOR * np.maximum(speed[1:], speed[:-1]) / frequency + JUMP_SLACK
    bad = np.flatnonzero((step < 0) | (step > reach))
    if bad.size:
        i = int(bad[0])
        where = f"{path}, line {lines[i + 1]}, column 1 (distance)"
        if step[i] < 0:
            raise ValueError(
                f"{where}: {distance[i + 1]:g} m is less than {distance[i]:g} m on line {lines[i]}; "
                "the logged distance must not decrease"
            )
        raise ValueError(
            f"{where}: the distance jumps from {distance[i]:g} m to {distance[i + 1]:g} m in one sample, "
            f"where the logged speed covers at most {reach[i] - JUMP_SLACK:.3g} m (a typo?)"
        )


#: The logged channels agree within this factor either way: the distance with the speed integrated over the samples
#: at the Export Frequency, and the lateral acceleration with speed x yaw rate (a unit slip is a factor of 3.6 or
#: 9.81, a wrong frequency one of 2 or more).
UNIT_AGREEMENT = 1.5
_TURNING = 0.1  # rad/s: the yaw rates whose samples compare the lateral acceleration with speed x yaw rate


def _warn_of_inconsistent_units(path: Path, data: np.ndarray, frequency: float) -> None:
    """Warnings where the logged channels (SI, one sample per 1 / frequency s) disagree by more than
    `UNIT_AGREEMENT`: a speed or acceleration unit on line 12 that is not the data's, or a wrong Export Frequency."""
    distance, speed, yaw, latacc = data[:, 0], data[:, 1], data[:, 2], data[:, 3]
    travelled = float(np.sum(speed[:-1])) / frequency
    checks = []
    if travelled > 0:
        checks.append(
            ((distance[-1] - distance[0]) / travelled,
             f"the logged distance runs {{:.3g}} times the distance the logged speed covers at the Export Frequency of "
             f"{frequency:g} Hz: check the speed unit (line 12, column 2) and the frequency (line 9)")
        )  # fmt: skip
    turning = (np.abs(yaw) > _TURNING) & (speed > 0)
    if np.count_nonzero(turning) >= 10 and np.any(latacc[turning] != 0):
        checks.append(
            (float(np.median(latacc[turning] / (speed[turning] * yaw[turning]))),
             "the lateral acceleration is {:.3g} times speed x yaw rate in the turns: check the units of columns "
             "2-4 on line 12 (G or m/s^2, deg/s or rad/s, km/h or m/s)")
        )  # fmt: skip
    for ratio, text in checks:
        if not 1 / UNIT_AGREEMENT <= ratio <= UNIT_AGREEMENT:
            warnings.warn(f"{path}: {text.format(ratio)}", UserWarning, stacklevel=5)


def _warn_of_steep_grades(path: Path, distance: np.ndarray, elevation: np.ndarray, lines) -> None:
    """A warning where the smoothed elevation climbs or falls more than `MAX_GRADE` over `GRADE_BASELINE` (the
    steepest such run): GPS altitude steps, or a unit slip. The lap climbs what the data says."""
    start = distance[distance <= distance[-1] - GRADE_BASELINE]
    if start.size == 0:
        return
    rise = np.interp(start + GRADE_BASELINE, distance, elevation) - np.interp(start, distance, elevation)
    k = int(np.argmax(np.abs(rise)))
    grade = rise[k] / GRADE_BASELINE
    if abs(grade) > MAX_GRADE:
        first, last = np.searchsorted(distance, [start[k], start[k] + GRADE_BASELINE])
        warnings.warn(
            f"{path}, lines {lines[first]}..{lines[min(last, len(lines) - 1)]}: the smoothed elevation has a grade of "
            f"{100 * grade:.0f} % over {GRADE_BASELINE:g} m from distance {start[k]:g} m (roads stay within about "
            "20 %): GPS altitude steps, or a unit slip? The lap climbs it, through the grade force",
            UserWarning,
            stacklevel=5,
        )


def _check_columns(path: Path, data: np.ndarray, lines: list[int]) -> None:
    """ValueError at the first data line (SI values) with a negative speed, a banking of 90 deg or more, a grip
    factor that is not a multiplier, a sector that is not a positive integer, or sectors out of order (1, 2, 3, ...
    along the log)."""
    bad_speed = np.flatnonzero(data[:, 1] < 0)
    if bad_speed.size:
        i = bad_speed[0]
        raise ValueError(
            f"{path}, line {lines[i]}, column 2 (speed): expected a speed >= 0, got {data[i, 1]:g} m/s (a logged "
            "speed has no sign: the direction of travel is the Direction on line 7)"
        )
    bad_grip = np.flatnonzero(~MULTIPLIER.contains(data[:, 6]))
    bad_sector = np.flatnonzero((data[:, 7] < 1) | (data[:, 7] != np.round(data[:, 7])))
    bad_banking = np.flatnonzero(~(np.abs(data[:, 5]) < np.deg2rad(BANKING_LIMIT_DEG)))
    if bad_banking.size:
        line = lines[bad_banking[0]]
        raise ValueError(
            f"{path}, line {line}, column 6 (banking): expected an angle within ±{BANKING_LIMIT_DEG:g} deg, got "
            f"{np.rad2deg(data[bad_banking[0], 5]):g} deg"
        )
    if bad_grip.size:
        line = lines[bad_grip[0]]
        raise ValueError(
            f"{path}, line {line}, column 7 (grip factor): expected a value {MULTIPLIER.describe()}, got "
            f"{data[bad_grip[0], 6]:g}"
        )
    if bad_sector.size:
        i = bad_sector[0]
        raise ValueError(f"{path}, line {lines[i]}, column 8 (sector): expected a positive integer, got {data[i, 7]:g}")
    steps = np.diff(np.concatenate([[0.0], data[:, 7]]))  # the first sector is 1
    bad_order = np.flatnonzero((steps != 0) & (steps != 1))  # (a first step of 0 is a sector 0, refused above)
    if bad_order.size:
        i = bad_order[0]
        before = f"after sector {data[i - 1, 7]:g}" if i else "on the first line"
        raise ValueError(
            f"{path}, line {lines[i]}, column 8 (sector): sector {data[i, 7]:g} {before}; sectors are numbered "
            "1, 2, 3, ... in order along the log"
        )


def _read_header(path: Path, lines: list[list[str]], log_mode: str, filter_dt: float):
    """The header's `TrackInfo`, the Export Frequency (Hz) and the SI factors of line 12's units."""

    def header(line: int) -> str:
        fields = lines[line - 1]
        return fields[1].strip() if len(fields) > 1 else ""

    fields = {"name": header(2) or path.stem, "country": header(3), "city": header(4), "type": header(5)}
    for line, field, label in (
        (6, "config", "Config"),
        (7, "direction", "Direction"),
        (8, "mirror", "Mirror"),
    ):
        fields[field] = check_choice(header(line), INFO_CHOICES[field], f"{path}, line {line}, field 2 ({label})")
    info = TrackInfo(**fields, source=str(path), mode="logged data", log_mode=log_mode, filter_dt=float(filter_dt))
    try:
        frequency = float(header(9))
    except ValueError:
        frequency = math.nan
    if not (math.isfinite(frequency) and frequency > 0):
        raise ValueError(f"{path}, line 9, field 2 (Export Frequency): expected a number > 0 Hz, got {header(9)!r}")
    units = lines[11] + [""] * N_COLUMNS
    factors = []
    for column, (channel, accepted) in enumerate(UNITS, start=1):
        unit = units[column - 1].strip()
        match = [factor for name, factor in accepted.items() if name.lower() == unit.lower()]
        if not match:
            raise ValueError(
                f"{path}, line 12, column {column} ({channel}): unknown unit {unit!r}; "
                f"accepted units: {', '.join(accepted)}"
            )
        factors.append(match[0])
    return info, frequency, factors


def _warn_of_data_on_line_13(path: Path, lines: list[list[str]]) -> None:
    """A warning where line 13, which OpenTRACK skips ("Paste data under this line"), holds a row of numbers: a
    header one line short, whose first sample is then lost."""
    row = lines[FIRST_DATA_LINE - 2]
    try:
        numbers = [float(field) for field in row[:N_COLUMNS]]
    except ValueError:
        return
    if len(numbers) == N_COLUMNS:
        warnings.warn(
            f"{path}, line {FIRST_DATA_LINE - 1}: a row of numbers where OpenTRACK's header has its 'Paste data under "
            f"this line' row; it is skipped, as OpenLAP skips it, and the data start at line {FIRST_DATA_LINE}",
            UserWarning,
            stacklevel=4,
        )


def read_logged_data(
    path: str | Path, log_mode: str | None = None, filter_dt: float = FILTER_DT, curvature_gain: float = 1.0
) -> LoggedTrack:
    """Read an OpenTRACK logged-data CSV and pre-process it as OpenLAP does (`openlap.md` §c, §f).

    Steps: convert to SI; check that the distance never decreases nor jumps further than the logged speed
    allows (see JUMP_FACTOR); keep the first sample of each distinct distance; smooth speed, yaw velocity,
    lateral acceleration, elevation and banking with a moving average of span round(frequency * filter_dt);
    shift the distance to start at 0; curvature = gain * yaw / v ("yaw") or gain * a_y / v^2 ("latacc"); smooth
    the curvature again with the same span; negate it when Mirror is On.

    Args:
      path: The CSV file.
      log_mode: "latacc" (the default, also None) or "yaw"; OpenLAP's "speed & latacc" and "speed & yaw" too.
      filter_dt: Length of the moving-average window, s (> 0).
      curvature_gain: OpenLAP's lambda, the factor on the logged curvature, -.

    Returns:
      The coarse channels (`LoggedTrack`).

    Raises:
      ValueError: A binary file, an unknown log mode, a header value other than Closed/Open, Forward/Backward,
        On/Off, a non-positive export frequency, an unknown unit, a data line with fewer than 8 columns or a
        non-numeric or non-finite value, a decreasing or jumping distance, no data or a single distance, or zero
        speed where the curvature is needed. The message names the file and line.
    """
    path = Path(path)
    log_mode = log_mode_name(log_mode)
    if not (math.isfinite(filter_dt) and filter_dt > 0):
        raise ValueError(f"filter_dt must be a finite time > 0 s, got {filter_dt}")
    lines = _read_lines(path)
    if len(lines) < FIRST_DATA_LINE - 1:
        raise ValueError(f"{path}: expected a 13-line header, the file has {len(lines)} lines")

    try:
        info, frequency, factors = _read_header(path, lines, log_mode, filter_dt)
    except ValueError as error:
        first = [f.strip().lower() for f in lines[0][:2]] if lines else []
        if first == ["format", "opentrack"]:
            raise
        raise ValueError(
            f"{error}. Line 1 is not 'Format,OpenTRACK': is this an OpenTRACK logged-data CSV (a 13-line header of "
            "name, configuration, export frequency and units, then the data from line 14)?"
        ) from None
    _warn_of_data_on_line_13(path, lines)

    rows, line_numbers = [], []
    for line, fields_ in enumerate(lines[FIRST_DATA_LINE - 1 :], start=FIRST_DATA_LINE):
        if not any(f.strip() for f in fields_):
            continue
        if len(fields_) < N_COLUMNS:
            raise ValueError(f"{path}, line {line}: expected {N_COLUMNS} columns, found {len(fields_)}")
        extra = [f for f in fields_[N_COLUMNS:] if f.strip()]
        if extra:
            raise ValueError(
                f"{path}, line {line}: {N_COLUMNS + len(extra)} values, expected {N_COLUMNS} (a comma inside a value, "
                f"such as a decimal comma?): {', '.join(fields_)}"
            )
        rows.append(
            [
                finite_number(text, f"{path}, line {line}, column {column} ({channel})")
                for column, (channel, text) in enumerate(zip(CHANNELS, fields_), start=1)
            ]
        )
        line_numbers.append(line)
    if not rows:
        raise ValueError(f"{path}: no data lines (data starts at line {FIRST_DATA_LINE})")
    data = np.asarray(rows, dtype=np.float64)
    data[:, :6] *= np.asarray(factors)
    _check_columns(path, data, line_numbers)
    _check_distance(path, data[:, 0], data[:, 1], frequency, line_numbers)
    _warn_of_inconsistent_units(path, data, frequency)
    _, first = np.unique(data[:, 0], return_index=True)
    data, kept_lines = data[first], np.asarray(line_numbers)[first]
    if data.shape[0] < 2:
        raise ValueError(f"{path}: the logged distance covers 0 m; expected at least two distinct distances")
    span = int(math.floor(frequency * filter_dt + 0.5))
    if span > data.shape[0]:
        raise ValueError(
            f"{path}: filter_dt {filter_dt:g} s spans {span} samples at {frequency:g} Hz, more than the log's "
            f"{data.shape[0]}: the moving average would flatten the whole track (the default is {FILTER_DT:g} s)"
        )
    x = data[:, 0] - data[0, 0]
    speed, yaw, latacc, elevation, banking = (moving_average(data[:, c], span) for c in range(1, 6))
    if np.any(speed == 0):
        i = np.flatnonzero(speed == 0)[0]
        raise ValueError(
            f"{path}, line {kept_lines[i]}, column 2 (speed): the smoothed speed is 0 at distance {x[i]:g} m, so the "
            "curvature is undefined"
        )
    _warn_of_steep_grades(path, x, elevation, kept_lines)
    raw = yaw / speed if log_mode == "yaw" else latacc / speed**2
    curvature = moving_average(curvature_gain * raw, span)
    if info.mirror == "On":
        curvature = -curvature
    return LoggedTrack(
        info=info,
        distance=x,
        curvature=curvature,
        elevation=elevation,
        banking=banking,
        grip=data[:, 6],
        sector=data[:, 7],
        frequency=frequency,
    )
