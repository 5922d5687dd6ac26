"""FSAE TTC (Calspan) tyre test runs: ASCII ``.dat`` and MATLAB ``.mat`` readers, unit conversion, SAE → ISO-W.

A run is returned as a `TTCRun`: every channel in SI units (s, m/s, rad/s, rad, m, Pa, N, N·m; temperatures in
°C) and in the ISO-W axes of the Magic Formula (Fz > 0 under load, positive α gives negative Fy). Channels are
found by name, never by position; unit tokens are parsed (SI "B" files and US-customary "A" files alike).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import warnings

import numpy as np

from ._coefficients import INCLINATION_MAX, PRESSURE_SPAN
from ._conventions import sae_to_iso

# TTC channel name -> (our name, physical quantity). Extra Calspan channels seen in exports are kept too.
CHANNELS: dict[str, tuple[str, str]] = {
    "ET": ("time", "time"),
    "V": ("speed", "speed"),
    "N": ("wheel_speed", "rotation"),
    "SA": ("alpha", "angle"),
    "IA": ("gamma", "angle"),
    "RL": ("loaded_radius", "length"),
    "RE": ("effective_radius", "length"),
    "P": ("pressure", "pressure"),
    "FX": ("fx", "force"),
    "FY": ("fy", "force"),
    "FZ": ("fz", "force"),
    "MX": ("mx", "moment"),
    "MY": ("my", "moment"),
    "MZ": ("mz", "moment"),
    "NFX": ("nfx", "ratio"),
    "NFY": ("nfy", "ratio"),
    "RST": ("road_temperature", "temperature"),
    "TSTI": ("tread_temperature_inner", "temperature"),
    "TSTC": ("tread_temperature_centre", "temperature"),
    "TSTO": ("tread_temperature_outer", "temperature"),
    "TSTS": ("tread_temperature_sidewall", "temperature"),
    "AMBTMP": ("ambient_temperature", "temperature"),
    "SR": ("slip_ratio_rl", "ratio"),
    "SL": ("kappa", "ratio"),
    "SEGMENT": ("segment", "ratio"),
    "RUN": ("run", "ratio"),
}
REQUIRED = ("SA", "IA", "P", "FX", "FY", "FZ")
# Channels the segmentation and fits use: a row with NaN in one of them is dropped (NaN elsewhere is kept).
_FITTED = REQUIRED + ("ET", "V", "MZ", "SL", "SR", "RL")

# Unit token (lower case, spaces/underscores removed) -> (quantity, factor to SI, offset to SI).
_UNITS: dict[str, tuple[str, float, float]] = {
    "sec": ("time", 1.0, 0.0),
    "s": ("time", 1.0, 0.0),
    "kph": ("speed", 1 / 3.6, 0.0),
    "km/h": ("speed", 1 / 3.6, 0.0),
    "mph": ("speed", 0.44704, 0.0),
    "m/s": ("speed", 1.0, 0.0),
    "rpm": ("rotation", 2 * math.pi / 60, 0.0),
    "rad/s": ("rotation", 1.0, 0.0),
    "deg": ("angle", math.pi / 180, 0.0),
    "rad": ("angle", 1.0, 0.0),
    "cm": ("length", 0.01, 0.0),
    "mm": ("length", 0.001, 0.0),
    "m": ("length", 1.0, 0.0),
    "in": ("length", 0.0254, 0.0),
    "kpa": ("pressure", 1000.0, 0.0),
    "pa": ("pressure", 1.0, 0.0),
    "bar": ("pressure", 1e5, 0.0),
    "psi": ("pressure", 6894.757293168361, 0.0),
    "n": ("force", 1.0, 0.0),
    "kn": ("force", 1000.0, 0.0),
    "lb": ("force", 4.4482216152605, 0.0),
    "lbf": ("force", 4.4482216152605, 0.0),
    "lbs": ("force", 4.4482216152605, 0.0),
    "n-m": ("moment", 1.0, 0.0),
    "nm": ("moment", 1.0, 0.0),
    "n*m": ("moment", 1.0, 0.0),
    "n.m": ("moment", 1.0, 0.0),
    "lb-ft": ("moment", 1.3558179483314004, 0.0),
    "ft-lb": ("moment", 1.3558179483314004, 0.0),
    "lbf-ft": ("moment", 1.3558179483314004, 0.0),
    "ft-lbf": ("moment", 1.3558179483314004, 0.0),
    "lb-in": ("moment", 0.1129848290276167, 0.0),
    "in-lb": ("moment", 0.1129848290276167, 0.0),
    "degc": ("temperature", 1.0, 0.0),
    "c": ("temperature", 1.0, 0.0),
    "degf": ("temperature", 5 / 9, -32 * 5 / 9),
    "f": ("temperature", 5 / 9, -32 * 5 / 9),
    "none": ("ratio", 1.0, 0.0),
    "-": ("ratio", 1.0, 0.0),
    "": ("ratio", 1.0, 0.0),
    "1": ("ratio", 1.0, 0.0),
}
_AXIS_CHANNELS = ("alpha", "gamma", "fx", "fy", "mx", "my", "mz")
# Plausible ranges of a tyre test in SI: a channel outside them most likely carries another unit than its label.
_TESTED_PRESSURES = (30e3, PRESSURE_SPAN[1])  # Pa; TTC runs are at 55-100 kPa (8-14 psi)
_MAX_ANGLE = {"SA": math.radians(45.0), "IA": INCLINATION_MAX}  # rad
_TESTED_LOADS = (50.0, 2e4)  # N: the median |FZ| of a tyre test (TTC FSAE runs 200-1600 N; a car tyre a few kN)
_SMALLEST_SLIP_SWEEP = math.radians(0.3)  # rad: a run whose |SA| stays below it cannot reach |Fy| = ...
_SMALL_SWEEP_LATERAL = 0.3  # ... this share of Fz


@dataclasses.dataclass(frozen=True)
class TTCRun:
    """One TTC test run in SI units and ISO-W axes.

    Attributes:
      channels: Our channel name -> float64 array, one value per sample: ``time`` (s), ``speed`` (m/s),
        ``wheel_speed`` (rad/s), ``alpha`` (slip angle, rad), ``gamma`` (inclination, rad), ``loaded_radius``,
        ``effective_radius`` (m), ``pressure`` (Pa), ``fx``, ``fy``, ``fz`` (N, Fz > 0 under load), ``mx``,
        ``mz`` (N·m), ``kappa`` (slip ratio SL; SR when a file has no SL), ``slip_ratio_rl`` (SR), temperatures
        (°C), ratios (–).
      path: The file read.
      description: Free-text description (line 1 of a .dat; ``testid``/``tireid`` of a .mat).
      units: TTC channel name -> unit token as written.
      dropped_rows: Rows dropped because a channel the fits use was NaN.
    """

    channels: dict[str, np.ndarray]
    path: str
    description: str
    units: dict[str, str]
    dropped_rows: int

    def __len__(self) -> int:
        return len(self.channels["fz"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    @property
    def name(self) -> str:
        """File name without folder."""
        return pathlib.Path(self.path).name


def _unit_key(token: str) -> str:
    """A unit token as `_UNITS` spells it (lower case, no spaces or underscores, ° as deg)."""
    return token.strip().lower().replace(" ", "").replace("_", "").replace("°", "deg")


def _unit(token: str, channel: str, where: str) -> tuple[float, float]:
    key = _unit_key(token)
    quantity = CHANNELS[channel][1]
    if key not in _UNITS:
        raise ValueError(f"{where}: unknown unit {token!r} of channel {channel} (a {quantity})")
    unit_quantity, factor, offset = _UNITS[key]
    if unit_quantity != quantity:
        raise ValueError(f"{where}: channel {channel} is a {quantity} but its unit {token!r} is a {unit_quantity}")
    return factor, offset


def to_run(names: list[str], units: list[str], data: np.ndarray, path: str, description: str) -> TTCRun:
    """Build a `TTCRun` from raw columns in file units and SAE axes (shared by both readers and by tests).

    Args:
      names: TTC channel names, one per column of ``data``.
      units: Unit token of each column as written (``deg``, ``kPa``, ``lb``, ``deg C`` ...).
      data: Array (rows, columns) in the file's units and SAE signs; rows with NaN in a channel the fits use
        (ET V SA IA RL P FX FY FZ MZ SR SL) are dropped and counted.
      path: File name for messages. description: Free text kept with the run.

    Raises:
      ValueError: naming the file and channel for an unknown channel or unit, a missing required channel, or a
        run with no complete rows.
    """
    unknown = [n for n in names if n.upper() not in CHANNELS]
    if unknown:
        raise ValueError(f"{path}: unknown channel(s) {unknown}; known TTC channels: {' '.join(CHANNELS)}")
    upper = [n.upper() for n in names]
    missing = [c for c in REQUIRED if c not in upper]
    if missing:
        raise ValueError(f"{path}: required channel(s) {missing} missing (channels found: {' '.join(upper)})")
    if len(units) != len(names):
        raise ValueError(f"{path}: {len(names)} channel names but {len(units)} unit tokens")
    data = np.asarray(data, dtype=float)
    used = [i for i, n in enumerate(upper) if n in _FITTED]
    bad = ~np.isfinite(data[:, used]).all(axis=1)
    data = data[~bad]
    if len(data) == 0:
        raise ValueError(f"{path}: no complete data rows ({int(bad.sum())} rows with NaN)")
    raw = {}
    for i, (name, token) in enumerate(zip(upper, units)):
        factor, offset = _unit(token, name, f"{path}, channel {name}")
        raw[CHANNELS[name][0]] = data[:, i] * factor + offset
    channels = _to_iso(raw)
    for note in _unit_hints(channels, dict(zip(upper, units))):
        warnings.warn(f"{path}: {note}", UserWarning, stacklevel=4)  # the caller of read_ttc
    if "kappa" not in channels:  # older rounds have no SL: the RL-based SR is the closest slip ratio
        channels["kappa"] = channels.get("slip_ratio_rl", np.zeros(len(data)))
    if "time" not in channels:
        channels["time"] = np.arange(len(data)) * 0.01
    return TTCRun(channels, str(path), description, dict(zip(upper, units)), int(bad.sum()))


def _unit_hints(channels: dict[str, np.ndarray], units: dict[str, str]) -> list[str]:
    """Channels (SI, ISO-W) whose values are implausible for a tyre test in the unit written (psi labelled kPa,
    radians labelled deg, degrees labelled rad): one note each."""
    notes = []
    pressure = float(np.median(channels["pressure"]))
    if not _TESTED_PRESSURES[0] <= pressure <= _TESTED_PRESSURES[1]:
        notes.append(
            f"channel P ({units['P']!r}): a median pressure of {pressure / 1e3:.4g} kPa is outside the "
            f"{_TESTED_PRESSURES[0] / 1e3:g}-{_TESTED_PRESSURES[1] / 1e3:g} kPa of a tyre test; is its unit right?"
        )

    load = float(np.median(channels["fz"]))
    if not _TESTED_LOADS[0] <= load <= _TESTED_LOADS[1]:
        notes.append(
            f"channel FZ ({units['FZ']!r}): a median load of {load:.4g} N is outside the {_TESTED_LOADS[0]:g}-"
            f"{_TESTED_LOADS[1]:g} N of a tyre test; is its unit right (kN labelled N?)"
        )

    def guess(name: str, written: str, meant: str) -> str:
        labelled = _UNITS[_unit_key(units[name])] == _UNITS[written]
        return f"{meant} labelled as {written}?" if labelled else "is its unit right?"

    for name, key in (("SA", "alpha"), ("IA", "gamma")):
        largest = float(np.max(np.abs(channels[key])))
        if largest > _MAX_ANGLE[name]:
            notes.append(
                f"channel {name} ({units[name]!r}): angles up to {math.degrees(largest):.4g} deg are beyond any "
                f"tyre test (at most {math.degrees(_MAX_ANGLE[name]):g} deg); {guess(name, 'rad', 'degrees')}"
            )
    sweep, lateral = float(np.max(np.abs(channels["alpha"]))), float(np.max(np.abs(channels["fy"])))
    if sweep < _SMALLEST_SLIP_SWEEP and lateral > _SMALL_SWEEP_LATERAL * float(np.median(channels["fz"])):
        notes.append(
            f"channel SA ({units['SA']!r}): slip angles of at most {math.degrees(sweep):.3g} deg cannot give the "
            f"run's lateral force of {lateral:.0f} N; {guess('SA', 'deg', 'radians')}"
        )
    return notes


def _to_iso(raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """SAE → ISO-W with `tyre.sae_to_iso`'s sign rules, applied in NumPy float64 (Fz → |Fz|)."""
    present = [k for k in _AXIS_CHANNELS if k in raw]
    signs = sae_to_iso(**{k: 1.0 for k in present})
    out = dict(raw)
    for k in present:
        out[k] = float(signs[k]) * raw[k]
    out["fz"] = np.abs(raw["fz"])
    return out


def _parse_float(token: str) -> float:
    token = token.strip()
    return math.nan if token.lower() in ("nan", "") else float(token)


def read_dat(path: str | pathlib.Path) -> TTCRun:
    """Read an ASCII TTC run (.dat): a description line, tab-separated names and units, then numbers.

    The names line is found as the first line whose tab-separated tokens are mostly TTC channel names.

    Raises:
      ValueError: naming the file and line for a missing header, a truncated row, or a non-numeric cell.
    """
    path = pathlib.Path(path)
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    head = next((i for i, line in enumerate(lines[:20]) if _is_names_line(line)), None)
    if head is None:
        raise ValueError(f"{path}: no line of tab-separated TTC channel names (ET V N SA IA ...) in the first 20 lines")
    names = [t.strip() for t in lines[head].split("\t")]
    if head + 1 >= len(lines):
        raise ValueError(f"{path}: the file ends after the channel names (no units line)")
    units = [t.strip() for t in lines[head + 1].split("\t")]
    if sum(_is_number(t) for t in units if t) > len(names) / 2:
        raise ValueError(
            f"{path}, line {head + 2}: numbers where the units line belongs (s, N, deg, kPa ... under the channel "
            "names): the units line is missing"
        )
    units += [""] * (len(names) - len(units))  # trailing empty unit tokens may be stripped by editors
    body = lines[head + 2 :]
    while body and not body[-1].strip():
        body.pop()
    if not body:
        raise ValueError(f"{path}: no data rows after the header")
    cells = [line.split("\t") for line in body]
    for k, row in enumerate(cells):
        if len(row) != len(names):
            what = "truncated file" if k == len(body) - 1 else "wrong number of cells"
            raise ValueError(f"{path}, line {head + 3 + k}: {what}: {len(row)} cells, expected {len(names)}")
    try:
        rows = np.array(cells, dtype=float)  # fast path: NumPy parses every cell (NaN spelled nan/NaN)
    except ValueError:
        rows = np.array([_parse_row(row, names, f"{path}, line {head + 3 + k}") for k, row in enumerate(cells)])
    return to_run(names, units, rows, str(path), lines[0].strip() if head > 0 else "")


def _parse_row(cells: list[str], names: list[str], where: str) -> list[float]:
    """One data row cell by cell (blank or NaN cells are NaN), naming the channel of a non-numeric cell."""
    try:
        return [_parse_float(c) for c in cells]
    except ValueError:
        j = next(j for j, c in enumerate(cells) if not _is_number(c))
        raise ValueError(f"{where}, channel {names[j]}: {cells[j]!r} is not a number") from None


def _is_names_line(line: str) -> bool:
    """A channel-names line: three or more tab-separated tokens, most of them TTC channel names."""
    tokens = [t.strip().upper() for t in line.split("\t")]
    return len(tokens) >= 3 and sum(t in CHANNELS for t in tokens) >= max(3, len(tokens) / 2)


def _is_number(text: str) -> bool:
    try:
        _parse_float(text)
    except ValueError:
        return False
    return True


def read_mat(path: str | pathlib.Path) -> TTCRun:
    """Read a MATLAB TTC export (.mat): one column vector per channel plus ``channel.name``/``channel.units``.

    Raises:
      ValueError: naming the file for a missing ``channel`` struct, a channel without data, or columns of
        different lengths.
    """
    try:
        from scipy.io import loadmat
    except ImportError:
        raise ValueError(f"{path}: reading .mat files needs scipy (pip install scipy)") from None
    path = pathlib.Path(path)
    try:
        mat = loadmat(path, squeeze_me=True)
    except (ValueError, TypeError, OSError) as err:
        raise ValueError(f"{path}: not a readable MATLAB file ({err})") from None
    if "channel" not in mat:
        raise ValueError(f"{path}: no 'channel' struct with the channel names and units")
    channel = mat["channel"]
    try:
        names = [str(n) for n in np.atleast_1d(channel["name"].item())]
        units = [str(u) for u in np.atleast_1d(channel["units"].item())]
    except (ValueError, KeyError, IndexError):
        raise ValueError(f"{path}: 'channel' must have the fields 'name' and 'units'") from None
    columns = []
    for name in names:
        if name not in mat:
            raise ValueError(f"{path}: channel {name} is listed in channel.name but has no data")
        columns.append(np.atleast_1d(np.asarray(mat[name], dtype=float)).ravel())
    lengths = {len(c) for c in columns}
    if len(lengths) != 1:
        raise ValueError(f"{path}: channels have different lengths {sorted(lengths)} (truncated file?)")
    description = " ".join(str(mat[k]) for k in ("testid", "tireid") if k in mat)
    return to_run(names, units, np.column_stack(columns), str(path), description)


def read_ttc(path: str | pathlib.Path) -> TTCRun:
    """Read a TTC run from a ``.dat`` (ASCII) or ``.mat`` (MATLAB) file; see `TTCRun` for units and axes."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".dat":
        return read_dat(path)
    if suffix == ".mat":
        return read_mat(path)
    raise ValueError(f"{path}: TTC runs must be .dat or .mat files")
