"""Yaw moment diagram figures: N vs Ay with constant-steer and constant-slip lines, and steady μ vs speed."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ymd  # noqa: E402

from ..io._cells import output_folder


def plot_ymd(
    diagram: ymd.Diagram, out_dir: str | pathlib.Path, steady: ymd.SteadyMu | None = None
) -> list[pathlib.Path]:
    """Write ``ymd.png`` (N vs Ay, ISO signs; lines of constant road-wheel steer and of constant body slip, the
    limit and trim points marked) and, with ``steady``, ``steady_mu.png`` (μ per speed and the weighted μ).

    Returns:
      The paths written.
    """
    out = output_folder(out_dir)
    ay, n = np.asarray(diagram.lat_acc), np.asarray(diagram.yaw_moment)
    ok = np.asarray(diagram.converged)
    ay, n = np.where(ok, ay, np.nan), np.where(ok, n, np.nan)  # unconverged points are left out
    steer_deg, slip_deg = np.rad2deg(np.asarray(diagram.steer)), np.rad2deg(np.asarray(diagram.slip))
    paths = []

    fig, ax = plt.subplots(figsize=(8.0, 6.0))
    for i, delta in enumerate(steer_deg):
        ax.plot(ay[i], n[i], color="tab:blue", lw=0.8, label="constant steer δ" if i == 0 else None)
    for j in range(slip_deg.shape[0]):
        ax.plot(ay[:, j], n[:, j], color="tab:red", lw=0.8, label="constant body slip β" if j == 0 else None)
    # The outermost lines, each named at its own corner of the grid (two names at one corner would overlap).
    label = {"fontsize": 7, "xytext": (3, 3), "textcoords": "offset points"}
    for i, j in ((0, 0), (-1, -1)):
        ax.annotate(f"δ {steer_deg[i]:+.1f}°", (ay[i, j], n[i, j]), color="tab:blue", **label)
    for i, j in ((-1, 0), (0, -1)):
        ax.annotate(f"β {slip_deg[j]:+.1f}°", (ay[i, j], n[i, j]), color="tab:red", **label)
    ax.plot(float(diagram.max_lat_acc), float(diagram.max_lat_acc_yaw_moment), "k*", ms=12, label="limit (max Ay)")
    ax.plot(0.0, 0.0, "ko", mfc="none", ms=8, label="trim (δ = β = 0)")
    ax.axhline(0.0, color="0.5", lw=0.5)
    ax.axvline(0.0, color="0.5", lw=0.5)
    ax.set(
        xlabel="lateral acceleration Ay [m/s²] (> 0 left)",
        ylabel="yaw moment N [N·m] (> 0 counter-clockwise)",
        title=f"Yaw moment diagram at {float(diagram.speed):g} m/s (ISO 8855)",
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    paths.append(out / "ymd.png")
    fig.savefig(paths[-1], dpi=150)
    plt.close(fig)

    if steady is not None:
        fig, ax = plt.subplots(figsize=(7.0, 4.5))
        speeds, mu = np.asarray(steady.speeds), np.asarray(steady.mu_per_speed)
        found = np.asarray(steady.found)
        ax.plot(speeds[found], mu[found], "o-", label="zero-yaw-moment μ per speed")
        ax.axhline(float(steady.mu), color="k", ls="--", label=f"weighted μ = {float(steady.mu):.4f}")
        ax.set(xlabel="speed [m/s]", ylabel="steady-state μ [-]", title="Steady-state friction coefficient")
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        paths.append(out / "steady_mu.png")
        fig.savefig(paths[-1], dpi=150)
        plt.close(fig)
    return paths
