"""TTC data to tyre models, end to end: read runs, segment, per-bin fits, coefficient grid, full MF 6.1 fit.

`fit_ttc` is the pipeline behind ``jaxlap tyre fit``. It gives the per-bin pure-slip fits as a
`tyre.CoefficientGrid` over (inclination, load, pressure), the full MF 6.1 model (save it with `tyre.save_tir`), the
friction coefficients μx and μy with their load sensitivity (car parameters), and the fit statistics.
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ._bin_fit import BinFit, fit_bins, lateral_bins, longitudinal_bins
from ._grid import LATERAL, LONGITUDINAL, CoefficientGrid, grid_from_model
from ._magic_formula import MagicFormula
from ._mf_fit import GlobalFit, fit_mf61
from ._segment import CORNERING, TOLERANCE, Bin, Segmentation, SegmentOptions, assign, levels, segment
from ._ttc import TTCRun, read_ttc

_tabulate = jax.jit(grid_from_model)
_AXIS_TOL = {k: TOLERANCE[k] for k in ("gamma", "fz", "pressure")}
#: The least R2 of a fit's lateral force (Fy0 stage) that makes it a tyre model; real TTC fits reach 0.95-0.99.
MIN_R2 = 0.5


@dataclasses.dataclass(frozen=True)
class TyreFit:
    """Everything `fit_ttc` found and fitted.

    Attributes:
      segmentations: One per run (what was found: bins, sweeps, skipped segments).
      lateral: Per-bin Fy0 fits (cornering bins). longitudinal: per-bin Fx0 fits (drive/brake bins at α ≈ 0).
      aligning: Per-bin Mz0 fits (cornering bins with MZ; reported, not part of the grid).
      mf: The full MF 6.1 fit (`GlobalFit`: model and stage statistics).
      grid: Coefficient grid over the tested (γ, Fz, p) of the cornering bins.
      grid_from_bins: Per grid quantity set (``"lateral"``, ``"longitudinal"``), a boolean array (γ, Fz, p): True
        where the node holds a per-bin fit, False where it was filled from the MF 6.1 fit (no bin at that node).
    """

    segmentations: list[Segmentation]
    lateral: list[BinFit]
    longitudinal: list[BinFit]
    aligning: list[BinFit]
    mf: GlobalFit
    grid: CoefficientGrid
    grid_from_bins: dict[str, np.ndarray]

    @property
    def model(self) -> MagicFormula:
        """The fitted MF 6.1 tyre."""
        return self.mf.model

    def problem(self) -> str | None:
        """Why the fit is no tyre model, or None: its MF 6.1 lateral force explains less than `MIN_R2` of the data's
        (loads in kN labelled N, swapped channels: the reader's warnings say which)."""
        r2 = next(stage.r2["fy0"] for stage in self.mf.stages if "fy0" in stage.r2)
        if r2 >= MIN_R2:
            return None
        return (
            f"the fitted tyre explains little of the measured lateral force (R2 {r2:.3f}, below {MIN_R2:g}): not a "
            "tyre model; check the runs' units and channels (the warnings above)"
        )

    def friction(self) -> dict[str, float | None]:
        """Car friction parameters from the MF 6.1 fit at γ = 0 and NOMPRES (see `friction_parameters`)."""
        return friction_parameters(self.model, bool(self.longitudinal))


def friction_parameters(model: MagicFormula, has_longitudinal: bool = True) -> dict[str, float | None]:
    """μx and μy of a fitted MF 6.1 tyre as the point-mass car uses them: μ(Fz) = μ − sensitivity·(Fz − rating).

    At γ = 0 and NOMPRES the peak friction of 4.E13/4.E23 is exactly linear in load, μ = (PD1 + PD2·dfz)·λμ, so
    μ at the rating load Fz0' = FNOMIN·LFZO is PD1·λμ and the sensitivity is −PD2·λμ/Fz0'.

    Args:
      model: The fitted tyre. has_longitudinal: False when no slip-ratio data was fitted (μx entries are None).

    Returns:
      ``load_rating_N`` (N), ``mu_x``, ``mu_y`` (–), ``mu_x_sensitivity``, ``mu_y_sensitivity`` (1/N, positive
      when μ falls with load).
    """
    fz0 = float(model["FNOMIN"]) * float(model["LFZO"])
    out: dict[str, float | None] = {"load_rating_N": fz0}
    for axis in ("x", "y"):
        lam = float(model[f"LMU{axis.upper()}"])
        known = axis == "y" or has_longitudinal
        out[f"mu_{axis}"] = float(model[f"PD{axis.upper()}1"]) * lam if known else None
        out[f"mu_{axis}_sensitivity"] = -float(model[f"PD{axis.upper()}2"]) * lam / fz0 if known else None
    return out


def build_grid(lateral: list[BinFit], longitudinal: list[BinFit], model: MagicFormula):
    """The coefficient grid over the cornering bins' (γ, Fz, p) levels: per-bin fits at their nodes, the MF 6.1 fit
    at the rest (and for the longitudinal quantities where no drive/brake bin is at a node).

    Returns:
      (grid, grid_from_bins) as in `TyreFit`.
    """
    axes = {k: levels(np.array([getattr(f.bin, k) for f in lateral]), tol, 1) for k, tol in _AXIS_TOL.items()}
    base = _tabulate(
        dataclasses.replace(model, source=None, name=""),
        jnp.asarray(axes["gamma"]),
        jnp.asarray(axes["fz"]),
        jnp.asarray(axes["pressure"]),
    )
    values = {k: np.array(v) for k, v in base.values.items()}
    shape = tuple(len(axes[k]) for k in ("gamma", "fz", "pressure"))
    sources = {}
    for name, fits, keys in (("lateral", lateral, LATERAL), ("longitudinal", longitudinal, LONGITUDINAL)):
        sums = {k: np.zeros(shape) for k in keys}
        count = np.zeros(shape)
        for f in fits:
            node = tuple(int(assign(np.array([getattr(f.bin, k)]), axes[k], _AXIS_TOL[k])[0]) for k in axes)
            if min(node) < 0:
                continue  # e.g. a drive/brake load that is not a cornering load
            count[node] += 1
            for k in keys:
                sums[k][node] += f.values[k]
        have = count > 0
        for k in keys:
            values[k][have] = sums[k][have] / count[have]  # repeated set points (e.g. a 12 psi re-run) averaged
        sources[name] = have
    grid = CoefficientGrid(
        gamma=base.gamma, fz=base.fz, pressure=base.pressure, values={k: np.asarray(v) for k, v in values.items()}
    )
    return grid, sources


def _warn_of_repeated_runs(runs: list[TTCRun]) -> None:
    """Warn where two runs share a file name (less its suffix) and a sample count: one run given twice, as .dat and
    .mat, whose every bin then counts twice in the fit."""
    seen: dict[tuple[str, int], str] = {}
    for run in runs:
        key = (pathlib.Path(run.path).stem, len(run))
        if key in seen:
            warnings.warn(
                f"{seen[key]} and {run.name} look like one run given twice ({key[1]} samples each): its bins are "
                "fitted twice, with double weight",
                stacklevel=3,
            )
        seen.setdefault(key, run.name)


def fit_ttc(runs: list[str | pathlib.Path | TTCRun], options: SegmentOptions = SegmentOptions()) -> TyreFit:
    """Fit tyre models to TTC runs (cornering and/or drive/brake; the kind of each run is found from its data).

    Args:
      runs: Files (.dat/.mat) or runs already read.
      options: Segmentation tolerances.

    Returns:
      The `TyreFit`.

    Raises:
      ValueError: for unreadable runs, or when no cornering bins are found (the MF fit needs lateral data).
    """
    read = [r if isinstance(r, TTCRun) else read_ttc(r) for r in runs]
    _warn_of_repeated_runs(read)
    segs = [segment(r, options) for r in read]
    bins: list[Bin] = [b for s in segs for b in s.bins]
    cornering = lateral_bins(bins)
    if not cornering:
        names = ", ".join(s.run for s in segs)
        skipped = [
            f"{what} {value:g} {unit}"
            for what, value, unit in (
                ("before ET", options.skip_before_s, "s"),
                ("with the centre tread colder than", options.min_tread_temperature, "degC"),
            )
            if value is not None
        ]
        hint = f" (after skipping the samples {' and '.join(skipped)}: too strict?)" if skipped else ""
        raise ValueError(f"no cornering sweeps found in {names}{hint}; the tyre fit needs at least one cornering run")
    pure_x = longitudinal_bins(bins)
    pure_ids = {id(b) for b in pure_x}
    combined = [b for b in bins if b.kind != CORNERING and id(b) not in pure_ids]
    lateral = fit_bins(cornering, "fy")
    longitudinal = fit_bins(pure_x, "fx")
    aligning = fit_bins([b for b in cornering if "mz" in b.data], "mz")
    mf = fit_mf61(lateral, longitudinal, cornering, combined)
    grid, sources = build_grid(lateral, longitudinal, mf.model)
    fit = TyreFit(segs, lateral, longitudinal, aligning, mf, grid, sources)
    problem = fit.problem()
    if problem:
        warnings.warn(problem, stacklevel=2)
    return fit
