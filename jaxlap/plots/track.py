"""Report figures of a meshed track: the map coloured by curvature, curvature and elevation against
distance."""

import pathlib

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .._track import Track  # noqa: E402
from ..io._cells import output_folder

_FIGSIZE = (7.0, 4.5)  # in, fits an A4 text width
_DPI = 200


def _sector_starts(track: Track) -> list[tuple[float, int]]:
    sector = np.asarray(track.mesh.sector)
    starts = np.flatnonzero(np.concatenate(([True], np.diff(sector) != 0)))
    distance = np.asarray(track.distance)
    return [(float(distance[i]), int(sector[i])) for i in starts]


def _mark_sectors(ax, track: Track) -> None:
    for k, (start, number) in enumerate(_sector_starts(track)):
        if k:
            ax.axvline(start, color="0.4", linestyle="--", linewidth=0.8, label="sector boundary" if k == 1 else None)
        ax.annotate(
            f"S{number}",
            (start, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -12),
            textcoords="offset points",
            fontsize=8,
            color="0.3",
        )


def _map(track: Track, path: pathlib.Path) -> None:
    x, y, r = (np.asarray(a) for a in (track.x, track.y, track.curvature))
    points = np.column_stack([x, y])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    limit = float(np.max(np.abs(r))) or 1.0
    fig, ax = plt.subplots(figsize=(7.0, 6.0), constrained_layout=True)
    lines = LineCollection(segments, cmap="coolwarm_r", norm=plt.Normalize(-limit, limit), linewidth=2.5)
    lines.set_array(0.5 * (r[:-1] + r[1:]))
    ax.add_collection(lines)
    ax.plot(x[0], y[0], "o", color="k", markersize=7, label="start")
    k = min(max(len(x) // 40, 1), len(x) - 1)
    ax.annotate(
        "",
        xy=(x[k], y[k]),
        xytext=(x[0], y[0]),
        arrowprops={"arrowstyle": "-|>", "color": "k", "linewidth": 1.5, "mutation_scale": 18},
    )
    ax.plot(
        [],
        [],
        color="k",
        marker=r"$\rightarrow$",
        linestyle="none",
        markersize=10,
        label="direction of travel",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(f"{track.name}: track map")
    ax.grid(True, linewidth=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.colorbar(lines, ax=ax, label="Curvature [1/m] (left > 0)", shrink=0.8)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _profile(track: Track, path: pathlib.Path, values: np.ndarray, ylabel: str, title: str, label: str) -> None:
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    ax.plot(np.asarray(track.distance), values, linewidth=1.0, label=label)
    _mark_sectors(ax, track)
    ax.set_xlabel("Distance [m]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{track.name}: {title}")
    ax.grid(True, linewidth=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def plot_track(track: Track, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """Write the track figures as PNG files.

    Args:
      track: The meshed track.
      out_dir: Folder for the figures (created if needed).

    Returns:
      The paths written: `track_map.png` (map coloured by curvature, with start and direction),
      `track_curvature.png` and `track_elevation.png` (against distance, with sector boundaries).
    """
    out_dir = output_folder(out_dir)
    paths = [out_dir / name for name in ("track_map.png", "track_curvature.png", "track_elevation.png")]
    _map(track, paths[0])
    _profile(track, paths[1], np.asarray(track.curvature), "Curvature [1/m] (left > 0)", "curvature", "curvature")
    _profile(track, paths[2], np.asarray(track.elevation), "Elevation [m]", "elevation", "elevation")
    return paths
