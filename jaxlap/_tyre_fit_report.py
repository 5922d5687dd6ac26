"""The report of a TTC tyre fit (`tyre.fit_ttc`): what was found, the per-bin fits, the MF 6.1 stages, car μ."""

from __future__ import annotations

import json
import math
import pathlib

import tyre
from solver import G

from ._tyre_report import format_tyre_report, tyre_report
from .io._cells import output_folder


def fit_summary(fit: tyre.TyreFit) -> dict:
    """JSON-ready summary (SI units): segmentation counts, per-bin fits, MF 6.1 stage statistics, friction."""

    def bin_row(f: tyre.BinFit) -> dict:
        b = f.bin
        return {
            "run": b.run,
            "fz_N": b.fz,
            "gamma_rad": b.gamma,
            "pressure_Pa": b.pressure,
            "speed_mps": b.speed,
            "alpha_set_rad": None if math.isnan(b.alpha) else b.alpha,
            "samples": f.n,
            "sweeps": b.sweeps,
            "rms_N": f.rms,
            "r2": f.r2,
            "noise_N": f.noise,
            "max_residual_N": f.max_residual,
            **f.values,
        }

    return {
        "runs": [
            {
                "run": s.run,
                "kind": s.kind,
                "samples": s.samples,
                "nan_rows_dropped": s.dropped_rows,
                "transition_samples": s.transition_samples,
                "skipped_segments": len(s.skipped),
                "sweeps": len(s.sweeps),
                "bins": len(s.bins),
            }
            for s in fit.segmentations
        ],
        "lateral_bins": [bin_row(f) for f in fit.lateral],
        "longitudinal_bins": [bin_row(f) for f in fit.longitudinal],
        "aligning_bins": [bin_row(f) for f in fit.aligning],
        "mf61_stages": [
            {
                "stage": s.name,
                "samples": s.n,
                "rms": s.rms,
                "r2": s.r2,
                "coefficients": {k: float(v) for k, v in s.coefficients.items()},
                "per_bin": s.per_bin,
            }
            for s in fit.mf.stages
        ],
        "friction": fit.friction(),
        "car_friction": _car_friction(fit.friction()),  # by the car's parameter names (ratings in kg)
    }


# Column labels and display factors (to the usual TTC units) of the per-bin tables, by direction.
_TABLE = {
    "lateral": ("K [N/deg]", math.pi / 180, "SH [deg]", 180 / math.pi, "SV [N]", "RMS [N]"),
    "longitudinal": ("K [N]", 1.0, "SH [-]", 1.0, "SV [N]", "RMS [N]"),
    "aligning": ("K [Nm/deg]", math.pi / 180, "SH [deg]", 180 / math.pi, "SV [Nm]", "RMS [Nm]"),
}


def _bin_table(fits: list[tyre.BinFit]) -> list[str]:
    mu, c, k, ep, en, sh, sv = fits[0].names
    k_unit, k_factor, sh_unit, sh_factor, sv_unit, rms_unit = _TABLE[fits[0].direction]
    mu_label = f"{mu} [m]" if fits[0].direction == "aligning" else mu
    lines = [
        f"  {'Fz [N]':>8}{'gamma [deg]':>12}{'P [kPa]':>8}{'n':>6}{mu_label:>9}{k_unit:>12}{c:>6}{ep:>8}{en:>8}"
        f"{sh_unit:>10}{sv_unit:>9}{rms_unit:>10}{'R2':>9}"
    ]
    for f in fits:
        b, v = f.bin, f.values
        lines.append(
            f"  {b.fz:8.1f}{round(math.degrees(b.gamma), 2) + 0.0:12.2f}{b.pressure / 1e3:8.1f}{f.n:6d}{v[mu]:9.4f}"
            f"{v[k] * k_factor:12.1f}{v[c]:6.3f}{v[ep]:8.3f}{v[en]:8.3f}{v[sh] * sh_factor:10.4f}{v[sv]:9.2f}"
            f"{f.rms:10.3f}{f.r2:9.5f}" + (f"  at bound: {', '.join(f.at_bounds)}" if f.at_bounds else "")
        )
    if any(f.at_bounds for f in fits):
        lines.append("  at bound: the fit left these at a limit of their range; the bin's data do not fix them")
    return lines


def format_fit_report(fit: tyre.TyreFit) -> str:
    """The fit report as text, units on every figure (the per-bin tables use the usual TTC units)."""
    lines = ["TTC tyre fit"]
    for s in fit.segmentations:
        lines += [s.report(), ""]
    for fits, title in (
        (fit.lateral, "Per-bin pure lateral fits Fy0(alpha) (ISO-W: K = cornering stiffness, negative):"),
        (fit.longitudinal, "Per-bin pure longitudinal fits Fx0(kappa) (K = slip stiffness):"),
        (fit.aligning, "Per-bin aligning moment fits Mz0(alpha) (dz = peak Mz / Fz; K = aligning stiffness):"),
    ):
        if fits:
            lines += [title] + _bin_table(fits) + [""]
    lines.append("Magic Formula 6.1 fit (stages in order; earlier stages frozen):")
    if not fit.longitudinal:
        lines.append(
            "  no drive/brake data: the longitudinal and combined-slip coefficients are not fitted (neutral values;"
            " the Fx peak copies the Fy peak's, so mu_x = mu_y)"
        )
    for s in fit.mf.stages:
        stats = ", ".join(f"{o} RMS {s.rms[o]:.2f} R2 {s.r2[o]:.5f}" for o in s.rms)
        lines.append(f"  {s.name:<9}{len(s.coefficients):3d} coefficients, {s.n:5d} samples: {stats}")
    grid = fit.grid
    lines += [
        "",
        f"Coefficient grid: {grid.gamma.shape[0]} inclinations x {grid.fz.shape[0]} loads x "
        f"{grid.pressure.shape[0]} pressures; nodes from per-bin fits: lateral "
        f"{int(fit.grid_from_bins['lateral'].sum())}, longitudinal {int(fit.grid_from_bins['longitudinal'].sum())} "
        f"of {fit.grid_from_bins['lateral'].size} (the rest from the MF 6.1 fit)",
        "",
        format_friction(fit.friction()),
        "",
        format_tyre_report(tyre_report(fit.model)),
    ]
    return "\n".join(lines)


def fitted_friction(fit: tyre.TyreFit) -> dict[str, float]:
    """The car's friction parameters from a TTC fit (`tyre.TyreFit.friction`), by canonical name in the parameter
    table's units (the load ratings in kg, as OpenLAP's rows): ``jaxlap.with_params(car, **fitted_friction(fit))``.

    Without drive/brake data mu_x and its rating and sensitivity are left out (the car keeps its own). The values
    are the rig's: the car's `grip_factor` (workbook row 'Grip Factor Multiplier') takes them to the road.
    """
    return _car_friction(fit.friction())


def _car_friction(mu: dict) -> dict[str, float]:
    """`tyre.friction_parameters` by the car's parameter names and units (rating N -> kg, -0.0 -> 0.0)."""
    out = {}
    for axis in ("x", "y"):
        if mu[f"mu_{axis}"] is not None:
            out[f"mu_{axis}"] = mu[f"mu_{axis}"]
            out[f"mu_{axis}_load_rating"] = mu["load_rating_N"] / G
            out[f"mu_{axis}_sensitivity"] = mu[f"mu_{axis}_sensitivity"] + 0.0
    return out


def format_friction(mu: dict) -> str:
    """The car friction parameters (canonical names in the table's units, as `fitted_friction` gives them)."""
    rating = mu["load_rating_N"]
    car = _car_friction(mu)
    lines = [
        f"Car friction parameters (rated at {rating:.0f} N = {rating / G:.1f} kg per tyre; the rig's values, which the "
        "car's grip_factor takes to the road; jaxlap.fitted_friction(fit) gives them by name):"
    ]
    for axis in ("x", "y"):
        if f"mu_{axis}" not in car:
            lines.append(f"  mu_{axis}: no slip-ratio data (use mu_{axis} = mu_y)")
        else:
            mu_a, rating_a, sensitivity_a = (car[f"mu_{axis}{k}"] for k in ("", "_load_rating", "_sensitivity"))
            lines.append(
                f"  mu_{axis} = {mu_a:.4f}, mu_{axis}_load_rating = {rating_a:.2f} kg, "
                f"mu_{axis}_sensitivity = {sensitivity_a:.3e} 1/N"
            )
    return "\n".join(lines)


def write_fit_report(fit: tyre.TyreFit, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """Write ``fit_report.txt``, ``fit_summary.json`` and the fit plots into ``out_dir`` (created if needed)."""
    from .plots.tyre_fit import plot_fit

    out = output_folder(out_dir)
    text = out / "fit_report.txt"
    text.write_text(format_fit_report(fit) + "\n", encoding="utf-8")
    summary = out / "fit_summary.json"
    summary.write_text(json.dumps(fit_summary(fit), indent=1), encoding="utf-8")
    return [text, summary] + plot_fit(fit, out)
