"""Per-bin pure-slip Magic Formula fits: one sin-curve F = D·sin[C·atan{B·x − E·(B·x − atan(B·x))}] + SV per bin.

Each bin (one load, inclination, pressure, speed) is fitted with D = μ·Fz, B = K/(C·D), x = slip + SH and a
separate curvature E for x ≥ 0 and x < 0: the quantities of a `tyre.CoefficientGrid` node. The small load-control
wobble inside a bin is taken out by scaling the curve with Fzᵢ/F̄z (μ and K/Fz are nearly constant over a few
per cent of load). All bins of a kind are fitted at once (vmap) with the robust Levenberg–Marquardt of
`tyre._lm`, residuals scaled by the bin's noise level, start values from the data (peak, slope at zero slip).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._lm import least_squares
from ._segment import CORNERING, Bin

# Parameter vector of a bin fit: μ, C, K/F̄z, E(x ≥ 0), E(x < 0), SH, SV/F̄z.
PARAMS = ("mu", "c", "k", "e_pos", "e_neg", "sh", "sv")
_NAMES = {
    "lateral": ("muy", "cy", "kya", "ey_pos", "ey_neg", "shy", "svy"),
    "longitudinal": ("mux", "cx", "kxk", "ex_pos", "ex_neg", "shx", "svx"),
    # Mz0(α) with the same sine curve (the original Magic Formula form of the aligning moment; not in the grid):
    # dz = peak Mz / Fz (m), kz = aligning stiffness (N·m/rad), svz (N·m).
    "aligning": ("dz", "cz", "kz", "ez_pos", "ez_neg", "shz", "svz"),
}
_DIRECTION = {"fy": "lateral", "fx": "longitudinal", "mz": "aligning"}
_SLIP = {"lateral": "alpha", "longitudinal": "kappa", "aligning": "alpha"}
_LINEAR_SLIP = {"lateral": math.radians(1.5), "longitudinal": 0.015, "aligning": math.radians(1.5)}
# Bounds per direction: μ (or dz, m), C upper, |K|/F̄z range, |SH| (rad or –), |SV|/F̄z.
_BOUNDS = {
    "lateral": ((0.05, 8.0), 2.5, (0.2, 1000.0), math.radians(6.0), 0.5),
    "longitudinal": ((0.05, 8.0), 2.5, (0.2, 1000.0), 0.05, 0.5),
    "aligning": ((1e-5, 0.5), 3.0, (1e-3, 100.0), math.radians(6.0), 0.05),
}
_MAX_POINTS = 1536  # per bin; longer bins are decimated evenly, shorter ones padded (one compiled solver for all)
_PAD_BINS = 16  # the number of bins is rounded up to a multiple of this


@dataclasses.dataclass(frozen=True)
class BinFit:
    """The fit of one bin.

    Attributes:
      bin: The fitted bin. channel: ``"fy"`` (lateral, slip α), ``"fx"`` (longitudinal, slip κ) or ``"mz"``
        (aligning moment, slip α).
      values: Grid quantities (`tyre.CoefficientGrid` names; see `names`): μ, K (N/rad or N), C, E±, SH (rad or –),
        SV (N); for ``"mz"`` dz (peak Mz/Fz, m), kz (N·m/rad), cz, ez±, shz (rad), svz (N·m).
      rms: RMS residual, N (N·m). r2: coefficient of determination. noise: noise σ estimated from the data.
      max_residual: Largest |residual|. n: samples fitted. accepted: accepted LM steps.
      at_bounds: Names of the ``values`` the fit left at one of its bounds (say E+ = 1; a value whose bounds
        meet is fixed, not named): the data do not fix them.
    """

    bin: Bin
    channel: str
    values: dict[str, float]
    rms: float
    r2: float
    noise: float
    max_residual: float
    n: int
    accepted: int
    at_bounds: tuple[str, ...] = ()

    @property
    def direction(self) -> str:
        """``"lateral"``, ``"longitudinal"`` or ``"aligning"``."""
        return _DIRECTION[self.channel]

    @property
    def names(self) -> tuple[str, ...]:
        """Names of ``values`` in the order μ, C, K, E+, E−, SH, SV."""
        return _NAMES[self.direction]

    def predict(self, slip: np.ndarray, fz: np.ndarray | float | None = None) -> np.ndarray:
        """The fitted curve at slip values (rad or –), N; ``fz`` (N) applies the load scaling (default F̄z)."""
        theta = jnp.asarray([self.values[n] for n in _NAMES[self.direction]])
        theta = theta.at[2].divide(self.bin.fz).at[6].divide(self.bin.fz)
        ratio = 1.0 if fz is None else np.asarray(fz) / self.bin.fz
        return np.asarray(curve(theta, jnp.asarray(slip), ratio, self.bin.fz))


def curve(theta, x, ratio, fz_bin):
    """The load-scaled sin-curve of a bin: Fz ratio · (D·sin[C·atan{B·xs − E(B·xs − atan(B·xs))}] + SV), N."""
    mu, c, k, e_pos, e_neg, sh, sv = (theta[i] for i in range(7))
    d = mu * fz_bin
    b = k * fz_bin / (c * d)
    xs = x + sh
    e = jnp.where(xs >= 0, e_pos, e_neg)
    bx = b * xs
    return ratio * (d * jnp.sin(c * jnp.arctan(bx - e * (bx - jnp.arctan(bx)))) + sv * fz_bin)


def _residual(theta, x, f, ratio, fz_bin, scale, weight):
    return weight * (curve(theta, x, ratio, fz_bin) - f) / scale


@jax.jit
def _fit_all(theta0, lower, upper, x, f, ratio, fz_bin, scale, weight):
    def one(t0, lo, hi, *data):
        return least_squares(_residual, t0, lo, hi, *data, iterations=60)

    return jax.vmap(one)(theta0, lower, upper, x, f, ratio, fz_bin, scale, weight)


def fit_statistics(residual: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """RMS of the residuals (units of the data) and R² = 1 − SSres/SStot (NaN for constant data)."""
    sst = float(np.sum((target - target.mean()) ** 2))
    return float(np.sqrt(np.mean(residual**2))), float(1 - np.sum(residual**2) / sst) if sst > 0 else math.nan


def noise_sigma(f: np.ndarray) -> float:
    """Noise σ of a sampled force from the MAD of its second differences (the signal's curvature is small), N."""
    d2 = np.diff(np.asarray(f, dtype=float), 2)
    if d2.size < 3:
        return float(np.std(f)) or 1.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def start_values(x: np.ndarray, fn: np.ndarray, fz: float, direction: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start values and bounds (θ0, lower, upper) of a bin fit from its data (slip x, load-normalised force fn).

    μ from the largest force, K from the slope of a straight line through the near-zero-slip points, C from how
    far the force falls after its peak (1.3 when the sweep does not pass the peak), E = SH = SV = 0.
    """
    near = np.abs(x) <= _LINEAR_SLIP[direction]
    if near.sum() < 5:
        near = np.argsort(np.abs(x))[: max(5, len(x) // 10)]
    slope = float(np.polyfit(x[near], fn[near], 1)[0])
    sign = 1.0 if slope >= 0 else -1.0
    peak = float(np.percentile(np.abs(fn), 99.5))
    order = np.argsort(x)
    ends = np.abs(np.concatenate([fn[order[:5]], fn[order[-5:]]]))
    fall = float(np.clip(np.mean(ends) / peak, 0.0, 1.0))
    c0 = 2.0 - 2.0 / math.pi * math.asin(fall) if fall < 0.97 else 1.3
    mu0 = peak / fz
    mu_range, c_max, k_range, sh, sv = _BOUNDS[direction]
    k0 = float(np.clip(abs(slope) / fz, 5 * k_range[0], 0.4 * k_range[1]))
    theta0 = np.array([np.clip(mu0, *mu_range), np.clip(c0, 1.0, 2.0), sign * k0, 0.0, 0.0, 0.0, 0.0])
    k_bounds = sorted([sign * k_range[0], sign * k_range[1]])
    lower = np.array([mu_range[0], 0.5, k_bounds[0], -20.0, -20.0, -sh, -sv])
    upper = np.array([mu_range[1], c_max, k_bounds[1], 1.0, 1.0, sh, sv])
    return theta0, lower, upper


def fit_bins(bins: list[Bin], channel: str) -> list[BinFit]:
    """Fit every bin's pure-slip curve: ``channel="fy"`` or ``"mz"`` over α (cornering bins), ``"fx"`` over κ
    (drive/brake bins).

    Returns:
      One `BinFit` per bin, in the order given (empty list for no bins).
    """
    if not bins:
        return []
    direction = _DIRECTION[channel]
    slip_name = _SLIP[direction]
    size = _MAX_POINTS
    stacks = {k: [] for k in ("theta0", "lower", "upper", "x", "f", "ratio", "fz", "scale", "weight")}
    kept, noise = [], []
    for b in bins:
        step = max(1, math.ceil(b.n / _MAX_POINTS))
        x, f, fz = b.data[slip_name][::step], b.data[channel][::step], b.data["fz"][::step]
        ratio = fz / b.fz
        sigma = max(noise_sigma(b.data[channel]), 1e-3 * float(np.max(np.abs(f))), 1e-6)
        t0, lo, hi = start_values(x, f / ratio, b.fz, direction)
        pad = size - len(x)
        for key, value in (
            ("theta0", t0),
            ("lower", lo),
            ("upper", hi),
            ("x", np.pad(x, (0, pad))),
            ("f", np.pad(f, (0, pad))),
            ("ratio", np.pad(ratio, (0, pad), constant_values=1.0)),
            ("fz", b.fz),
            ("scale", 2.0 * sigma),
            ("weight", np.pad(np.ones(len(x)), (0, pad))),
        ):
            stacks[key].append(value)
        kept.append(len(x))
        noise.append(sigma)
    extra = -len(bins) % _PAD_BINS  # padding bins: copies of the last one, results dropped
    arrays = [jnp.asarray(np.stack(stacks[k] + stacks[k][-1:] * extra)) for k in stacks]
    result = _fit_all(*arrays)
    theta = np.asarray(result.x)
    fits = []
    for i, b in enumerate(bins):
        t = theta[i]
        x, f, ratio = (np.asarray(stacks[k][i][: kept[i]]) for k in ("x", "f", "ratio"))
        model = np.asarray(curve(jnp.asarray(t), jnp.asarray(x), jnp.asarray(ratio), b.fz))
        res = model - f
        rms, r2 = fit_statistics(res, f)
        values = dict(zip(_NAMES[direction], (float(v) for v in t)))
        values[_NAMES[direction][2]] *= b.fz  # K in N/rad (lateral), N (longitudinal) or N·m/rad (aligning)
        values[_NAMES[direction][6]] *= b.fz  # SV in N or N·m
        fits.append(
            BinFit(
                bin=b,
                channel=channel,
                values=values,
                rms=rms,
                r2=r2,
                noise=noise[i],
                max_residual=float(np.max(np.abs(res))),
                n=kept[i],
                accepted=int(result.accepted[i]),
                at_bounds=tuple(
                    name
                    for name, v, lo, hi in zip(_NAMES[direction], t, stacks["lower"][i], stacks["upper"][i])
                    if lo < hi
                    and (np.isclose(v, lo, rtol=1e-6, atol=1e-12) or np.isclose(v, hi, rtol=1e-6, atol=1e-12))
                ),
            )
        )
    return fits


def lateral_bins(bins: list[Bin]) -> list[Bin]:
    """The bins to fit for pure lateral force: cornering bins."""
    return [b for b in bins if b.kind == CORNERING]


def longitudinal_bins(bins: list[Bin], max_alpha: float = math.radians(1.0)) -> list[Bin]:
    """The bins to fit for pure longitudinal force: drive/brake bins at |α| ≤ ``max_alpha`` (rad)."""
    return [b for b in bins if b.kind != CORNERING and abs(b.alpha) <= max_alpha]
