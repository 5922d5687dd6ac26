"""Report figures of a car: tractive force per gear against resistance and traction, the engine curve, the GGV map."""

import functools
import math
import pathlib

import matplotlib

matplotlib.use("Agg")

import jax  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import solver  # noqa: E402
from solver._drag import drag_limited_top_speed  # noqa: E402
from solver._ggv import ggv, ggv_speeds  # noqa: E402

from .._api import Friction, friction_vehicle  # noqa: E402
from .._car import Car  # noqa: E402
from ..io._cells import output_folder

_FIGSIZE = (7.0, 4.5)  # in, fits an A4 text width
_DPI = 200
_RPM = 2 * math.pi / 60  # rad/s per rpm
_GGV_CURVES = 5  # speeds drawn in the GGV figure
_TRACTIVE_MARGIN = 1.15  # the tractive-force figure runs this far past the reachable top speed


# The figures' numbers, each one compiled call: run eagerly, each operation would compile on its own (about 9 s).
#: The GGV map at given speeds (m/s) with each braking ax beside its own ay (`solver.ggv`), for figures.
ggv_for_plots = jax.jit(functools.partial(ggv, openlap_order=False))


@jax.jit
def _top_speeds(vehicle: solver.Vehicle):
    """The rev-limited and the drag-limited top speed, m/s."""
    return solver.rev_limited_top_speed(vehicle), drag_limited_top_speed(vehicle)


@jax.jit
def _forces(vehicle: solver.Vehicle, speed):
    """Per gear (speed, force) along the torque curve, and at `speed` (m/s) the ideal envelope, the aero drag, the
    rolling resistance and the driven tyres' traction limit on the vehicle's grip (`friction_vehicle`'s), N
    (before `power_factor` per gear, with it for the envelope)."""
    forces = solver._forces
    curves = solver.gear_curves(vehicle)
    loads = forces.point_loads(vehicle, speed, forces.FLAT)
    envelope = solver.engine_force(vehicle, solver.tractive_table(vehicle), speed)
    traction = (
        forces.traction_limit(forces.friction(vehicle, 1.0), loads, vehicle.mass, forces.drive_factors(vehicle))
        * vehicle.mass
    )
    return curves, envelope, -loads.drag, -loads.rolling, traction


def _plot_top_speed(veh: solver.Vehicle, margin: float) -> tuple[float, float]:
    """The speed (m/s) a figure ends at: the reachable (drag-limited) top speed times `margin`, at most the rev
    limit (and the rev limit for a car that cannot move off); and the drag-limited top speed, m/s."""
    v_rev, v_drag = (float(v) for v in _top_speeds(veh))
    return (min(v_drag * margin, v_rev) if v_drag > 0 else v_rev), v_drag


_GRIP_LABELS = {"workbook": "workbook friction rows", "tyre": "tyre models' steady-state mu"}  # by friction model


def _tractive_force(car: Car, veh: solver.Vehicle, grip: str, path: pathlib.Path) -> None:
    power_factor = float(veh.power_factor)
    v_end, v_drag = _plot_top_speed(veh, _TRACTIVE_MARGIN)
    # The resistance curves end with the figure, so that the force axis fits the speeds the car reaches.
    speed = np.linspace(0.0, v_end, 400)
    curves, envelope, drag, rolling, traction = jax.tree.map(np.asarray, _forces(veh, speed))
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    for i, (s, f) in enumerate(zip(curves.speed, curves.force)):
        ax.plot(s * 3.6, f * power_factor, linewidth=1.0, alpha=0.8, label=f"gear {i + 1}")
    ax.plot(speed * 3.6, envelope, color="k", linewidth=2.2, label="ideal envelope")
    ax.plot(speed * 3.6, drag, color="tab:blue", linestyle="--", label="aero drag")
    ax.plot(speed * 3.6, rolling, color="tab:green", linestyle="--", label="rolling resistance")
    ax.plot(speed * 3.6, drag + rolling, color="tab:red", linewidth=1.8, label="drag + rolling")
    ax.plot(speed * 3.6, traction, color="tab:purple", linestyle="-.", label=f"traction limit ({grip})")
    ax.axvline(v_drag * 3.6, color="0.4", linestyle=":", label=f"drag-limited top speed {v_drag * 3.6:.1f} km/h")
    ax.set_xlabel("vehicle speed [km/h]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"{car.name}: tractive force (flat road)")
    ax.set_xlim(0, v_end * 3.6)
    ax.set_ylim(0, 1.05 * max(float(np.max(curves.force)) * power_factor, float(np.max(drag + rolling))))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _engine(car: Car, veh: solver.Vehicle, grip: str, path: pathlib.Path) -> None:
    omega = np.asarray(veh.engine_speed, float)
    torque = np.asarray(veh.engine_torque, float) * float(veh.power_factor)
    fig, ax = plt.subplots(figsize=_FIGSIZE, constrained_layout=True)
    (t_line,) = ax.plot(omega / _RPM, torque, color="tab:blue", marker="o", markersize=3, label="torque")
    ax.set_xlabel("engine speed [rpm]")
    ax.set_ylabel("torque [N*m]", color="tab:blue")
    ax.grid(alpha=0.3)
    ax_power = ax.twinx()
    (p_line,) = ax_power.plot(
        omega / _RPM, torque * omega / 1e3, color="tab:red", marker="s", markersize=3, label="power"
    )
    ax_power.set_ylabel("power [kW]", color="tab:red")
    ax.set_ylim(bottom=0)
    ax_power.set_ylim(bottom=0)
    ax.legend(handles=[t_line, p_line], loc="lower right")
    ax.set_title(f"{car.name}: engine curve (x power factor)")
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _ggv(car: Car, veh: solver.Vehicle, grip: str, path: pathlib.Path) -> None:
    all_speeds = ggv_speeds(veh, _plot_top_speed(veh, 1.0)[0])
    speeds = all_speeds[np.unique(np.linspace(0, len(all_speeds) - 1, _GGV_CURVES).round().astype(int))]
    g = ggv_for_plots(veh, speeds)
    fig, ax = plt.subplots(figsize=(6.0, 6.0), constrained_layout=True)
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(speeds)))
    for v, ax_row, ay_row, colour in zip(speeds, np.asarray(g.ax), np.asarray(g.ay), colours):
        ax.plot(ay_row / solver.G, ax_row / solver.G, color=colour, label=f"{v * 3.6:.0f} km/h")
    ax.axhline(0, color="0.5", linewidth=0.6)
    ax.axvline(0, color="0.5", linewidth=0.6)
    ax.set_xlabel("lateral acceleration [g]")
    ax.set_ylabel("longitudinal acceleration [g]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(title="speed", fontsize=8)
    ax.set_title(f"{car.name}: GGV envelope (flat road, {grip})")
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def plot_vehicle(car: Car, out_dir, friction: Friction = "workbook") -> list[pathlib.Path]:
    """Write the car's report figures as PNG files.

    Args:
      car: The car.
      out_dir: Folder to write into (created if missing).
      friction: The grip of the traction limit and the GGV envelope, as `vehicle_report`'s.

    Returns:
      The paths written: vehicle_tractive_force.png (force per gear, the ideal envelope, aero drag, rolling
      resistance and their sum against speed, up to a little past the reachable (drag-limited) top speed),
      vehicle_engine.png (torque and power against engine speed) and vehicle_ggv.png (ax against ay at a few
      speeds up to the reachable top speed).
    """
    out = output_folder(out_dir)
    veh, model = friction_vehicle(car, friction)
    figures = {
        "vehicle_tractive_force.png": _tractive_force,
        "vehicle_engine.png": _engine,
        "vehicle_ggv.png": _ggv,
    }
    paths = []
    for name, draw in figures.items():
        draw(car, veh, _GRIP_LABELS[model], out / name)
        paths.append(out / name)
    return paths
