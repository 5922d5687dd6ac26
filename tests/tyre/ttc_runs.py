"""Small hand-made TTC-format runs for the reader, segmentation and fitting tests (SAE signs, TTC SI units)."""

from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import tyre
from tyre._coefficients import COEFFICIENTS

NAMES = ["ET", "V", "N", "SA", "IA", "RL", "RE", "P", "FX", "FY", "FZ", "MX", "MZ", "NFX", "NFY"]
NAMES += ["RST", "TSTI", "TSTC", "TSTO", "AMBTMP", "SR", "SL"]
UNITS_SI = ["sec", "kph", "rpm", "deg", "deg", "cm", "cm", "kPa", "N", "N", "N", "N-m", "N-m", "none", "none"]
UNITS_SI += ["deg C"] * 5 + ["none", "none"]
RATE = 100.0  # Hz
SPEED = 40.0 / 3.6  # m/s
PRESSURE = 83e3  # Pa


ROWS, SWEEP = 16, 1201  # the fixed shape of `evaluate` (one compilation for every model and condition)


@jax.jit
def _forces(model, fz, kappa, alpha, gamma, pressure, speed):
    return tyre.forces(model, fz, kappa, alpha, gamma, pressure, speed)


def _canonical(model: tyre.MagicFormula) -> tyre.MagicFormula:
    """The model with only the coefficients the equations read and no file metadata (so jit traces it once)."""
    return tyre.MagicFormula(params={k: jnp.asarray(float(model.params[k])) for k in COEFFICIENTS}, fittyp=61)


def evaluate(model: tyre.MagicFormula, fz, kappa, alpha, gamma, pressure=PRESSURE, speed=SPEED) -> dict:
    """`tyre.forces` (jitted) at up to ROWS conditions (fz, gamma: one per row) x SWEEP slip values.

    ``kappa`` and ``alpha`` are each a scalar or a sweep of SWEEP values. Returns NumPy arrays (rows, SWEEP).
    """
    fz, gamma = np.atleast_1d(np.asarray(fz, float)), np.atleast_1d(np.asarray(gamma, float))
    n = max(len(fz), len(gamma))
    grid = [np.broadcast_to(np.asarray(x, float), (n, SWEEP)) for x in (fz[:, None], kappa, alpha, gamma[:, None])]
    pad = [np.concatenate([x, np.repeat(x[-1:], ROWS - n, axis=0)]) for x in grid]
    p = np.broadcast_to(np.asarray(pressure, float), (n, SWEEP)) if np.ndim(pressure) else np.full((n, SWEEP), pressure)
    p = np.concatenate([p, np.repeat(p[-1:], ROWS - n, axis=0)])
    out = _forces(_canonical(model), *pad, p, np.full((ROWS, SWEEP), speed))
    return {k: np.asarray(getattr(out, k))[:n] for k in ("fx", "fy", "mz", "fx0", "fy0", "kya", "kxk", "mux", "muy")}


def sweep_run(
    model: tyre.MagicFormula,
    kind: str,
    loads,
    gammas=(0.0,),
    alphas=(0.0,),
    amplitude: float | None = None,
    noise: float = 4.0,
    seed: int = 0,
    pressures=(PRESSURE,),
) -> dict[str, np.ndarray]:
    """Columns (TTC names, TTC SI units, SAE signs) of a run: one 0 → +A → −A → 0 sweep (SWEEP samples) per set point.

    Args:
      kind: ``"cornering"`` (slip-angle sweeps, amplitude in rad, default 12°) or ``"drive/brake"`` (slip-ratio
        sweeps, default amplitude 0.2) at each slip angle of ``alphas`` (rad, ISO).
      loads: Normal loads, N. gammas: inclinations, rad. pressures: Pa. noise: σ of the force noise, N.
    """
    rng = np.random.default_rng(seed)
    amp = amplitude if amplitude is not None else (np.radians(12.0) if kind == "cornering" else 0.2)
    sweep = amp * np.sin(2 * np.pi * np.arange(SWEEP) / SWEEP)
    alphas = alphas if kind != "cornering" else (0.0,)
    sets = [(p, g, a, fz) for p in pressures for g in gammas for a in alphas for fz in loads]
    pressure, gamma, alpha_set, fz = (np.array(c, dtype=float) for c in zip(*sets))
    cornering = kind == "cornering"
    kappa = np.zeros(SWEEP) if cornering else sweep
    alpha = sweep if cornering else alpha_set[:, None]
    f = evaluate(model, fz, kappa, alpha, gamma, pressure[:, None])
    iso = {
        "fz": np.repeat(fz, SWEEP),
        "gamma": np.repeat(gamma, SWEEP),
        "alpha": np.broadcast_to(alpha, (len(fz), SWEEP)).ravel(),
        "kappa": np.broadcast_to(kappa, (len(fz), SWEEP)).ravel(),
    }
    m = len(iso["fz"])
    fx = f["fx"].ravel() + rng.normal(0, noise, m)
    fy = f["fy"].ravel() + rng.normal(0, noise, m)
    sae = tyre.iso_to_sae(fz=iso["fz"], alpha=iso["alpha"], fy=fy, mz=f["mz"].ravel())
    radius = 0.25 - iso["fz"] / 1.0e5
    return {
        "ET": np.arange(m) / RATE,
        "V": np.full(m, SPEED * 3.6),
        "N": SPEED / radius * 60 / (2 * np.pi),
        "SA": np.degrees(np.asarray(sae["alpha"])),
        "IA": np.degrees(iso["gamma"]),
        "RL": radius * 100,
        "RE": radius * 100,
        "P": np.repeat(pressure, SWEEP) / 1e3,
        "FX": fx,
        "FY": np.asarray(sae["fy"]),
        "FZ": np.asarray(sae["fz"]),
        "MX": np.zeros(m),
        "MZ": np.asarray(sae["mz"]),
        "NFX": fx / np.asarray(sae["fz"]),
        "NFY": np.asarray(sae["fy"]) / np.asarray(sae["fz"]),
        **{k: np.full(m, 40.0) for k in ("RST", "TSTI", "TSTC", "TSTO", "AMBTMP")},
        "SR": iso["kappa"],
        "SL": iso["kappa"],
    }


def dat_text(columns: dict[str, np.ndarray], units: list[str] | None = None, description: str = "test run") -> str:
    """The text of a TTC .dat file with these columns (names in the order of ``columns``)."""
    names = list(columns)
    units = units if units is not None else [UNITS_SI[NAMES.index(n)] for n in names]
    rows = np.column_stack([columns[n] for n in names])
    body = "\n".join("\t".join(f"{v:.6f}" for v in row) for row in rows)
    return f"{description}\n" + "\t".join(names) + "\n" + "\t".join(units) + "\n" + body + "\n"


def write_dat(path: pathlib.Path, columns: dict[str, np.ndarray], **kwargs) -> pathlib.Path:
    """Write `dat_text` to ``path``."""
    path.write_text(dat_text(columns, **kwargs), encoding="utf-8")
    return path


# US-customary ("A" file) units: channel -> (unit token, factor from that unit to the SI file unit).
US_FACTORS = {"V": 1.609344, "RL": 2.54, "RE": 2.54, "P": 6.894757293168361, "MX": 1.3558179483314004}
US_FACTORS |= {"MZ": US_FACTORS["MX"], "FX": 4.4482216152605, "FY": 4.4482216152605, "FZ": 4.4482216152605}
_US_UNITS = {"V": "mph", "RL": "in", "RE": "in", "P": "psi", "MX": "lb-ft", "MZ": "lb-ft", "FX": "lb", "FY": "lb"}
_US_UNITS["FZ"] = "lb"
_TEMPERATURES = ("RST", "TSTI", "TSTC", "TSTO", "AMBTMP")


def to_us(columns: dict[str, np.ndarray]) -> tuple[list[str], dict[str, np.ndarray]]:
    """The columns in US-customary units (mph, in, psi, lb, lb-ft, deg F) and their unit tokens, in order."""
    units, out = [], {}
    for name, values in columns.items():
        if name in US_FACTORS:
            units.append(_US_UNITS[name])
            out[name] = values / US_FACTORS[name]
        elif name in _TEMPERATURES:
            units.append("deg F")
            out[name] = values * 9 / 5 + 32
        else:
            units.append(UNITS_SI[NAMES.index(name)])
            out[name] = values
    return units, out
