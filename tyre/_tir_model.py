""".tir file <-> `MagicFormula` conversion: the coefficients in SI units, the defaults, the required core, and
the file text of a model.
"""

from __future__ import annotations

import pathlib
import warnings

import jax

from ._coefficients import (
    COEFFICIENTS,
    FITTYP_LABEL,
    FITTYP_VERSION,
    FRICTION_SCALES,
    MF52_FIXED,
    POSITIVE,
    PRESSURE_COEFFICIENTS,
    REQUIRED,
    USUAL,
    WRONG_STIFFNESS_SIGN,
    coefficient_problem,
    iso_w_cornering_stiffness,
    unusual_coefficient_note,
)
from ._conventions import as_measured
from ._magic_formula import MagicFormula
from ._tir import TirFile, format_tir, read_tir, si_factor

_SKIP_SECTIONS = ("MDI_HEADER", "UNITS")
_MODEL_NUMBERS = ("LONGVL", "VXLOW", "ROAD_INCREMENT")


def model_from_tir(tir: TirFile, *, fittyp: int | None = None, name: str | None = None) -> MagicFormula:
    """Build a `MagicFormula` from a parsed file; values converted to SI.

    Args:
      tir: Parsed .tir file.
      fittyp: Force the equations' FITTYP (e.g. 6 to evaluate a FITTYP 5 MF-Tyre 5.0 file as MF 5.2).
      name: Label of the model (default: the file name).

    Raises:
      ValueError: for an unsupported or missing FITTYP, or unknown units; the message names the file and key.
    """
    where = tir.path or "<string>"
    if not any(sec.entries for sec in tir.sections):
        raise ValueError(f"{where}: no [SECTION] with KEY = value lines: an empty file, not a .tir")
    if fittyp is None:
        written = tir.get("FITTYP", "MODEL")
        if written is None:
            fmt = str(tir.get("PROPERTY_FILE_FORMAT", "MODEL", "")).upper()
            if fmt not in ("PAC2002", "MF_05"):
                raise ValueError(
                    f"{where}: [MODEL] has no FITTYP and PROPERTY_FILE_FORMAT = {fmt!r} does not "
                    "identify the Magic Formula version (expected FITTYP 6, 21, 61 or 62)"
                )
            fittyp = 6
        elif not isinstance(written, int) or written not in FITTYP_VERSION:
            line = _line_of(tir, "FITTYP")
            hint = (
                " (MF-Tyre 5.0; pass fittyp=6, on the command line --fittyp 6, to evaluate it as MF 5.2)"
                if written == 5
                else ""
            )
            raise ValueError(
                f"{where}{line}: [MODEL] key FITTYP = {written!r} is not supported{hint}; "
                "supported: 6, 21 (MF 5.2), 61, 62 (MF 6.1/6.2)"
            )
        else:
            fittyp = written
    if fittyp not in FITTYP_VERSION:
        raise ValueError(f"fittyp={fittyp} is not supported; supported: 6, 21, 61, 62")
    version = FITTYP_VERSION[fittyp]
    factors = tir.unit_factors()
    params: dict[str, float] = {}
    for sec in tir.sections:
        if sec.name in _SKIP_SECTIONS:
            continue
        for key, value in sec.entries:
            if sec.name == "MODEL" and key not in _MODEL_NUMBERS:
                continue
            if isinstance(value, (int, float)):
                si = float(value) * si_factor(key, factors)
                if key not in params:
                    params[key] = si
                elif params[key] != si:
                    warnings.warn(
                        f"{where}: key {key} is given more than once with different values; the first, "
                        f"{params[key]:g} (SI), is used",
                        stacklevel=3,
                    )
    absent = [key for key in REQUIRED[version] if key not in params]
    if absent:
        shown = ", ".join(f"[{COEFFICIENTS[k][0]}] {k}" for k in absent)
        raise ValueError(
            f"{where}: missing, blank or non-numeric core coefficient(s) {shown}; the Magic Formula "
            f"{FITTYP_LABEL[fittyp]} is meaningless without them (defaults exist only for coefficients whose "
            "default switches an effect off)"
        )
    missing = []
    for key, (_, default, versions) in COEFFICIENTS.items():
        if key not in params:
            if version in versions:
                missing.append(key)
            params[key] = default
    if version == 61 and "INFLPRES" in missing:
        params["INFLPRES"] = params["NOMPRES"]
    if version == 52:
        params.update(MF52_FIXED)
    if missing:
        shown = ", ".join(f"{k}={params[k]:g}" for k in missing)
        warnings.warn(f"{where}: {len(missing)} coefficient(s) missing or blank, defaulted: {shown}", stacklevel=3)
    for key in USUAL:
        note = unusual_coefficient_note(key, params[key])
        if note:
            warnings.warn(f"{where}: [{POSITIVE[key][0]}] key {note} and the file's [UNITS]", stacklevel=3)
    if version == 61 and params["Q_RE0"] <= 0:
        warnings.warn(
            f"{where}: [VERTICAL] key Q_RE0 = {params['Q_RE0']:g} is not a free-radius ratio (expected about 1); "
            "the effective rolling radius Re is evaluated with Q_RE0 = 1",
            stacklevel=3,
        )
    if version == 61 and params["NOMPRES"] <= 0:
        raise ValueError(
            f"{where}: [OPERATING_CONDITIONS] key NOMPRES must be > 0 Pa for MF 6.1 (got {params['NOMPRES']})"
        )
    checked = [
        (key, "OPERATING_CONDITIONS", " (converted to Pa by the file's [UNITS])") for key in PRESSURE_COEFFICIENTS
    ]
    checked += [(key, "SCALING_COEFFICIENTS", "") for key in FRICTION_SCALES]
    for key, section, note in checked:
        problem = coefficient_problem(key, params[key])
        if problem:
            raise ValueError(f"{where}: [{section}] key {key} = {problem}{note}")
    for key, (section, unit) in POSITIVE.items():
        if params[key] <= 0:
            raise ValueError(f"{where}: [{section}] key {key} must be > 0 {unit} (got {params[key]})")
    if not iso_w_cornering_stiffness(params):
        warnings.warn(f"{where}: {WRONG_STIFFNESS_SIGN}", stacklevel=3)
    arrays = {k: jax.device_put(v) for k, v in params.items()}  # jnp.asarray would compile a copy
    side = str(tir.get("TYRESIDE", "MODEL", "UNKNOWN")).strip().upper()
    if side not in TYRESIDES:
        warnings.warn(
            f"{where}: [MODEL] key TYRESIDE = {side!r} is none of {', '.join(TYRESIDES)}: a car takes the tyre as "
            "right-hand data (its left wheels get the mirror image); write 'LEFT' if it was measured on a left tyre",
            stacklevel=3,
        )
    label = name if name is not None else (pathlib.Path(tir.path).name if tir.path else "")
    return MagicFormula(params=arrays, fittyp=fittyp, tyreside=side, name=label, source=tir)


TYRESIDES = ("LEFT", "RIGHT", "SYMMETRIC", "UNKNOWN")  # the labels MF-Tyre files use; only LEFT mirrors (`right_hand`)


def tested_range(model: MagicFormula, key: str, section: str) -> tuple[float | None, float | None]:
    """The (min, max) that a model's .tir gives for `key` in `section` (FZ in VERTICAL_FORCE_RANGE, PRES in
    INFLATION_PRESSURE_RANGE, ALP in SLIP_ANGLE_RANGE, KPU in LONG_SLIP_RANGE), in SI units like ``model.params``,
    each None where the file gives no number for it (a model built without a file gives none)."""
    if model.source is None:
        return None, None
    return tuple(
        float(model.params[k]) if k in model.params and model.source.get(k, section) is not None else None
        for k in (f"{key}MIN", f"{key}MAX")
    )


def _line_of(tir: TirFile, key: str) -> str:
    if tir.path is None:
        return ""
    try:
        lines = pathlib.Path(tir.path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return ""
    for i, line in enumerate(lines, start=1):
        if line.strip().upper().startswith(key) and "=" in line:
            return f", line {i}"
    return ""


def load_tir(path: str | pathlib.Path, *, fittyp: int | None = None) -> MagicFormula:
    """Read a .tir file into a `MagicFormula` (evaluated exactly as written: no grip factor, no mirroring).

    Args:
      path: The .tir file.
      fittyp: Override the file's FITTYP (e.g. 6 for an MF-Tyre 5.0 FITTYP 5 file).

    Returns:
      The model; a missing coefficient whose default switches its effect off (see `tyre._coefficients`) takes
      that default, with a warning naming it.

    Raises:
      ValueError: for a malformed or binary file, an unsupported FITTYP or a missing core coefficient
        (`tyre.REQUIRED`), naming the file, line and key.
    """
    return model_from_tir(read_tir(path), fittyp=fittyp)


def tir_text(model: MagicFormula) -> str:
    """.tir file text of a model, SI units, coefficient values exactly as in ``model.params``.

    A file holds a tyre as measured, TYRESIDE naming the side: a mirrored model (`mirror`) is written as the tyre
    it mirrors (`as_measured`), labelled so that a car reads the same tyre back on each wheel."""
    model = as_measured(model)
    source = model.source
    if source is None:
        source = TirFile(sections=(), path=None)
    values: dict[tuple[str, str], float | str] = {}
    present = set()
    for sec in source.sections:
        if sec.name in _SKIP_SECTIONS:
            continue
        for key, _ in sec.entries:
            if sec.name == "MODEL" and key in ("FITTYP", "TYRESIDE"):
                values[(sec.name, key)] = model.fittyp if key == "FITTYP" else model.tyreside
            elif key in model.params and key not in present and (sec.name != "MODEL" or key in _MODEL_NUMBERS):
                values[(sec.name, key)] = float(model.params[key])
                present.add(key)
    extra: dict[str, dict[str, float]] = {}
    if source.get("FITTYP", "MODEL") is None:
        extra.setdefault("MODEL", {})["FITTYP"] = model.fittyp
    if model.source is None or source.get("TYRESIDE", "MODEL") is None:
        extra.setdefault("MODEL", {})["TYRESIDE"] = model.tyreside
    for key, value in model.params.items():
        if key not in present:
            section = COEFFICIENTS.get(key, ("EXTRA_COEFFICIENTS",))[0]
            extra.setdefault(section, {})[key] = float(value)
    if model.source is None:
        extra = {
            "MDI_HEADER": {"FILE_TYPE": "tir", "FILE_VERSION": 3.0, "FILE_FORMAT": "ASCII"},
            "UNITS": {
                "LENGTH": "meter",
                "FORCE": "newton",
                "ANGLE": "radians",
                "MASS": "kg",
                "TIME": "second",
            },
            **extra,
        }
    return format_tir(source, values, extra)


def save_tir(model: MagicFormula, path: str | pathlib.Path) -> pathlib.Path:
    """Write a model as a .tir file (SI units); reading it back gives identical coefficient values and the same
    tyre on each wheel of a car (a mirrored model is written as the tyre it mirrors, see `tir_text`).

    Returns:
      The path written.
    """
    path = pathlib.Path(path)
    path.write_text(tir_text(model), encoding="utf-8")
    return path
