"""Tyre figures: Fy(α), Fx(κ) at several loads, μ vs load, friction ellipse at combined slip."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tyre  # noqa: E402

from .._tyre_report import evaluate  # noqa: E402
from ..io._cells import output_folder


def _loads(model) -> np.ndarray:
    return float(model["FNOMIN"]) * np.array([0.25, 0.5, 1.0, 1.5])


def plot_tyre(model: tyre.MagicFormula, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """Write the standard tyre plots of a Magic Formula model as PNG files (A4-readable, ISO-W signs).

    Args:
      model: The tyre (e.g. from `tyre.load_tir`), evaluated at γ = 0 and its INFLPRES.
      out_dir: Folder for the figures (created if needed).

    Returns:
      Paths of the written files: ``fy_alpha.png``, ``fx_kappa.png``, ``mu_load.png``,
      ``friction_ellipse.png``.
    """
    out = output_folder(out_dir)
    title = f"{model.name or 'tyre'} (MF {model.version_label})"
    loads = _loads(model)
    alpha = np.deg2rad(np.linspace(-15.0, 15.0, 301))
    kappa = np.linspace(-0.3, 0.3, 301)
    fz_nominal = float(model["FNOMIN"])
    fz_sweep = np.linspace(0.1, 2.0, 100) * fz_nominal
    k = np.linspace(-0.3, 0.3, 121)
    ellipse_deg = np.array([1.0, 2.0, 4.0, 8.0, 12.0])  # |α| of the combined-slip curves
    curves = evaluate(
        model,
        ("fx", "fy", "mux", "muy"),
        {
            "lateral": (loads[:, None], 0.0, alpha),
            "longitudinal": (loads[:, None], kappa, 0.0),
            "load": (fz_sweep, 0.0, 0.0),
            "combined": (fz_nominal, k, np.deg2rad(np.stack([ellipse_deg, -ellipse_deg]))[..., None]),
        },
    )
    paths = []

    def save(fig, name):
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=150)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for fz, fy in zip(loads, curves["lateral"]["fy"]):
        ax.plot(np.rad2deg(alpha), fy, label=f"Fz = {fz:.0f} N")
    ax.set(
        xlabel="slip angle α [deg]",
        ylabel="lateral force Fy [N]",
        title=f"{title}: pure lateral slip (ISO-W)",
    )
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, "fy_alpha.png")

    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for fz, fx in zip(loads, curves["longitudinal"]["fx"]):
        ax.plot(kappa, fx, label=f"Fz = {fz:.0f} N")
    ax.set(
        xlabel="slip ratio κ [-]",
        ylabel="longitudinal force Fx [N]",
        title=f"{title}: pure longitudinal slip",
    )
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, "fx_kappa.png")

    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    ax.plot(fz_sweep, np.abs(curves["load"]["mux"]), label="μx (longitudinal)")  # a file may sign D negative
    ax.plot(fz_sweep, np.abs(curves["load"]["muy"]), label="μy (lateral)")
    ax.set(xlabel="normal load Fz [N]", ylabel="peak friction coefficient μ [-]", title=f"{title}: μ vs load")
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, "mu_load.png")

    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    combined = curves["combined"]
    for side in range(2):
        for i, a_deg in enumerate(ellipse_deg):
            ax.plot(
                combined["fy"][side, i],
                combined["fx"][side, i],
                color=plt.cm.viridis(a_deg / 12.0),
                label=f"|α| = {a_deg:g}°" if side == 0 else None,
            )
    ax.set(
        xlabel="lateral force Fy [N]",
        ylabel="longitudinal force Fx [N]",
        title=f"{title}: combined slip at Fz = {fz_nominal:.0f} N",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(title="κ sweep ±0.3 at")
    save(fig, "friction_ellipse.png")
    return paths
