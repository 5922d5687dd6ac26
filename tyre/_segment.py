"""Segmentation of TTC runs: run kind from the data, set-point levels, sweeps, and bins of equal set points.

A cornering run holds slip-angle sweeps at fixed normal load, inclination, pressure and speed; a drive/brake run
holds slip-ratio sweeps at fixed slip angle as well. Set-point levels are the histogram peaks of each (smoothed)
set-point channel; samples that are at no level (load or camber changes, pressure adjustments) are transitions
and are skipped, as are segments too short or with too little slip to be a sweep.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from ._ttc import TTCRun

CORNERING, DRIVE_BRAKE = "cornering", "drive/brake"
_FIT_CHANNELS = ("alpha", "kappa", "gamma", "fz", "pressure", "speed", "fx", "fy", "mz", "loaded_radius")


class SegmentOptions(NamedTuple):
    """Tolerances of the segmentation (SI units).

    Attributes:
      fz_tol: Half width of a normal-load level, N (TTC loads are 222 N or more apart).
      gamma_tol: Half width of an inclination level, rad.
      pressure_tol: Half width of a pressure level, Pa.
      speed_tol: Half width of a speed level, m/s.
      alpha_tol: Half width of a slip-angle level in drive/brake runs, rad.
      smooth_s: Moving-median window applied to the set-point channels before levelling, s.
      min_duration_s: Shortest segment kept as a sweep, s.
      min_alpha_span: Smallest slip-angle range of a cornering sweep, rad.
      min_kappa_span: Smallest slip-ratio range of a drive/brake sweep.
      min_speed: Segments slower than this (static or spring-rate tests) are skipped, m/s.
      skip_before_s: Samples with ET below this are warm-up and skipped (None: keep all), s.
      min_tread_temperature: Samples with a centre tread temperature below this are cold and skipped (None: keep),
        °C.
    """

    fz_tol: float = 80.0
    gamma_tol: float = math.radians(0.6)
    pressure_tol: float = 5e3
    speed_tol: float = 1.0
    alpha_tol: float = math.radians(0.6)
    smooth_s: float = 0.25
    min_duration_s: float = 1.0
    min_alpha_span: float = math.radians(4.0)
    min_kappa_span: float = 0.05
    min_speed: float = 1.0
    skip_before_s: float | None = None
    min_tread_temperature: float | None = None


# The default half widths of the set-point levels by channel (also used to group bins into grid axes).
TOLERANCE = {
    "fz": SegmentOptions().fz_tol,
    "gamma": SegmentOptions().gamma_tol,
    "pressure": SegmentOptions().pressure_tol,
    "speed": SegmentOptions().speed_tol,
    "alpha": SegmentOptions().alpha_tol,
}


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A contiguous segment of one run at constant set points (sample indices ``start:stop`` of the run)."""

    start: int
    stop: int
    key: tuple[int, ...]


@dataclasses.dataclass(frozen=True)
class Bin:
    """All samples of one run at one set point (one or more sweeps).

    Attributes:
      kind: ``"cornering"`` or ``"drive/brake"``.
      run: Name of the run file.
      fz: Mean normal load, N. gamma: mean inclination, rad. pressure: mean pressure, Pa. speed: mean speed, m/s.
      alpha: Mean slip angle (drive/brake set point), rad; NaN for cornering bins.
      sweeps: Number of sweeps in the bin.
      data: Channels of the bin's samples (SI, ISO-W): ``alpha, kappa, gamma, fz, pressure, speed, fx, fy, mz``
        (``mz`` only when the run has MZ), ``loaded_radius`` (m, when recorded) and ``time``.
    """

    kind: str
    run: str
    fz: float
    gamma: float
    pressure: float
    speed: float
    alpha: float
    sweeps: int
    data: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.data["fz"])

    @property
    def slip(self) -> np.ndarray:
        """The swept slip: α (rad) for cornering bins, κ for drive/brake bins."""
        return self.data["alpha" if self.kind == CORNERING else "kappa"]


@dataclasses.dataclass(frozen=True)
class Segmentation:
    """What was found in one run.

    Attributes:
      run: File name. kind: ``"cornering"`` or ``"drive/brake"``. samples: rows read. dropped_rows: NaN rows dropped
        by the reader. transition_samples: samples at no set-point level. skipped: (start, stop, reason) of the
        segments that are not sweeps (short, slow, too little slip, warm-up). sweeps: the kept sweeps.
        bins: the kept samples grouped by set point.
    """

    run: str
    kind: str
    samples: int
    dropped_rows: int
    transition_samples: int
    skipped: list[tuple[int, int, str]]
    sweeps: list[Sweep]
    bins: list[Bin]

    def report(self) -> str:
        """A plain-text summary: counts, skipped segments and one line per bin (SI and the usual TTC units)."""
        lines = [
            f"{self.run}: {self.kind} run, {self.samples} samples ({self.dropped_rows} NaN rows dropped), "
            f"{self.transition_samples} transition samples skipped, {len(self.skipped)} segments skipped, "
            f"{len(self.sweeps)} sweeps in {len(self.bins)} bins",
        ]
        reasons: dict[str, int] = {}
        for _, _, reason in self.skipped:
            reasons[reason] = reasons.get(reason, 0) + 1
        lines += [f"  skipped: {n} x {reason}" for reason, n in reasons.items()]
        slip = "alpha [deg]" if self.kind == CORNERING else "kappa [-]"
        lines.append("  (ISO-W axes, as the fits: alpha = -SA and kappa = SL of the TTC channels, gamma = IA)")
        lines.append(f"  bin    Fz [N] gamma [deg]  P [kPa]  V [km/h]  alpha set [deg]  samples  sweeps  {slip} range")
        for i, b in enumerate(self.bins):
            s = np.degrees(b.slip) if self.kind == CORNERING else b.slip
            set_alpha = "-" if math.isnan(b.alpha) else f"{math.degrees(b.alpha) + 0.0:.2f}"
            lines.append(
                f"  {i:3d} {b.fz:9.1f} {round(math.degrees(b.gamma), 2) + 0.0:11.2f} {b.pressure / 1e3:8.2f} "
                f"{b.speed * 3.6:9.2f} {set_alpha:>16} {b.n:8d} {b.sweeps:7d}  {s.min():.3g} .. {s.max():.3g}"
            )
        return "\n".join(lines)


def run_kind(run: TTCRun, options: SegmentOptions = SegmentOptions()) -> str:
    """``"drive/brake"`` when the slip ratio is swept, ``"cornering"`` when only the slip angle is.

    Raises:
      ValueError: when neither slip is swept (e.g. a transient or spring-rate run).
    """
    kappa_span = np.subtract(*np.percentile(run["kappa"], [99, 1]))
    alpha_span = np.subtract(*np.percentile(run["alpha"], [99, 1]))
    if kappa_span >= options.min_kappa_span:
        return DRIVE_BRAKE
    if alpha_span >= options.min_alpha_span:
        return CORNERING
    raise ValueError(
        f"{run.path}: neither the slip angle (range {math.degrees(alpha_span):.2f} deg) nor the slip ratio "
        f"(range {kappa_span:.3f}) is swept; not a cornering or drive/brake run"
    )


def moving_median(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving median over ``window`` samples (odd; edges use the nearest full window)."""
    window = max(1, int(window) | 1)
    if window == 1 or len(x) < window:
        return np.asarray(x, dtype=float)
    view = np.lib.stride_tricks.sliding_window_view(x, window)
    med = np.median(view, axis=1)
    half = window // 2
    return np.concatenate([np.full(half, med[0]), med, np.full(half, med[-1])])


def levels(x: np.ndarray, tol: float, min_count: int) -> np.ndarray:
    """Set-point levels of a channel: histogram peaks with at least ``min_count`` samples, 2·tol apart or more.

    Returns:
      The levels (medians of the samples within ±tol of each peak), increasing.
    """
    x = np.asarray(x, dtype=float)
    width = tol / 2
    edges = np.arange(x.min() - width, x.max() + 2 * width, width)
    counts = np.histogram(x, edges)[0].astype(float)
    centres = 0.5 * (edges[:-1] + edges[1:])
    found = []
    while counts.size and counts.max() >= min_count:
        centre = centres[np.argmax(counts)]
        found.append(float(np.median(x[np.abs(x - centre) <= tol])))
        counts[np.abs(centres - found[-1]) < 2 * tol] = 0
    return np.sort(np.asarray(found))


def assign(x: np.ndarray, lv: np.ndarray, tol: float) -> np.ndarray:
    """Index of the nearest level within ±tol for each sample, −1 where there is none."""
    if lv.size == 0:
        return np.full(len(x), -1)
    d = np.abs(x[:, None] - lv[None, :])
    idx = np.argmin(d, axis=1)
    return np.where(d[np.arange(len(x)), idx] <= tol, idx, -1)


def _runs(key: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the maximal runs of equal rows of ``key`` (samples, channels)."""
    change = np.flatnonzero(np.any(key[1:] != key[:-1], axis=1)) + 1
    bounds = np.concatenate([[0], change, [len(key)]])
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))


def segment(run: TTCRun, options: SegmentOptions = SegmentOptions(), kind: str | None = None) -> Segmentation:
    """Split a run into sweeps at constant set points and group them into bins.

    Args:
      run: The run (`read_ttc`).
      options: Tolerances; see `SegmentOptions`.
      kind: Force ``"cornering"`` or ``"drive/brake"`` (default: found from the data by `run_kind`).

    Returns:
      The `Segmentation` (its ``report()`` prints what was found).
    """
    kind = run_kind(run, options) if kind is None else kind
    t = run["time"]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    dt = dt if dt > 0 else 0.01
    window = int(round(options.smooth_s / dt))
    min_samples = max(2, int(round(options.min_duration_s / dt)))
    setpoints = {
        "fz": options.fz_tol,
        "gamma": options.gamma_tol,
        "pressure": options.pressure_tol,
        "speed": options.speed_tol,
    }
    if kind == DRIVE_BRAKE:
        setpoints["alpha"] = options.alpha_tol
    smooth = {name: moving_median(run[name], window) for name in setpoints}
    key = np.column_stack([assign(smooth[n], levels(smooth[n], tol, min_samples), tol) for n, tol in setpoints.items()])
    at_level = np.all(key >= 0, axis=1)
    excluded = np.zeros(len(run), dtype=bool)
    if options.skip_before_s is not None:
        excluded |= t < options.skip_before_s
    if options.min_tread_temperature is not None and "tread_temperature_centre" in run.channels:
        excluded |= run["tread_temperature_centre"] < options.min_tread_temperature
    sweeps, skipped = [], []
    slip_name, min_span = ("alpha", options.min_alpha_span) if kind == CORNERING else ("kappa", options.min_kappa_span)
    for start, stop in _runs(np.where(at_level[:, None], key, -1)):
        if not at_level[start]:
            continue
        reason = None
        if excluded[start:stop].mean() > 0.5:
            reason = "warm-up (before skip_before_s or cold tread)"
        elif stop - start < min_samples:
            reason = f"shorter than {options.min_duration_s:g} s"
        elif np.median(smooth["speed"][start:stop]) < options.min_speed:
            reason = f"slower than {options.min_speed:g} m/s"
        elif np.ptp(run[slip_name][start:stop]) < min_span:
            reason = f"{slip_name} range below {min_span:g}"
        if reason:
            skipped.append((start, stop, reason))
        else:
            sweeps.append(Sweep(start, stop, tuple(int(k) for k in key[start])))
    bins = []
    for k in sorted({s.key for s in sweeps}, key=lambda k: tuple(k[i] for i in _BIN_ORDER if i < len(k))):
        members = [s for s in sweeps if s.key == k]
        idx = np.concatenate([np.arange(s.start, s.stop) for s in members])
        data = {n: run[n][idx] for n in _FIT_CHANNELS + ("time",) if n in run.channels}
        means = {n: float(np.mean(smooth[n][idx])) for n in setpoints}
        bins.append(
            Bin(
                kind=kind,
                run=run.name,
                fz=means["fz"],
                gamma=means["gamma"],
                pressure=means["pressure"],
                speed=means["speed"],
                alpha=means.get("alpha", math.nan),
                sweeps=len(members),
                data=data,
            )
        )
    return Segmentation(
        run=run.name,
        kind=kind,
        samples=len(run),
        dropped_rows=run.dropped_rows,
        transition_samples=int((~at_level).sum()),
        skipped=skipped,
        sweeps=sweeps,
        bins=bins,
    )


# Bins are listed by pressure, inclination, slip angle (drive/brake), speed, then load (key order: fz, gamma,
# pressure, speed, alpha).
_BIN_ORDER = (2, 1, 4, 3, 0)
