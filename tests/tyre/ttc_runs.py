"""Small hand-made TTC-format runs for the reader, segmentation and fitting tests (SAE signs, TTC SI units)."""

from __future__ import annotations

import pathlib

import jax
import numpy as np

import tyre

NAMES = ["ET", "V", "N", "SA", "IA", "RL", "RE", "P", "FX", "FY", "FZ", "MX", "MZ", "NFX", "NFY"]
NAMES += ["RST", "TSTI", "TSTC", "TSTO", "AMBTMP", "SR", "SL"]
UNITS_SI = ["sec", "kph", "rpm", "deg", "deg", "cm", "cm", "kPa", "N", "N", "N", "N-m", "N-m", "none", "none"]
UNITS_SI += ["deg C"] * 5 + ["none", "none"]
RATE = 100.0  # Hz
SPEED = 40.0 / 3.6  # m/s
PRESSURE = 83e3  # Pa


@jax.jit
def _forces(model, fz, kappa, alpha, gamma, pressure, speed):
    f = tyre.forces(model, fz, kappa, alpha, gamma, pressure, speed)
    return f.fx, f.fy, f.mz


def sweep_run(
    model: tyre.MagicFormula,
    kind: str,
    loads,
    gammas=(0.0,),
    alphas=(0.0,),
    amplitude: float | None = None,
    duration: float = 6.0,
    noise: float = 4.0,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Columns (TTC names, TTC SI units, SAE signs) of a run: one 0 → +A → −A → 0 sweep per set point.

    Args:
      kind: ``"cornering"`` (slip-angle sweeps, amplitude in rad, default 12°) or ``"drive/brake"`` (slip-ratio
        sweeps, default amplitude 0.2) at each slip angle of ``alphas`` (rad, ISO).
      loads: Normal loads, N. gammas: inclinations, rad. noise: σ of the force noise, N.
    """
    rng = np.random.default_rng(seed)
    amp = amplitude if amplitude is not None else (np.radians(12.0) if kind == "cornering" else 0.2)
    n = int(duration * RATE)
    shape = np.sin(2 * np.pi * np.arange(n) / n)
    cols = {k: [] for k in ("fz", "kappa", "alpha", "gamma")}
    for gamma in gammas:
        for alpha in alphas if kind != "cornering" else (0.0,):
            for fz in loads:
                cols["fz"].append(np.full(n, float(fz)))
                cols["gamma"].append(np.full(n, gamma))
                if kind == "cornering":
                    cols["alpha"].append(amp * shape)
                    cols["kappa"].append(np.zeros(n))
                else:
                    cols["alpha"].append(np.full(n, alpha))
                    cols["kappa"].append(amp * shape)
    iso = {k: np.concatenate(v) for k, v in cols.items()}
    m = len(iso["fz"])
    fx, fy, mz = (
        np.asarray(x)
        for x in _forces(
            model, iso["fz"], iso["kappa"], iso["alpha"], iso["gamma"], np.full(m, PRESSURE), np.full(m, SPEED)
        )
    )
    fx = fx + rng.normal(0, noise, m)
    fy = fy + rng.normal(0, noise, m)
    sae = tyre.iso_to_sae(fz=iso["fz"], alpha=iso["alpha"], fy=fy, mz=mz)
    radius = 0.25 - iso["fz"] / 1.0e5
    return {
        "ET": np.arange(m) / RATE,
        "V": np.full(m, SPEED * 3.6),
        "N": SPEED / radius * 60 / (2 * np.pi),
        "SA": np.degrees(np.asarray(sae["alpha"])),
        "IA": np.degrees(iso["gamma"]),
        "RL": radius * 100,
        "RE": radius * 100,
        "P": np.full(m, PRESSURE / 1e3),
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
