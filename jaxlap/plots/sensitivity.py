"""Sensitivity and optimisation figures: what is worth most lap time, per sector, and optimiser convergence."""

import pathlib

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

_FIGSIZE = (7.0, 4.5)  # in, fits an A4 text width
_DPI = 200
_TOP = 12  # parameters in the ranked charts


def _label(sens, name: str) -> str:
    step = np.ravel(sens.typical_step[name])[0]
    unit = sens.units[name]
    each = " each, all at once" if np.size(sens.typical_step[name]) > 1 else ""
    return f"{name} (+{step:g} {unit}{each})"


def plot_ranked(sens, path) -> pathlib.Path:
    """Horizontal bars: the lap-time change (ms) for a typical step of each parameter, the largest first."""
    ranked = sens.ranked()
    names = ranked[:_TOP][::-1]
    effect = np.array([sens.total_effect(n) for n in names]) * 1e3
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    ax.barh(range(len(names)), effect, color=np.where(effect < 0, "tab:green", "tab:red"))
    ax.set_yticks(range(len(names)), [_label(sens, n) for n in names], fontsize=8)
    ax.axvline(0.0, color="k", linewidth=0.8)
    ax.set_xlabel("lap-time change for a typical step [ms] (green: faster)")
    top = f", the top {_TOP} of {len(ranked)}" if len(ranked) > _TOP else ""
    ax.set_title(f"What is worth most lap time (lap {sens.lap_time:.3f} s{top})")
    ax.grid(axis="x", alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return pathlib.Path(path)


def plot_sectors(sens, path) -> pathlib.Path:
    """Grouped bars: each sector's time change (ms) for a typical step of the top-ranked parameters."""
    names = sens.ranked()[:_TOP]
    per_sector = (
        np.array(
            [
                np.sum(np.reshape(sens.sectors[n] * sens.typical_step[n], (len(sens.sector_times), -1)), axis=1)
                for n in names
            ]
        )
        * 1e3
    )
    n_sectors = per_sector.shape[1]
    width = 0.8 / n_sectors
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    x = np.arange(len(names))
    for j in range(n_sectors):
        ax.bar(x + (j - (n_sectors - 1) / 2) * width, per_sector[:, j], width, label=f"sector {j + 1}")
    ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_ylabel("sector-time change for a typical step [ms]")
    ax.set_title("Per-sector breakdown")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return pathlib.Path(path)


def plot_convergence(result, path) -> pathlib.Path:
    """Lap time and projected gradient norm against step for every start (the best start bold); an exact-model
    polish after a smoothed run continues each start dashed, after a dotted line."""
    h = result.history
    fig, (top, bottom) = plt.subplots(2, 1, figsize=_FIGSIZE, sharex=True, constrained_layout=True)
    steps = np.arange(h.value.shape[0])
    polish = result.polish
    for i in range(h.value.shape[1]):
        best = i == result.best_start
        style = dict(linewidth=2.0 if best else 0.8, alpha=1.0 if best else 0.6, label=f"start {i + 1}")
        (line,) = top.plot(steps, h.value[:, i], **style)
        bottom.semilogy(steps, np.maximum(h.grad_norm[:, i], 1e-12), **style)
        if polish is not None:
            more = steps[-1] + 1 + np.arange(polish.history.value.shape[0])
            dashed = {**style, "color": line.get_color(), "linestyle": "--", "label": None}
            top.plot(more, polish.history.value[:, i], **dashed)
            bottom.semilogy(more, np.maximum(polish.history.grad_norm[:, i], 1e-12), **dashed)
    if polish is not None:
        for ax in (top, bottom):
            ax.axvline(steps[-1] + 0.5, color="0.5", linestyle=":", linewidth=1.0)
        top.text(steps[-1] + 1, result.start_lap_time, " exact-model polish", fontsize=7, va="bottom")
    top.axhline(result.start_lap_time, color="k", linestyle=":", linewidth=1.0, label="starting car")
    smoothed = f" on smoothing {result.smoothing:g} m/s" if result.smoothing else ""
    top.set_ylabel("lap time [s]")
    top.set_title(f"{result.method}{smoothed}: {result.start_lap_time:.4f} s -> {result.lap_time:.4f} s (exact)")
    top.legend(fontsize=7)
    top.grid(alpha=0.3)
    bottom.set_ylabel("projected gradient\n[s per box width]")
    bottom.set_xlabel("step")
    bottom.xaxis.set_major_locator(MaxNLocator(integer=True))  # steps are whole numbers
    bottom.grid(alpha=0.3)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return pathlib.Path(path)
