"""Sweep figures of each output: the lap time as a percentage of the baseline, the yaw moment diagram outputs in
their units; as lines (1-D) or contour and surface (2-D)."""

import pathlib
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io._cells import output_folder

_FIGSIZE = (7.0, 4.5)  # in, fits an A4 text width
_DPI = 200


class _Quantity(NamedTuple):
    """What a figure shows: values per case (NaN where failed), label, baseline value, title, colour map, file
    name prefix, and whether it is the lap time (in % of the baseline, with the sector times beside it)."""

    values: np.ndarray
    label: str
    baseline: float
    title: str
    cmap: str
    prefix: str
    lap: bool = False


def _quantity(result, name: str) -> _Quantity:
    if name == "lap_time":
        values = np.where(result.ok, result.percent_of_baseline, np.nan)
        title = f"Lap time, % of baseline ({result.baseline_lap_time:.3f} s)"
        return _Quantity(values, "lap time [% of baseline]", 100.0, title, "viridis_r", "sweep", lap=True)
    unit, base = result.output_units[name], result.baseline_outputs[name]
    values = np.where(np.isfinite(result.outputs[name]), result.outputs[name], np.nan)
    title = f"{name} (baseline {base:.4g}{'' if unit == '-' else ' ' + unit})"
    return _Quantity(values, f"{name} [{unit}]", base, title, "viridis", f"sweep_{name}")


def _axis_label(result, name: str) -> str:
    unit = result.units[name]
    return f"{name} [{unit}]" if unit else name


def _varied(result) -> list[str]:
    """The axes with more than one value (single-value axes of a grid only fix a parameter)."""
    return [k for k, v in result.axes.items() if len(v) > 1]


def _fixed(result) -> str:
    fixed = [f"{k} = {float(np.ravel(v)[0]):g}" for k, v in result.axes.items() if len(v) == 1]
    return f", {', '.join(fixed)}" if fixed else ""


def _off_slice(result) -> str:
    """'' where the baseline car lies on the plotted slice, else why not: a single-value axis of the grid fixes a
    value other than the car's own (e.g. 'final_drive = 3, the car's 1')."""
    off = [
        f"{k} = {float(np.ravel(v)[0]):g}, the car's {result.baseline[k]:g}"
        for k, v in result.axes.items()
        if len(v) == 1 and result.baseline[k] is not None and not np.isclose(float(np.ravel(v)[0]), result.baseline[k])
    ]
    return "; ".join(off)


def _line(result, q: _Quantity, path: pathlib.Path) -> None:
    (name,) = _varied(result) if result.grid else list(result.axes)[:1]
    x = np.asarray(result.axes[name])
    vector = x.ndim > 1  # a vector parameter: one case per row, plotted against the case number
    if vector:
        x = np.arange(1, len(x) + 1)
    order = np.argsort(x, kind="stable")  # values given in any order are drawn left to right
    x = x[order]
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    ax.plot(x, q.values.reshape(-1)[order], ".-", color="k", linewidth=1.8, label=q.label.split(" [")[0])
    if q.lap and result.sector_times is not None:
        sectors = 100.0 * result.sector_times.reshape(len(x), -1)[order] / result.baseline_sector_times
        ok = result.ok.reshape(-1)[order]
        for j in range(sectors.shape[-1]):
            ax.plot(x, np.where(ok, sectors[:, j], np.nan), linewidth=1.0, label=f"sector {j + 1}")
    if np.isnan(q.values).any():
        _note(ax, "gaps: cases that failed", top=True)
    base, off = result.baseline[name], _off_slice(result)
    if off:
        _note(ax, f"baseline not on this slice ({off})")
    elif _within(result, name, base):
        ax.axvline(base, color="tab:red", linestyle=":", linewidth=1.0)
        ax.plot([base], [q.baseline], "o", color="tab:red", label="baseline")
    elif base is not None:
        _note_outside(ax, f"{name} = {base:.4g}")
    ax.set_xlabel(f"case (row of the {name} axis)" if vector else _axis_label(result, name))
    ax.set_ylabel("time [% of baseline]" if q.lap else q.label)
    ax.ticklabel_format(axis="y", useOffset=False)  # 99.99 ... 100.04 %, not -0.01 ... 0.04 with a "+1e2"
    ax.set_title(f"Sweep of {name}{_fixed(result)}: {q.title}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _grid_2d(result, q: _Quantity):
    """The two varied axes' names, and the case grid (x, y, values) with each axis in increasing order."""
    nx, ny = _varied(result)
    ax, ay = (np.asarray(result.axes[n], float) for n in (nx, ny))
    ix, iy = np.argsort(ax, kind="stable"), np.argsort(ay, kind="stable")
    x, y = np.meshgrid(ax[ix], ay[iy], indexing="ij")
    return nx, ny, x, y, q.values.reshape(x.shape)[np.ix_(ix, iy)]


def _has_a_cell(z: np.ndarray) -> bool:
    """True where some 2 x 2 block of neighbouring cases all completed: what a contour needs to draw anything."""
    done = np.isfinite(z)
    return bool(np.any(done[:-1, :-1] & done[1:, :-1] & done[:-1, 1:] & done[1:, 1:]))


def _within(result, name: str, value) -> bool:
    """True where the baseline `value` of axis `name` is known and inside the axis's range (a mark outside
    would stretch the plot's axes over empty space)."""
    values = np.asarray(result.axes[name], float)
    return value is not None and np.nanmin(values) <= value <= np.nanmax(values)


def _note(ax, text: str, top: bool = False) -> None:
    """A note in the lower (or upper) left corner, inside the axes: instead of a baseline mark, or on failed
    cases."""
    ax.text(0.01, 0.98 if top else 0.02, text, transform=ax.transAxes, fontsize=7, color="tab:red",
            va="top" if top else "bottom", bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})  # fmt: skip


def _note_outside(ax, where: str) -> None:
    """The baseline lies outside the swept range."""
    _note(ax, f"baseline ({where}) outside the swept range")


def _mark_baseline(ax, result, nx: str, ny: str, *z: float) -> None:
    """A red cross at the baseline (at height `z` on a surface), or a note where it is outside the grid or off
    the plotted slice."""
    bx, by = result.baseline[nx], result.baseline[ny]
    off = _off_slice(result)
    if off:
        if not z:  # a 3-D axes has no corner text at (0, 0)
            _note(ax, f"baseline not on this slice ({off})")
    elif _within(result, nx, bx) and _within(result, ny, by):
        ax.plot([bx], [by], *[[v] for v in z], "x", color="tab:red", markersize=9, label="baseline")
        ax.legend(fontsize=8)
    elif bx is not None and by is not None and not z:  # a 3-D axes has no corner text at (0, 0)
        _note_outside(ax, f"{nx} = {bx:.4g}, {ny} = {by:.4g}")


def _contour(result, q: _Quantity, path: pathlib.Path) -> None:
    nx, ny, x, y, z = _grid_2d(result, q)
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    if _has_a_cell(z):
        filled = ax.contourf(x, y, z, levels=20, cmap=q.cmap)
        lines = ax.contour(x, y, z, levels=10, colors="k", linewidths=0.5)
        ax.clabel(lines, fontsize=7, fmt="%.4g")
        failed = " (blank: cases that failed)" if np.isnan(z).any() else ""
    else:  # too few neighbouring cases completed for a contour: one marker per case
        filled = ax.scatter(x[np.isfinite(z)], y[np.isfinite(z)], c=z[np.isfinite(z)], cmap=q.cmap, s=40)
        ax.scatter(x[~np.isfinite(z)], y[~np.isfinite(z)], marker="x", color="0.6", s=30, label="failed")
        failed = " (one marker per case; x: failed)"
    fig.colorbar(filled, ax=ax, label=q.label)
    _mark_baseline(ax, result, nx, ny)
    ax.set_xlabel(_axis_label(result, nx))
    ax.set_ylabel(_axis_label(result, ny))
    ax.set_title(f"{q.title}{_fixed(result)}{failed}", fontsize=9)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _surface(result, q: _Quantity, path: pathlib.Path) -> None:
    nx, ny, x, y, z = _grid_2d(result, q)
    fig = plt.figure(figsize=_FIGSIZE, constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(x, y, z, cmap=q.cmap, linewidth=0, antialiased=True)
    _mark_baseline(ax, result, nx, ny, q.baseline)
    ax.set_xlabel(_axis_label(result, nx))
    ax.set_ylabel(_axis_label(result, ny))
    ax.set_zlabel(q.label)
    ax.set_title(f"{q.title}{_fixed(result)}", fontsize=9)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def plot_sweep(result, out_dir) -> list[pathlib.Path]:
    """Write a sweep's figures for each output (lap time: sweep_<kind>.png; another output: sweep_<output>_<kind>
    .png): a line for one varied axis (the lap time with the sectors when swept), contour and surface for two
    (single-value axes of a grid only fix a parameter); none for more varied axes or a zipped sweep of several
    axes."""
    out = output_folder(out_dir)
    varied = len(_varied(result)) if result.grid else len(result.axes)
    if varied == 1:
        figures = {"line": _line}
    elif varied == 2 and result.grid:
        figures = {"contour": _contour, "surface": _surface}
    else:
        figures = {}
    paths = []
    for name in result.outputs:
        q = _quantity(result, name)
        for kind, draw in figures.items():
            paths.append(out / f"{q.prefix}_{kind}.png")
            draw(result, q, paths[-1])
    return paths
