"""Reader for the OpenTRACK logged-data CSV and its pre-processing into coarse track channels.

File layout (`openlap.md` §A3): lines 1-12 are a header whose value is the second field (2 Name, 3 Country, 4
City, 5 Type, 6 Config, 7 Direction, 8 Mirror, 9 Export Frequency [Hz]; line 12 holds the units), line 13 is
skipped, and line 14 onwards holds the data columns by position: distance, speed, yaw velocity, lateral
acceleration, elevation, banking, grip factor, sector. CRLF and LF line endings are both accepted.
"""

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from .._track import TrackInfo
from .track_workbook import INFO_CHOICES, check_choice

G = 9.81  # m/s^2, OpenLAP's constant
LOG_MODES = ("speed & yaw", "speed & latacc")
_LENGTH = {"m": 1.0, "km": 1000.0, "miles": 1609.344, "ft": 0.3048}
# (channel, factor to SI per accepted unit) for the first six data columns.
UNITS = (
    ("distance", _LENGTH),
    ("speed", {"m/s": 1.0, "km/h": 1 / 3.6, "mph": 1609.344 / 3600}),
    ("yaw velocity", {"rad/s": 1.0, "deg/s": math.pi / 180, "rpm": 2 * math.pi / 60, "rps": 2 * math.pi}),
    ("lateral acceleration", {"m/s/s": 1.0, "G": G, "ft/s/s": 0.3048}),
    ("elevation", _LENGTH),
    ("banking", {"deg": math.pi / 180, "rad": 1.0}),
)
N_COLUMNS = 8
FIRST_DATA_LINE = 14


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


def _read_lines(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8-sig") as handle:
        return list(csv.reader(handle))


def read_logged_data(
    path: str | Path, log_mode: str = "speed & latacc", filter_dt: float = 0.1, curvature_gain: float = 1.0
) -> LoggedTrack:
    """Read an OpenTRACK logged-data CSV and pre-process it as OpenLAP does (`openlap.md` §c, §f).

    Steps: convert to SI; keep the first sample of each distinct distance (sorted); smooth speed, yaw
    velocity, lateral acceleration, elevation and banking with a moving average of span round(frequency *
    filter_dt); shift the distance to start at 0; curvature = gain * yaw / v ("speed & yaw") or gain * a_y /
    v^2 ("speed & latacc"); smooth the curvature again with the same span; negate it when Mirror is On.

    Args:
      path: The CSV file.
      log_mode: "speed & latacc" (OpenLAP's default) or "speed & yaw".
      filter_dt: Length of the moving-average window, s (> 0).
      curvature_gain: OpenLAP's lambda, the factor on the logged curvature, -.

    Returns:
      The coarse channels (`LoggedTrack`).

    Raises:
      ValueError: An unknown log mode, a header value other than Closed/Open, Forward/Backward, On/Off, a
        non-positive export frequency, an unknown unit, a data line with fewer than 8 columns or a non-numeric
        value, no data, or zero speed where the curvature is needed. The message names the file and line.
    """
    path = Path(path)
    if log_mode not in LOG_MODES:
        raise ValueError(f"log_mode must be one of {LOG_MODES}, got {log_mode!r}")
    if not filter_dt > 0:
        raise ValueError(f"filter_dt must be > 0 s, got {filter_dt}")
    lines = _read_lines(path)
    if len(lines) < FIRST_DATA_LINE - 1:
        raise ValueError(f"{path}: expected a 13-line header, the file has {len(lines)} lines")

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
    info = TrackInfo(**fields, source=str(path), mode="logged data")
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

    rows, line_numbers = [], []
    for line, fields_ in enumerate(lines[FIRST_DATA_LINE - 1 :], start=FIRST_DATA_LINE):
        if not any(f.strip() for f in fields_):
            continue
        if len(fields_) < N_COLUMNS:
            raise ValueError(f"{path}, line {line}: expected {N_COLUMNS} columns, found {len(fields_)}")
        try:
            rows.append([float(f) for f in fields_[:N_COLUMNS]])
            line_numbers.append(line)
        except ValueError:
            bad = next(c for c, f in enumerate(fields_[:N_COLUMNS], 1) if not _is_float(f))
            raise ValueError(
                f"{path}, line {line}, column {bad}: expected a number, got {fields_[bad - 1]!r}"
            ) from None
    if not rows:
        raise ValueError(f"{path}: no data lines (data starts at line {FIRST_DATA_LINE})")
    data = np.asarray(rows, dtype=np.float64)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: data contains non-finite values")
    data[:, :6] *= np.asarray(factors)
    bad_grip = np.flatnonzero(data[:, 6] <= 0)
    bad_sector = np.flatnonzero((data[:, 7] < 1) | (data[:, 7] != np.round(data[:, 7])))
    if bad_grip.size:
        raise ValueError(f"{path}, line {line_numbers[bad_grip[0]]}, column 7 (grip factor): expected a value > 0")
    if bad_sector.size:
        raise ValueError(f"{path}, line {line_numbers[bad_sector[0]]}, column 8 (sector): expected a positive integer")

    _, first = np.unique(data[:, 0], return_index=True)
    data = data[first]
    span = int(math.floor(frequency * filter_dt + 0.5))
    x = data[:, 0] - data[0, 0]
    speed, yaw, latacc, elevation, banking = (moving_average(data[:, c], span) for c in range(1, 6))
    if np.any(speed == 0):
        where = x[np.flatnonzero(speed == 0)[0]]
        raise ValueError(f"{path}: speed is 0 at distance {where} m, so the curvature is undefined")
    raw = yaw / speed if log_mode == "speed & yaw" else latacc / speed**2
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


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
