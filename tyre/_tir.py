"""Tyre Property File (.tir) reader and writer, in plain Python (no JAX).

A .tir file (ADAMS/MDI "TeimOrbit" format) is a list of ``[SECTION]`` blocks holding ``KEY = value $ comment``
lines, comment lines starting with ``$`` or ``!``, and optional numeric tables introduced by a ``{col col}``
header (``[SHAPE]``, ``[DEFLECTION_LOAD_CURVE]``). Keys are case-insensitive and stored upper-case; values are
``int``, ``float``, ``str`` (single-quoted in the file) or ``None`` (blank).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re

TirValue = int | float | str | None

_SECTION = re.compile(r"^\[\s*([A-Za-z0-9_]+)\s*\]\s*(?:[$!].*)?$")
_ENTRY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=(.*)$")

# SI factor of each unit token of the [UNITS] section.
_LENGTH = {
    "meter": 1.0,
    "meters": 1.0,
    "m": 1.0,
    "mm": 1e-3,
    "millimeter": 1e-3,
    "cm": 1e-2,
    "centimeter": 1e-2,
    "km": 1e3,
    "inch": 0.0254,
    "in": 0.0254,
    "foot": 0.3048,
    "feet": 0.3048,
    "ft": 0.3048,
}
_FORCE = {
    "newton": 1.0,
    "n": 1.0,
    "kn": 1e3,
    "kilonewton": 1e3,
    "kilo_newton": 1e3,
    "lbf": 4.4482216152605,
    "pound_force": 4.4482216152605,
    "kgf": 9.80665,
}
_ANGLE = {
    "radian": 1.0,
    "radians": 1.0,
    "rad": 1.0,
    "degree": math.pi / 180,
    "degrees": math.pi / 180,
    "deg": math.pi / 180,
}
_MASS = {
    "kg": 1.0,
    "kilogram": 1.0,
    "gram": 1e-3,
    "g": 1e-3,
    "pound_mass": 0.45359237,
    "lbm": 0.45359237,
    "slug": 14.59390294,
    "tonne": 1e3,
}
_TIME = {
    "second": 1.0,
    "seconds": 1.0,
    "sec": 1.0,
    "s": 1.0,
    "millisecond": 1e-3,
    "ms": 1e-3,
    "minute": 60.0,
    "hour": 3600.0,
}

# Physical dimension (powers of length, force, angle, mass, time) of the dimensional keys; all other keys are
# dimensionless Magic Formula coefficients and are not converted.
_DIMENSIONS: dict[str, tuple[int, int, int, int, int]] = {
    **{
        k: (1, 0, 0, 0, 0)
        for k in (
            "UNLOADED_RADIUS",
            "WIDTH",
            "RIM_RADIUS",
            "RIM_WIDTH",
            "BOTTOM_OFFST",
            "ELLIPS_MAX_STEP",
            "ROAD_INCREMENT",
            "MC_CONTOUR_A",
            "MC_CONTOUR_B",
        )
    },
    **{k: (0, 1, 0, 0, 0) for k in ("FNOMIN", "FZMIN", "FZMAX")},
    **{k: (-2, 1, 0, 0, 0) for k in ("INFLPRES", "NOMPRES", "PRESMIN", "PRESMAX")},
    **{
        k: (-1, 1, 0, 0, 0)
        for k in ("VERTICAL_STIFFNESS", "BOTTOM_STIFF", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS")
    },
    "YAW_STIFFNESS": (1, 1, -1, 0, 0),
    "VERTICAL_DAMPING": (-1, 1, 0, 0, 1),
    **{k: (0, 0, 1, 0, 0) for k in ("ALPMIN", "ALPMAX", "CAMMIN", "CAMMAX")},
    **{k: (1, 0, 0, 0, -1) for k in ("LONGVL", "VXLOW")},
    **{k: (0, 0, 0, 1, 0) for k in ("MASS", "BELT_MASS")},
    **{k: (2, 0, 0, 1, 0) for k in ("IXX", "IYY", "BELT_IXX", "BELT_IYY")},
    "GRAVITY": (1, 0, 0, 0, -2),
}
_SI_UNITS = (
    ("LENGTH", "meter"),
    ("FORCE", "newton"),
    ("ANGLE", "radians"),
    ("MASS", "kg"),
    ("TIME", "second"),
)


@dataclasses.dataclass(frozen=True)
class TirSection:
    """One ``[NAME]`` block of a .tir file.

    Attributes:
      name: Section name, upper case.
      entries: ``(KEY, value)`` pairs in file order, keys upper case.
      table_header: Text of the ``{...}`` table header line, if any.
      table: Numeric table rows, if any.
    """

    name: str
    entries: tuple[tuple[str, TirValue], ...] = ()
    table_header: str | None = None
    table: tuple[tuple[float, ...], ...] = ()


@dataclasses.dataclass(frozen=True)
class TirFile:
    """A parsed .tir file: its sections in order (hashable, so it can be a static field of a model).

    Attributes:
      sections: The sections in file order (a name may repeat).
      path: File the data were read from, if any.
    """

    sections: tuple[TirSection, ...]
    path: str | None = None

    def get(self, key: str, section: str | None = None, default: TirValue = None) -> TirValue:
        """First value of ``key`` (optionally only in ``section``), or ``default`` if absent or blank."""
        key, section = key.upper(), section.upper() if section else None
        for sec in self.sections:
            if section is None or sec.name == section:
                for k, v in sec.entries:
                    if k == key and v is not None:
                        return v
        return default

    def unit_factors(self) -> dict[str, float]:
        """SI factors of the file's LENGTH, FORCE, ANGLE, MASS and TIME units.

        Raises:
          ValueError: for an unknown unit name.
        """
        tables = {"LENGTH": _LENGTH, "FORCE": _FORCE, "ANGLE": _ANGLE, "MASS": _MASS, "TIME": _TIME}
        factors = {}
        for quantity, table in tables.items():
            unit = self.get(quantity, "UNITS")
            if unit is None:
                factors[quantity] = 1.0
                continue
            try:
                factors[quantity] = table[str(unit).strip().lower()]
            except KeyError:
                raise ValueError(
                    f"{self.path}: [UNITS] {quantity} = {unit!r} is not a known unit "
                    f"(known: {', '.join(sorted(table))})"
                ) from None
        return factors


def _parse_value(text: str, where: str) -> TirValue:
    text = text.strip()
    if text.startswith("'"):
        end = text.find("'", 1)
        if end < 0:
            raise ValueError(f"{where}: unterminated string {text!r}")
        return text[1:end]
    text = text.split("$", 1)[0].split("!", 1)[0].strip()
    if not text:
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        number = float(text.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise ValueError(f"{where}: value {text!r} is neither a number nor a quoted string") from None
    if not math.isfinite(number):
        raise ValueError(f"{where}: value {text!r} is not a finite number")
    return number


def _excerpt(line: str, limit: int = 60) -> str:
    """repr of a line for an error message, shortened to about `limit` characters."""
    return repr(line if len(line) <= limit else line[:limit] + "...")


def parse_tir(text: str, path: str | None = None) -> TirFile:
    """Parse the text of a .tir file.

    Args:
      text: File contents (LF or CRLF line endings).
      path: File name, used in error messages.

    Returns:
      The parsed file, values as written (no unit conversion).

    Raises:
      ValueError: naming the file, line number and key for a malformed line.
    """
    sections: list[TirSection] = []
    name: str | None = None
    entries: list[tuple[str, TirValue]] = []
    header: str | None = None
    table: list[tuple[float, ...]] = []

    def close() -> None:
        if name is not None:
            sections.append(TirSection(name, tuple(entries), header, tuple(table)))

    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        where = f"{path or '<string>'}, line {lineno}"
        if not line or line[0] in "$!":
            continue
        if match := _SECTION.match(line):
            close()
            name, entries, header, table = match.group(1).upper(), [], None, []
            continue
        if name is None:
            raise ValueError(f"{where}: {_excerpt(line)} appears before the first [SECTION] header")
        if match := _ENTRY.match(line):
            key = match.group(1).upper()
            entries.append((key, _parse_value(match.group(2), f"{where}, key {key}")))
        elif line.startswith("{"):
            header = line
        else:
            try:
                table.append(tuple(float(tok) for tok in line.split("$", 1)[0].split()))
            except ValueError:
                raise ValueError(
                    f"{where}, section [{name}]: cannot read {_excerpt(line)} "
                    "(expected KEY = value or a row of numbers)"
                ) from None
    close()
    return TirFile(tuple(sections), path)


def read_tir(path: str | pathlib.Path) -> TirFile:
    """Read a .tir file (no unit conversion; see `TirFile.unit_factors`).

    Raises:
      ValueError: naming the file, line number and key for a malformed line, or the file where it is missing or
        holds binary data.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"tyre file {path}: {'is a folder' if path.is_dir() else 'not found'}")
    data = path.read_bytes()
    if b"\0" in data:
        raise ValueError(f"{path}: not a readable .tir file (binary data, expected text)")
    return parse_tir(data.decode("utf-8", errors="replace"), str(path))


def si_factor(key: str, factors: dict[str, float]) -> float:
    """Factor that converts ``key`` from the file's units to SI (1 for dimensionless coefficients)."""
    dims = _DIMENSIONS.get(key.upper())
    if dims is None:
        return 1.0
    out = 1.0
    for power, quantity in zip(dims, ("LENGTH", "FORCE", "ANGLE", "MASS", "TIME")):
        out *= factors[quantity] ** power
    return out


def _format_value(value: TirValue) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def format_tir(
    tir: TirFile,
    values: dict[tuple[str, str], TirValue] | None = None,
    extra: dict[str, dict[str, TirValue]] | None = None,
) -> str:
    """Text of a .tir file, in SI units.

    Args:
      tir: Layout (sections, strings, tables) to write; numeric values are assumed to be SI already.
      values: Replacement values keyed by ``(SECTION, KEY)``.
      extra: Entries to append, ``{SECTION: {KEY: value}}`` (new sections are added at the end).

    Returns:
      The file text; floats are written with ``repr`` so that reading them back gives identical values.
    """
    values = values or {}
    extra = {s.upper(): dict(e) for s, e in (extra or {}).items()}
    lines = ["$ written by jaxlap.tyre (SI units)"]
    for sec in tir.sections:
        lines.append(f"[{sec.name}]")
        seen = set()
        for key, value in sec.entries:
            if sec.name == "UNITS":
                value = dict(_SI_UNITS).get(key, value)
            value = values.get((sec.name, key), value)
            if key not in seen:
                value = extra.get(sec.name, {}).pop(key, value)
            seen.add(key)
            lines.append(f"{key:<24} = {_format_value(value)}")
        for key, value in extra.pop(sec.name, {}).items():
            lines.append(f"{key:<24} = {_format_value(value)}")
        if sec.table_header is not None:
            lines.append(sec.table_header)
        lines.extend("  ".join(repr(x) for x in row) for row in sec.table)
    for name, entries in extra.items():
        lines.append(f"[{name}]")
        lines.extend(f"{key:<24} = {_format_value(value)}" for key, value in entries.items())
    return "\n".join(lines) + "\n"
