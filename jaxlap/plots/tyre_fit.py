"""Figures of a TTC tyre fit: data vs fits per bin, coefficient trends with load/camber/pressure, residuals."""

from __future__ import annotations

import math
import pathlib

import jax
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tyre  # noqa: E402

from ..io._cells import output_folder

_POINTS = 301  # samples per curve and per decimated data set


@jax.jit
def _evaluate(model, fz, kappa, alpha, gamma, pressure, speed):
    f = tyre.forces(model, fz, kappa, alpha, gamma, pressure, speed)
    return {"fy0": f.fy0, "fx0": f.fx0, "fx": f.fx, "fy": f.fy, "mz": f.mz}


def _rows(fit: tyre.TyreFit):
    """(kind, bin, per-bin fit or None, is_data_row, slip) rows evaluated in one call: a curve and the data per bin."""
    combined = [b for s in fit.segmentations for b in s.bins if b.kind != "cornering"]
    pure_x = {id(f.bin) for f in fit.longitudinal}
    entries = [("lateral", f.bin, f) for f in fit.lateral] + [("longitudinal", f.bin, f) for f in fit.longitudinal]
    entries += [("combined", b, None) for b in combined if id(b) not in pure_x]
    rows = []
    for kind, b, f in entries:
        slip = b.slip
        idx = np.linspace(0, b.n - 1, _POINTS).round().astype(int)
        rows.append((kind, b, f, False, np.linspace(slip.min(), slip.max(), _POINTS), None))
        rows.append((kind, b, f, True, slip[idx], idx))
    return rows


def _model_curves(fit: tyre.TyreFit, rows) -> dict[str, np.ndarray]:
    cols = {k: [] for k in ("fz", "kappa", "alpha", "gamma", "pressure", "speed")}
    for kind, b, _, is_data, slip, idx in rows:
        lateral = kind == "lateral"
        if is_data:
            d = {k: b.data[k][idx] for k in cols}
            if lateral:
                d["kappa"] = np.zeros(_POINTS)
        else:
            d = {
                "fz": np.full(_POINTS, b.fz),
                "kappa": np.zeros(_POINTS) if lateral else slip,
                "alpha": slip if lateral else np.full(_POINTS, b.alpha),
                "gamma": np.full(_POINTS, b.gamma),
                "pressure": np.full(_POINTS, b.pressure),
                "speed": np.full(_POINTS, b.speed),
            }
        for k in cols:
            cols[k].append(d[k])
    model = fit.model
    plain = type(model)(params=model.params, fittyp=model.fittyp)
    out = _evaluate(plain, *(np.stack(cols[k]) for k in ("fz", "kappa", "alpha", "gamma", "pressure", "speed")))
    return {k: np.asarray(v) for k, v in out.items()}


def _label(b) -> str:
    text = f"Fz {b.fz:.0f} N, IA {round(math.degrees(b.gamma), 1) + 0.0:.1f}°, P {b.pressure / 1e3:.0f} kPa"  # no -0.0
    return text if math.isnan(b.alpha) else text + f", SA {math.degrees(b.alpha):.1f}°"


def _panel_grid(n: int):
    cols = min(5, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes.flat


def plot_fit(fit: tyre.TyreFit, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """Write the fit report figures as PNG files (ISO-W signs, SI units; slip angles in degrees).

    Returns:
      Paths of ``fit_fy.png`` (data, per-bin fit and MF 6.1 fit per cornering bin), ``fit_mz.png``, ``fit_fx.png``
      and ``fit_combined.png`` (where such data exist), ``fit_trends.png`` (per-bin coefficients vs load for each
      inclination and pressure) and ``fit_residuals.png`` (MF 6.1 residuals vs slip).
    """
    out = output_folder(out_dir)
    rows = _rows(fit)
    model = _model_curves(fit, rows)
    aligning = {id(f.bin): f for f in fit.aligning}
    paths = []

    def save(fig, name):
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    panels = [
        ("lateral", "fy", "fy0", "Fy [N]", "fit_fy.png"),
        ("lateral", "mz", "mz", "Mz [N·m]", "fit_mz.png"),
        ("longitudinal", "fx", "fx0", "Fx [N]", "fit_fx.png"),
        ("combined", "fx", "fx", "Fx [N]", "fit_combined.png"),
    ]
    for kind, channel, output, ylabel, name in panels:
        curves = [(i, r) for i, r in enumerate(rows) if r[0] == kind and not r[3]]
        if not curves or channel not in curves[0][1][1].data:
            continue
        fig, axes = _panel_grid(len(curves))
        for ax, (i, (_, b, f, _, slip, _)) in zip(axes, curves):
            x = np.degrees if kind == "lateral" else (lambda s: s)
            data_slip, idx = rows[i + 1][4], rows[i + 1][5]
            ax.plot(x(data_slip), b.data[channel][idx], ".", ms=2, color="0.6", label="data")
            per_bin = aligning.get(id(b)) if channel == "mz" else f
            if per_bin is not None and kind != "combined":
                ax.plot(x(slip), per_bin.predict(slip), "-", lw=1.2, label="per-bin fit")
            ax.plot(x(slip), model[output][i], "--", lw=1.2, label="MF 6.1 fit")
            if kind == "combined":
                ax.plot(x(data_slip), b.data["fy"][idx], ".", ms=2, color="0.8")
                ax.plot(x(slip), model["fy"][i], ":", lw=1.2, label="MF 6.1 Fy")
            ax.set_title(_label(b), fontsize=7)
            ax.set_xlabel("slip angle α [deg]" if kind == "lateral" else "slip ratio κ [-]", fontsize=7)
            ax.set_ylabel(ylabel if kind != "combined" else "Fx, Fy [N]", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=6)
        save(fig, name)

    save(_trends(fit), "fit_trends.png")

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, (kind, channel, output, xlabel) in zip(
        axes, (("lateral", "fy", "fy0", "slip angle α [deg]"), ("longitudinal", "fx", "fx0", "slip ratio κ [-]"))
    ):
        for i, r in enumerate(rows):
            if r[0] == kind and r[3]:
                b, slip, idx = r[1], r[4], r[5]
                x = np.degrees(slip) if kind == "lateral" else slip
                ax.plot(x, model[output][i] - b.data[channel][idx], ".", ms=1.5, label=f"{b.fz:.0f} N")
        ax.set(xlabel=xlabel, ylabel=f"MF 6.1 − data, {channel} [N]", title=f"{kind} residuals")
        ax.grid(True, alpha=0.3)
    save(fig, "fit_residuals.png")
    return paths


def _trends(fit: tyre.TyreFit):
    """Per-bin coefficients against load, one line per (inclination, pressure)."""
    groups = [(fit.lateral, ("muy", "kya", "cy", "ey_pos", "shy", "svy")), (fit.longitudinal, ("mux", "kxk", "cx"))]
    n = sum(len(names) for fits, names in groups if fits)
    fig, axes = _panel_grid(n)
    axes = iter(axes)
    units = {"kya": "N/rad", "kxk": "N", "shy": "rad", "svy": "N"}
    for fits, names in groups:
        if not fits:
            continue
        keys = sorted({(round(math.degrees(f.bin.gamma), 1) + 0.0, round(f.bin.pressure / 1e3)) for f in fits})
        for name in names:
            ax = next(axes)
            for gamma, p in keys:
                sel = [
                    f for f in fits if (round(math.degrees(f.bin.gamma), 1), round(f.bin.pressure / 1e3)) == (gamma, p)
                ]
                sel.sort(key=lambda f: f.bin.fz)
                ax.plot(
                    [f.bin.fz for f in sel], [f.values[name] for f in sel], "o-", ms=3, label=f"IA {gamma}°, {p} kPa"
                )
            ax.set_xlabel("Fz [N]", fontsize=7)
            ax.set_ylabel(f"{name} [{units.get(name, '-')}]", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.grid(True, alpha=0.3)
        ax.legend(fontsize=5)
    return fig
