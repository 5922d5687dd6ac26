"""Full Magic Formula 6.1 fit across all bins, stage by stage, with the model's own JAX equations (`tyre.forces`).

Stages (each a robust bounded Levenberg–Marquardt fit of a subset of .tir coefficients, earlier stages frozen):
pure lateral Fy0 (cornering bins), aligning moment Mz0 (cornering bins with MZ), pure longitudinal Fx0
(drive/brake bins at α ≈ 0), combined slip Fx and Fy (drive/brake bins at α ≠ 0). A coefficient is fitted only
when the data can determine it (load terms need two or more loads, camber terms two or more inclinations, and so
on); the rest keep their neutral values (0; PKY4 = 2 with fewer than three loads, PKY2 = 2 with one load). Start
values come from the per-bin fits.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ._bin_fit import BinFit, fit_statistics, noise_sigma
from ._coefficients import PRESSURE_SPAN, WRONG_STIFFNESS_SIGN, iso_w_cornering_stiffness, pressure_problem
from ._equations import forces
from ._lm import least_squares
from ._magic_formula import MagicFormula
from ._magic_formula import replace_checked as replace
from ._segment import TOLERANCE, Bin, levels
from ._tir import parse_tir
from ._tir_model import model_from_tir

_WIDE = 100.0

PKY2_UNPINNED = 2.0  # the neutral model's PKY2 (peak cornering stiffness at 2 FNOMIN), kept without two loads


@dataclasses.dataclass(frozen=True)
class StageFit:
    """One stage of the global fit.

    Attributes:
      name: ``"Fy0"``, ``"Mz0"``, ``"Fx0"`` or ``"combined"``. coefficients: fitted .tir names and values.
      rms: RMS residual per model output (``fy0``, ``mz``, ``fx0``, ``fx``, ``fy``; N or N·m). r2: R² per output.
      n: samples used. accepted: accepted LM steps. bins: the bins fitted.
      per_bin: One record per (bin, output): ``bin`` (index into ``bins``), ``output``, ``rms``, ``r2``, ``n``.
    """

    name: str
    coefficients: dict[str, float]
    rms: dict[str, float]
    r2: dict[str, float]
    n: int
    accepted: int
    bins: list[Bin]
    per_bin: list[dict]


# Model outputs a row can be compared with, by code (one compiled solver serves every stage).
OUTPUTS = ("fy0", "mz", "fx0", "fx", "fy")
_ROWS = 4096  # rows per stage (samples x channels); more samples are decimated evenly, fewer are padded
_SLOTS = 28  # most coefficients fitted in one stage
# Every coefficient a stage may fit: one static list, so that one compiled solver serves every stage and data set.
FITTED = tuple(
    """PCY1 PDY1 PDY2 PDY3 PEY1 PEY2 PEY3 PEY4 PKY1 PKY2 PKY3 PKY4 PKY5 PKY6 PKY7 PHY1 PHY2 PVY1 PVY2 PVY3 PVY4
    PPY1 PPY2 PPY3 PPY4 PPY5 PCX1 PDX1 PDX2 PDX3 PEX1 PEX2 PEX3 PEX4 PKX1 PKX2 PKX3 PHX1 PHX2 PVX1 PVX2 PPX1 PPX2
    PPX3 PPX4 QBZ1 QBZ2 QBZ3 QBZ9 QCZ1 QDZ1 QDZ2 QDZ3 QDZ4 QDZ6 QDZ7 QDZ8 QDZ9 QEZ1 QEZ2 QHZ1 QHZ2 QHZ3 QHZ4 PPZ1
    RBX1 RBX2 RCX1 REX1 RHX1 RBY1 RBY2 RCY1 REY1 RHY1 RVY1 RVY2 RVY5 RVY6""".split()
)


def _rows(bins: list[Bin], channels: dict[str, str], pure_lateral: bool = False) -> dict[str, np.ndarray]:
    """Rows of one stage: the bins' samples (decimated to fit _ROWS) once per data channel, padded with weight 0.

    Args:
      channels: Data channel -> model output (`OUTPUTS`), e.g. {"fy": "fy0"}.
      pure_lateral: Evaluate at κ = 0 (cornering runs are free rolling; SL only holds noise).
    """
    total = sum(b.n for b in bins) * len(channels)
    step = max(1, math.ceil(total / _ROWS))
    cols = {k: [] for k in ("fz", "kappa", "alpha", "gamma", "pressure", "speed", "target", "scale", "code", "bin")}
    for i, b in enumerate(bins):
        sl = slice(None, None, step)
        for channel, output in channels.items():
            n = len(b.data["fz"][sl])
            for k in ("fz", "kappa", "alpha", "gamma", "pressure", "speed"):
                cols[k].append(np.zeros(n) if (k == "kappa" and pure_lateral) else b.data[k][sl])
            sigma = max(noise_sigma(b.data[channel]), 1e-3 * float(np.max(np.abs(b.data[channel]))), 1e-6)
            cols["target"].append(b.data[channel][sl])
            cols["scale"].append(np.full(n, 2.0 * sigma))
            cols["code"].append(np.full(n, OUTPUTS.index(output)))
            cols["bin"].append(np.full(n, i))
    rows = {k: np.concatenate(v) for k, v in cols.items()}
    n = len(rows["fz"])
    pad = {"fz": 1.0, "pressure": float(np.median(rows["pressure"])), "speed": float(np.median(rows["speed"]))}
    rows = {k: np.pad(v, (0, _ROWS - n), constant_values=pad.get(k, 0.0)) for k, v in rows.items()}
    rows["scale"][n:] = 1.0
    rows["weight"] = np.arange(_ROWS) < n
    return rows


@functools.partial(jax.jit, static_argnames=("names",))
def _solve(theta0, lower, upper, slots, active, base, rows, names):
    """Fit the coefficients ``names[slots]`` (unused slots point at a dummy entry) to one stage's rows."""

    def predict(theta):
        full = jnp.concatenate([jnp.stack([jnp.asarray(base[n], float) for n in names]), jnp.zeros(1)])
        full = full.at[slots].set(jnp.where(active, theta, full[slots]))
        model = replace(base, **{n: full[i] for i, n in enumerate(names)})
        out = forces(model, *(rows[k] for k in ("fz", "kappa", "alpha", "gamma", "pressure", "speed")))
        choices = jnp.stack([getattr(out, o) for o in OUTPUTS])
        return jnp.take_along_axis(choices, rows["code"][None, :], axis=0)[0]

    def residual(theta):
        return jnp.where(rows["weight"], (predict(theta) - rows["target"]) / rows["scale"], 0.0)

    result = least_squares(residual, theta0, lower, upper, active=active, iterations=40)
    return result, result.residual * rows["scale"] + rows["target"]  # the model at the solution (used rows)


def _fit_stage(base, start, bounds, rows, bins) -> tuple[MagicFormula, StageFit]:
    """Fit the coefficients in ``start`` (bounded) to ``rows``; returns the updated model and the stage summary."""
    fitted_names = tuple(start)
    if len(fitted_names) > _SLOTS:
        raise ValueError(f"a stage fits at most {_SLOTS} coefficients, got {len(fitted_names)}")
    pad = _SLOTS - len(fitted_names)
    slots = jnp.asarray([FITTED.index(n) for n in fitted_names] + [len(FITTED)] * pad)
    theta0 = jnp.asarray([start[n] for n in fitted_names] + [0.0] * pad)
    lower = jnp.asarray([bounds[n][0] for n in fitted_names] + [-1.0] * pad)
    upper = jnp.asarray([bounds[n][1] for n in fitted_names] + [1.0] * pad)
    active = jnp.arange(_SLOTS) < len(fitted_names)
    data = {k: jnp.asarray(v) for k, v in rows.items() if k != "bin"}
    base = replace(base, **{k: np.float64(v) for k, v in base.params.items()})  # same leaf types every stage
    # Without the file metadata (static fields) every data set shares the compiled solver.
    plain = dataclasses.replace(base, source=None, name="")
    result, pred = _solve(theta0, lower, upper, slots, active, plain, data, FITTED)
    fitted = {n: np.float64(v) for n, v in zip(fitted_names, np.asarray(result.x))}
    model = replace(base, **fitted)
    pred, used = np.asarray(pred), rows["weight"]
    res = pred - rows["target"]
    rms, r2, per_bin = {}, {}, []
    for code in np.unique(rows["code"][used]):
        m = used & (rows["code"] == code)
        rms[OUTPUTS[code]], r2[OUTPUTS[code]] = fit_statistics(res[m], rows["target"][m])
        for i in np.unique(rows["bin"][m]):
            mb = m & (rows["bin"] == i)
            b_rms, b_r2 = fit_statistics(res[mb], rows["target"][mb])
            per_bin.append({"bin": int(i), "output": OUTPUTS[code], "rms": b_rms, "r2": b_r2, "n": int(mb.sum())})
    return model, StageFit("", fitted, rms, r2, int(used.sum()), int(result.accepted), bins, per_bin)


def _count_levels(values: np.ndarray, tol: float) -> int:
    return len(levels(np.asarray(values, dtype=float), tol, 1)) if len(values) else 0


def _levels_of(bins: list[Bin]) -> dict[str, int]:
    return {
        k: _count_levels(np.array([getattr(b, k) for b in bins]), TOLERANCE[k]) for k in ("fz", "gamma", "pressure")
    }


def _select(terms: list[tuple[str, float, tuple[float, float], dict[str, int]]], counts: dict[str, int]):
    """The terms whose data requirements ({"fz": 2, ...}) are met: (start values, bounds)."""
    start, bounds = {}, {}
    for name, value, bound, need in terms:
        if all(counts.get(k, 0) >= n for k, n in need.items()):
            start[name] = value
            bounds[name] = bound
    return start, bounds


def _base_model(
    fnomin: float, pressure: float, radius: float, stiffness: float, speed: float, ranges: dict
) -> MagicFormula:
    """A neutral MF 6.1 model (all coefficients 0 or their defaults) at the data's nominal conditions.

    Raises:
      ValueError: where the data's pressure is no tyre pressure (a pressure channel in another unit).
    """
    if pressure_problem(pressure):
        low, high = PRESSURE_SPAN
        raise ValueError(
            f"the runs' middle pressure is {pressure / 1e3:.4g} kPa, not a tyre pressure ({low / 1e3:g} to "
            f"{high / 1e3:g} kPa): check the unit of their channel P (the reader's warning above)"
        )
    text = f"""[MDI_HEADER]
FILE_TYPE = 'tir'
FILE_VERSION = 3.0
FILE_FORMAT = 'ASCII'
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
ANGLE = 'radians'
MASS = 'kg'
TIME = 'second'
[MODEL]
FITTYP = 61
TYRESIDE = 'LEFT'
LONGVL = {speed:.6g}
VXLOW = 1
[DIMENSION]
UNLOADED_RADIUS = {radius:.6g}
[OPERATING_CONDITIONS]
INFLPRES = {pressure:.6g}
NOMPRES = {pressure:.6g}
[VERTICAL]
FNOMIN = {fnomin:.6g}
VERTICAL_STIFFNESS = {stiffness:.6g}
[VERTICAL_FORCE_RANGE]
FZMIN = {ranges["fz"][0]:.6g}
FZMAX = {ranges["fz"][1]:.6g}
[LONG_SLIP_RANGE]
KPUMIN = {ranges["kappa"][0]:.6g}
KPUMAX = {ranges["kappa"][1]:.6g}
[SLIP_ANGLE_RANGE]
ALPMIN = {ranges["alpha"][0]:.6g}
ALPMAX = {ranges["alpha"][1]:.6g}
[INCLINATION_ANGLE_RANGE]
CAMMIN = {ranges["gamma"][0]:.6g}
CAMMAX = {ranges["gamma"][1]:.6g}
[INFLATION_PRESSURE_RANGE]
PRESMIN = {ranges["pressure"][0]:.6g}
PRESMAX = {ranges["pressure"][1]:.6g}
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.6
PDX1 = 1.0
PKX1 = 20.0
RCX1 = 1.0
[LATERAL_COEFFICIENTS]
PCY1 = 1.3
PDY1 = 1.0
PKY1 = -20.0
PKY2 = {PKY2_UNPINNED}
PKY4 = 2.0
RCY1 = 1.0
[ALIGNING_COEFFICIENTS]
QBZ1 = 10.0
QCZ1 = 1.1
"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return model_from_tir(parse_tir(text, "<fitted>"), name="fitted")


def _nominal(values: np.ndarray, tol: float) -> float:
    """The middle set-point level of a channel (median level)."""
    lv = levels(np.asarray(values, dtype=float), tol, 1)
    return float(lv[len(lv) // 2]) if lv.size else float(np.median(values))


def _radius(bins: list[Bin]) -> tuple[float, float]:
    """Unloaded radius (m) and vertical stiffness (N/m) from a straight line RL = R0 − Fz/Cz through the bins.

    Without a loaded-radius channel: 0.2 m (with a warning) and 0; at one tested load the largest loaded radius
    and 0; a stiffness outside 10⁴–10⁷ N/m (RL not resolved) is 0.
    """
    have = [b for b in bins if "loaded_radius" in b.data]
    if not have:
        warnings.warn("no loaded radius (RL) recorded: UNLOADED_RADIUS is a placeholder 0.2 m", stacklevel=3)
        return 0.2, 0.0
    fz = np.array([b.fz for b in have])
    rl = np.array([np.median(b.data["loaded_radius"]) for b in have])
    if len(levels(fz, TOLERANCE["fz"], 1)) < 2:
        return float(rl.max()), 0.0
    slope, r0 = np.polyfit(fz, rl, 1)
    stiffness = -1.0 / slope if slope < 0 else math.inf
    return float(r0), float(stiffness) if 1e4 <= stiffness <= 1e7 else 0.0  # 0: not measurable from these data


def _line(x, y) -> tuple[float, float]:
    """Intercept and slope of a least-squares line (slope 0 with fewer than two distinct x)."""
    if len(np.unique(np.round(x, 9))) < 2:
        return float(np.mean(y)), 0.0
    slope, intercept = np.polyfit(x, y, 1)
    return float(intercept), float(slope)


def _nearest(fits: list[BinFit], gamma: float, pressure: float) -> list[BinFit]:
    """The bin fits at the inclination and pressure closest to (gamma, pressure): the load series for start values."""
    g = min(abs(f.bin.gamma - gamma) for f in fits)
    near_g = [f for f in fits if abs(f.bin.gamma - gamma) <= g + TOLERANCE["gamma"]]
    p = min(abs(f.bin.pressure - pressure) for f in near_g)
    return [f for f in near_g if abs(f.bin.pressure - pressure) <= p + TOLERANCE["pressure"]]


def _lateral_terms(fits: list[BinFit], fz0: float, p0: float):
    series = _nearest(fits, 0.0, p0)
    dfz = np.array([(f.bin.fz - fz0) / fz0 for f in series])
    v = {k: np.array([f.values[k] for f in series]) for k in series[0].values}
    pdy1, pdy2 = _line(dfz, v["muy"])
    fz = np.array([f.bin.fz for f in series])
    pky1, pky2 = _stiffness_start(fz, v["kya"], fz0)
    e = 0.5 * (v["ey_pos"] + v["ey_neg"])
    pey1, pey2 = _line(dfz, np.clip(e, -5, 0.9))
    phy1, phy2 = _line(dfz, v["shy"])
    pvy1, pvy2 = _line(dfz, v["svy"] / fz)
    sign = 1.0 if pky1 > 0 else -1.0
    return [
        ("PCY1", float(np.median(v["cy"])), (0.5, 3.0), {}),
        ("PDY1", pdy1, (0.05, 10.0), {}),
        ("PEY1", pey1, (-10.0, 1.0), {}),
        ("PEY3", 0.0, (-2.0, 2.0), {}),
        ("PKY1", pky1, tuple(sorted((sign * 0.1, sign * 1000.0))), {}),
        ("PKY2", pky2, (0.05, 50.0), {"fz": 2}),  # one load cannot tell it from PKY1
        ("PKY4", 2.0, (1.0, 4.0), {"fz": 3}),
        ("PHY1", phy1, (-0.2, 0.2), {}),
        ("PVY1", pvy1, (-1.0, 1.0), {}),
        ("PDY2", pdy2, (-5.0, 5.0), {"fz": 2}),
        ("PEY2", pey2, (-_WIDE, _WIDE), {"fz": 2}),
        ("PHY2", phy2, (-1.0, 1.0), {"fz": 2}),
        ("PVY2", pvy2, (-5.0, 5.0), {"fz": 2}),
        ("PDY3", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("PEY4", 0.0, (-20.0, 20.0), {"gamma": 2}),
        ("PKY3", 0.0, (-5.0, 5.0), {"gamma": 2}),
        ("PKY6", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("PVY3", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("PKY7", 0.0, (-_WIDE, _WIDE), {"gamma": 2, "fz": 2}),
        ("PVY4", 0.0, (-_WIDE, _WIDE), {"gamma": 2, "fz": 2}),
        ("PKY5", 0.0, (-_WIDE, _WIDE), {"gamma": 3}),
        ("PPY1", 0.0, (-_WIDE, _WIDE), {"pressure": 2}),
        ("PPY3", 0.0, (-_WIDE, _WIDE), {"pressure": 2}),
        ("PPY5", 0.0, (-_WIDE, _WIDE), {"pressure": 2, "gamma": 2}),
        ("PPY2", 0.0, (-_WIDE, _WIDE), {"pressure": 2, "fz": 3}),
        ("PPY4", 0.0, (-_WIDE, _WIDE), {"pressure": 3}),
    ]


def _stiffness_start(fz: np.ndarray, k: np.ndarray, fz0: float) -> tuple[float, float]:
    """PKY1, PKY2 of K = PKY1·Fz0·sin(2·atan(Fz/(PKY2·Fz0))) by a scan over PKY2 and least squares for PKY1; one
    tested load cannot tell them apart, so there PKY2 keeps the neutral model's `PKY2_UNPINNED`."""
    best = (math.inf, -20.0, PKY2_UNPINNED)
    one_load = len(np.unique(np.round(fz, 6))) < 2
    for pky2 in [PKY2_UNPINNED] if one_load else np.geomspace(0.2, 20.0, 200):
        shape = fz0 * np.sin(2 * np.arctan(fz / (pky2 * fz0)))
        pky1 = float(shape @ k / (shape @ shape))
        err = float(np.sum((pky1 * shape - k) ** 2))
        if err < best[0]:
            best = (err, pky1, float(pky2))
    return best[1], best[2]


def _longitudinal_terms(fits: list[BinFit], fz0: float, p0: float):
    series = _nearest(fits, 0.0, p0)
    dfz = np.array([(f.bin.fz - fz0) / fz0 for f in series])
    fz = np.array([f.bin.fz for f in series])
    v = {k: np.array([f.values[k] for f in series]) for k in series[0].values}
    pdx1, pdx2 = _line(dfz, v["mux"])
    pkx1, pkx2 = _line(dfz, v["kxk"] / fz)
    e = 0.5 * (v["ex_pos"] + v["ex_neg"])
    pex1, pex2 = _line(dfz, np.clip(e, -5, 0.9))
    phx1, phx2 = _line(dfz, v["shx"])
    pvx1, pvx2 = _line(dfz, v["svx"] / fz)
    return [
        ("PCX1", float(np.median(v["cx"])), (0.5, 3.0), {}),
        ("PDX1", pdx1, (0.05, 10.0), {}),
        ("PEX1", pex1, (-10.0, 1.0), {}),
        ("PEX4", 0.0, (-2.0, 2.0), {}),
        ("PKX1", pkx1, (0.1, 1000.0), {}),
        ("PHX1", phx1, (-0.1, 0.1), {}),
        ("PVX1", pvx1, (-1.0, 1.0), {}),
        ("PDX2", pdx2, (-5.0, 5.0), {"fz": 2}),
        ("PEX2", pex2, (-_WIDE, _WIDE), {"fz": 2}),
        ("PKX2", pkx2, (-1000.0, 1000.0), {"fz": 2}),
        ("PHX2", phx2, (-1.0, 1.0), {"fz": 2}),
        ("PVX2", pvx2, (-5.0, 5.0), {"fz": 2}),
        ("PEX3", 0.0, (-_WIDE, _WIDE), {"fz": 3}),
        ("PKX3", 0.0, (-10.0, 10.0), {"fz": 3}),
        ("PDX3", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("PPX1", 0.0, (-_WIDE, _WIDE), {"pressure": 2}),
        ("PPX3", 0.0, (-_WIDE, _WIDE), {"pressure": 2}),
        ("PPX2", 0.0, (-_WIDE, _WIDE), {"pressure": 3}),
        ("PPX4", 0.0, (-_WIDE, _WIDE), {"pressure": 3}),
    ]


def _aligning_terms(bins: list[Bin], base: MagicFormula):
    """Mz0 terms; the pneumatic trail at small slip (−slope(Mz)/slope(Fy)) gives the start of QDZ1."""
    small = [np.abs(b.data["alpha"]) < math.radians(1.5) for b in bins]
    a = np.concatenate([b.data["alpha"][m] for b, m in zip(bins, small)])
    fy = np.concatenate([b.data["fy"][m] for b, m in zip(bins, small)])
    mz = np.concatenate([b.data["mz"][m] for b, m in zip(bins, small)])
    fz = np.concatenate([b.data["fz"][m] for b, m in zip(bins, small)])
    trail = -np.polyfit(a, mz / fz, 1)[0] / np.polyfit(a, fy / fz, 1)[0]
    qdz1 = float(np.clip(trail / float(base["UNLOADED_RADIUS"]), -1.0, 1.0))
    return [
        ("QBZ1", 10.0, (0.1, _WIDE), {}),
        ("QCZ1", 1.1, (0.5, 3.0), {}),
        ("QDZ1", qdz1, (-1.0, 1.0), {}),
        ("QEZ1", 0.0, (-10.0, 1.0), {}),
        ("QHZ1", 0.0, (-0.2, 0.2), {}),
        ("QBZ9", 10.0, (0.0, _WIDE), {}),
        ("QDZ6", 0.0, (-1.0, 1.0), {}),
        ("QBZ2", 0.0, (-_WIDE, _WIDE), {"fz": 2}),
        ("QDZ2", 0.0, (-_WIDE, _WIDE), {"fz": 2}),
        ("QEZ2", 0.0, (-_WIDE, _WIDE), {"fz": 2}),
        ("QHZ2", 0.0, (-1.0, 1.0), {"fz": 2}),
        ("QDZ7", 0.0, (-_WIDE, _WIDE), {"fz": 2}),
        ("QBZ3", 0.0, (-_WIDE, _WIDE), {"fz": 3}),
        ("QDZ8", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("QHZ3", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("QDZ3", 0.0, (-_WIDE, _WIDE), {"gamma": 2}),
        ("QDZ9", 0.0, (-_WIDE, _WIDE), {"gamma": 2, "fz": 2}),
        ("QHZ4", 0.0, (-_WIDE, _WIDE), {"gamma": 2, "fz": 2}),
        ("QDZ4", 0.0, (-_WIDE, _WIDE), {"gamma": 3}),
        ("PPZ1", 0.0, (-_WIDE, _WIDE), {"pressure": 2}),
    ]


def _combined_terms():
    """Combined-slip terms; RCX1, REX1, RBY2 and RHX1 need two or more slip angles besides zero."""
    return [
        ("RBX1", 10.0, (0.1, _WIDE), {}),
        ("RBX2", 10.0, (-_WIDE, _WIDE), {}),
        ("RBY1", 10.0, (0.1, _WIDE), {}),
        ("RCY1", 1.0, (0.3, 3.0), {}),
        ("RHY1", 0.0, (-0.2, 0.2), {}),
        ("RVY1", 0.0, (-_WIDE, _WIDE), {}),
        ("RVY5", 1.9, (-_WIDE, _WIDE), {}),
        ("RVY6", 10.0, (-_WIDE, _WIDE), {}),
        ("RVY2", 0.0, (-_WIDE, _WIDE), {"fz": 2}),
        ("REY1", 0.0, (-10.0, 1.0), {}),
        ("RCX1", 1.0, (0.3, 3.0), {"alpha": 2}),
        ("REX1", 0.0, (-10.0, 1.0), {"alpha": 2}),
        ("RBY2", 0.0, (-_WIDE, _WIDE), {"alpha": 2}),
        ("RHX1", 0.0, (-0.2, 0.2), {"alpha": 2}),
    ]


@dataclasses.dataclass(frozen=True)
class GlobalFit:
    """The full MF 6.1 fit: the model and its stages (in fitting order)."""

    model: MagicFormula
    stages: list[StageFit]


def fit_mf61(
    lateral: list[BinFit],
    longitudinal: list[BinFit],
    cornering: list[Bin],
    combined: list[Bin],
) -> GlobalFit:
    """Fit MF 6.1 coefficients to all data, stage by stage, starting from the per-bin fits.

    Args:
      lateral: Per-bin Fy0 fits of the cornering bins (needed; they set FNOMIN, NOMPRES and the start values).
      longitudinal: Per-bin Fx0 fits of the drive/brake bins at α ≈ 0 (may be empty).
      cornering: The cornering bins (Fy0 and, where MZ was recorded, Mz0 data).
      combined: Drive/brake bins at α ≠ 0 (combined-slip data; may be empty).

    Returns:
      A `GlobalFit`; without ``longitudinal`` fits the Fx and combined-slip coefficients keep neutral placeholder
      values (PCX1 = 1.6, PKX1 = 20, RCX1 = RCY1 = 1, the rest 0) but for the Fx peak, whose coefficients (PDX1-3,
      PPX3-4) are the fitted Fy peak's, so that a lap reads mu_x = mu_y from it. FNOMIN is the middle tested load,
      NOMPRES = INFLPRES the middle tested pressure, LONGVL the mean belt speed, UNLOADED_RADIUS and
      VERTICAL_STIFFNESS from the loaded radius (when RL was recorded).
    """
    if not lateral:
        raise ValueError("the MF 6.1 fit needs cornering data (pure lateral sweeps); none was found")
    every = cornering + combined + [f.bin for f in longitudinal]
    fz0 = _nominal(np.array([f.bin.fz for f in lateral]), TOLERANCE["fz"])
    p0 = _nominal(np.array([f.bin.pressure for f in lateral]), TOLERANCE["pressure"])
    r0, cz = _radius(every)
    ranges = {
        "fz": (0.0, max(float(np.max(b.data["fz"])) for b in every)),  # the largest load the rig applied
        "kappa": (min(float(b.data["kappa"].min()) for b in every), max(float(b.data["kappa"].max()) for b in every)),
        "alpha": (min(float(b.data["alpha"].min()) for b in every), max(float(b.data["alpha"].max()) for b in every)),
        "gamma": (min(b.gamma for b in every), max(b.gamma for b in every)),
        "pressure": (min(b.pressure for b in every), max(b.pressure for b in every)),
    }
    speed = float(np.mean([b.speed for b in every]))
    model = _base_model(fz0, p0, r0, cz, speed, ranges)

    with_mz = [b for b in cornering if "mz" in b.data]
    pure_x = [f.bin for f in longitudinal]
    counts = _levels_of([f.bin for f in lateral])
    counts_x = _levels_of(pure_x) if pure_x else {}
    counts_c = _levels_of(combined) | {
        "alpha": _count_levels(np.array([b.alpha for b in combined]), TOLERANCE["alpha"])
    }
    plan = [
        ("Fy0", _lateral_terms(lateral, fz0, p0), counts, cornering, {"fy": "fy0"}),
        ("Mz0", _aligning_terms(with_mz, model) if with_mz else [], counts, with_mz, {"mz": "mz"}),
        ("Fx0", _longitudinal_terms(longitudinal, fz0, p0) if pure_x else [], counts_x, pure_x, {"fx": "fx0"}),
        (
            "combined",
            _combined_terms() if pure_x else [],
            counts_c,
            combined,
            {"fx": "fx", "fy": "fy"},
        ),
    ]
    stages = []
    for name, terms, level_counts, bins, channels in plan:
        start, bounds = _select(terms, level_counts)
        if not start or not bins:
            continue
        model = replace(model, **{k: np.float64(v) for k, v in start.items()})
        model, fit = _fit_stage(model, start, bounds, _rows(bins, channels, pure_lateral=name in ("Fy0", "Mz0")), bins)
        stages.append(dataclasses.replace(fit, name=name))
    if not iso_w_cornering_stiffness({k: float(model[k]) for k in ("PKY1", "PKY2", "PKY4", "LKY")}):
        warnings.warn(f"the fitted tyre: {WRONG_STIFFNESS_SIGN}", stacklevel=3)
    if not pure_x:  # the longitudinal peak follows the lateral one: mu_x = mu_y, as the fit report says
        model = replace(model, **{x: model[y] for x, y in _LONGITUDINAL_FROM_LATERAL.items()})
    return GlobalFit(model=model, stages=stages)


# Without drive/brake data the Fx peak takes the fitted Fy peak's coefficients (load, camber and pressure terms).
_LONGITUDINAL_FROM_LATERAL = {"PDX1": "PDY1", "PDX2": "PDY2", "PDX3": "PDY3", "PPX3": "PPY3", "PPX4": "PPY4"}
