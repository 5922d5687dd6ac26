"""Sweep figures: lap time as a percentage of the baseline, as lines (1-D) or contour and surface (2-D)."""

import pathlib

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_FIGSIZE = (7.0, 4.5)  # in, fits an A4 text width
_DPI = 200


def _axis_label(result, name: str) -> str:
    unit = result.units[name]
    return f"{name} [{unit}]" if unit else name


def _varied(result) -> list[str]:
    """The axes with more than one value (single-value axes of a grid only fix a parameter)."""
    return [k for k, v in result.axes.items() if len(v) > 1]


def _fixed(result) -> str:
    fixed = [f"{k} = {float(np.ravel(v)[0]):g}" for k, v in result.axes.items() if len(v) == 1]
    return f", {', '.join(fixed)}" if fixed else ""


def _line(result, path: pathlib.Path) -> None:
    (name,) = _varied(result) if result.grid else list(result.axes)[:1]
    x = result.axes[name]
    ok, percent = result.ok.reshape(-1), result.percent_of_baseline.reshape(-1)
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    ax.plot(x, np.where(ok, percent, np.nan), color="k", linewidth=1.8, label="lap")
    if result.sector_times is not None:
        sectors = 100.0 * result.sector_times.reshape(len(x), -1) / result.baseline_sector_times
        for j in range(sectors.shape[-1]):
            ax.plot(x, np.where(ok, sectors[:, j], np.nan), linewidth=1.0, label=f"sector {j + 1}")
    base = result.baseline[name]
    if base is not None:
        ax.axvline(base, color="tab:red", linestyle=":", linewidth=1.0)
        ax.plot([base], [100.0], "o", color="tab:red", label="baseline")
    ax.set_xlabel(_axis_label(result, name))
    ax.set_ylabel("time [% of baseline]")
    ax.set_title(f"Sweep of {name}{_fixed(result)} (baseline lap {result.baseline_lap_time:.3f} s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _grid_2d(result):
    nx, ny = _varied(result)
    x, y = np.meshgrid(result.axes[nx], result.axes[ny], indexing="ij")
    z = np.where(result.ok, result.percent_of_baseline, np.nan).reshape(x.shape)
    return nx, ny, x, y, z


def _mark_baseline(ax, result, nx: str, ny: str, *z: float) -> None:
    """A red cross at the baseline (at height `z` on a surface)."""
    bx, by = result.baseline[nx], result.baseline[ny]
    if bx is not None and by is not None:
        ax.plot([bx], [by], *[[v] for v in z], "x", color="tab:red", markersize=9, label="baseline")
        ax.legend(fontsize=8)


def _contour(result, path: pathlib.Path) -> None:
    nx, ny, x, y, z = _grid_2d(result)
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    filled = ax.contourf(x, y, z, levels=20, cmap="viridis_r")
    lines = ax.contour(x, y, z, levels=10, colors="k", linewidths=0.5)
    ax.clabel(lines, fontsize=7, fmt="%.2f")
    fig.colorbar(filled, ax=ax, label="lap time [% of baseline]")
    _mark_baseline(ax, result, nx, ny)
    ax.set_xlabel(_axis_label(result, nx))
    ax.set_ylabel(_axis_label(result, ny))
    ax.set_title(f"Lap time, % of baseline ({result.baseline_lap_time:.3f} s){_fixed(result)}")
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _surface(result, path: pathlib.Path) -> None:
    nx, ny, x, y, z = _grid_2d(result)
    fig = plt.figure(figsize=_FIGSIZE, constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(x, y, z, cmap="viridis_r", linewidth=0, antialiased=True)
    _mark_baseline(ax, result, nx, ny, 100.0)
    ax.set_xlabel(_axis_label(result, nx))
    ax.set_ylabel(_axis_label(result, ny))
    ax.set_zlabel("lap time [% of baseline]")
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def plot_sweep(result, out_dir) -> list[pathlib.Path]:
    """Write a sweep's figures: sweep_line.png for one varied axis (with the sectors when swept), sweep_contour.png
    and sweep_surface.png for two (single-value axes of a grid only fix a parameter); none for more varied axes or
    a zipped sweep of several axes."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    varied = len(_varied(result)) if result.grid else len(result.axes)
    if varied == 1:
        figures = {"sweep_line.png": _line}
    elif varied == 2 and result.grid:
        figures = {"sweep_contour.png": _contour, "sweep_surface.png": _surface}
    else:
        figures = {}
    for name, draw in figures.items():
        draw(result, out / name)
    return [out / name for name in figures]
