"""Lap figures: speed trace with driver inputs, track map coloured by speed, GG diagram over the GGV envelope."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from ..io._cells import output_folder

A4_LANDSCAPE = (11.7, 8.3)  # inches


def plot_speed_trace(result, path) -> Path:
    """Speed and cornering envelope vs distance, with throttle/brake and gear below."""
    ch = result.channels
    d = ch["distance"]
    fig, axes = plt.subplots(3, 1, figsize=A4_LANDSCAPE, sharex=True, gridspec_kw={"height_ratios": [3, 1, 1]})
    ax = axes[0]
    ax.plot(
        d,
        np.minimum(ch["speed_envelope"], ch["speed"].max() * 1.3) * 3.6,
        color="0.6",
        lw=1,
        label="cornering envelope (clipped)",
    )
    ax.plot(d, ch["speed"] * 3.6, color="C0", lw=1.5, label="speed")
    ax.set_ylabel("speed [km/h]")
    ax.set_title(f"{result.car} @ {result.track}: lap {result.lap_time:.3f} s")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    brake = ch["brake_pressure"]
    axes[1].plot(d, ch["throttle"] * 100, color="C2", lw=1, label="throttle")
    axes[1].plot(d, brake / max(brake.max(), 1.0) * 100, color="C3", lw=1, label="brake (of max pressure)")
    axes[1].set_ylabel("input [%]")
    axes[1].set_ylim(-5, 105)
    axes[1].legend(loc="lower right", fontsize=8)
    axes[1].grid(alpha=0.3)
    axes[2].step(d, ch["gear"], where="post", color="C4", lw=1)
    axes[2].set_ylabel("gear [-]")
    axes[2].set_xlabel("distance [m]")
    axes[2].set_yticks(range(1, int(ch["gear"].max()) + 1))
    axes[2].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def plot_track_speed(result, track, path) -> Path:
    """Track map coloured by speed."""
    x, y = np.asarray(track.x), np.asarray(track.y)
    v = result.channels["speed"] * 3.6
    fig, ax = plt.subplots(figsize=A4_LANDSCAPE)
    pts = np.column_stack([x, y]).reshape(-1, 1, 2)
    lines = LineCollection(np.concatenate([pts[:-1], pts[1:]], axis=1), cmap="turbo", linewidth=3)
    lines.set_array(v[:-1])
    ax.add_collection(lines)
    ax.plot(x[0], y[0], "ko", label="start")
    ax.set_aspect("equal")
    ax.autoscale()
    fig.colorbar(lines, ax=ax, label="speed [km/h]")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(f"{result.track}: speed")
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def plot_gg(result, car, path) -> Path:
    """The lap's (ay, ax) points coloured by speed over the car's GGV envelope at a few speeds, with the friction
    the lap used (the tyre models' steady-state mu for a tyre-based lap)."""
    import solver

    from .._api import lap_vehicle
    from .vehicle import ggv_for_plots

    ch = result.channels
    fig, ax = plt.subplots(figsize=(8.3, 8.3))
    g = solver.G
    vmax = float(ch["speed"].max())
    env = ggv_for_plots(lap_vehicle(car, result), np.linspace(max(vmax * 0.2, 1.0), vmax, 4))
    for i, v in enumerate(np.asarray(env.speed)):
        ax.plot(
            np.asarray(env.ay[i]) / g,
            np.asarray(env.ax[i]) / g,
            color=plt.cm.turbo(i / 3),
            lw=1,
            label=f"GGV envelope at {v * 3.6:.0f} km/h",
        )
    sc = ax.scatter(ch["lat_acc"] / g, ch["long_acc"] / g, c=ch["speed"] * 3.6, s=4, cmap="turbo")
    fig.colorbar(sc, ax=ax, label="speed [km/h]")
    ax.set_xlabel("lateral acceleration [g]")
    ax.set_ylabel("longitudinal acceleration [g]")
    ax.set_title(f"GG diagram: {result.car} @ {result.track}")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def plot_lap(result, car, track, out_dir) -> list[Path]:
    """Write the lap's PNG figures into `out_dir`; returns their paths."""
    out = output_folder(out_dir)
    return [
        plot_speed_trace(result, out / "speed_trace.png"),
        plot_track_speed(result, track, out / "track_speed.png"),
        plot_gg(result, car, out / "gg.png"),
    ]
