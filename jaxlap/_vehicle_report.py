"""A summary of a car for design reports: mass, aero, driveline, top speeds, straight-line times, engine."""

import math
import warnings

import jax
import numpy as np

import solver
import tyre
from solver._drag import straight_line
from solver._forces import friction

from ._api import Friction, friction_vehicle
from ._car import Car
from ._tyre_report import side_text

RPM = 2 * math.pi / 60  # rad/s per rpm
KPH = 1 / 3.6  # m/s per km/h


@jax.jit
def _tables(vehicle: solver.Vehicle):
    """The tractive table and the rev-limited top speed (m/s), one compiled call (eagerly, each operation would
    compile on its own: about 3 s)."""
    return solver.tractive_table(vehicle), solver.rev_limited_top_speed(vehicle)


def _engine_peaks(vehicle: solver.Vehicle, samples: int = 2001) -> dict:
    """Peak torque and power of the linearly interpolated torque curve, with their engine speeds."""
    omega_curve = np.asarray(vehicle.engine_speed, float)
    torque_curve = np.asarray(vehicle.engine_torque, float)
    omega = np.linspace(omega_curve[0], omega_curve[-1], samples)
    power = np.interp(omega, omega_curve, torque_curve) * omega
    k_torque, k_power = int(np.argmax(torque_curve)), int(np.argmax(power))
    return {
        "peak_torque_Nm": float(torque_curve[k_torque]),
        "peak_torque_rpm": float(omega_curve[k_torque] / RPM),
        "peak_power_W": float(power[k_power]),
        "peak_power_rpm": float(omega[k_power] / RPM),
        "max_rpm": float(omega_curve[-1] / RPM),
    }


def _reached(value) -> float | None:
    """A straight-line figure, or None where the test never reached it (the solver's NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None


def straight_line_text(value: float | None, fmt: str, unit: str) -> str:
    """A straight-line figure with its unit, or 'not reached' (the car never gets there in the test)."""
    return "not reached" if value is None else f"{value:{fmt}} {unit}"


def vehicle_report(car: Car, friction: Friction = "workbook") -> dict:
    """Summarise a car (figures as OpenVEHICLE and OpenDRAG compute them).

    Args:
      car: The car.
      friction: The straight-line test's grip: "workbook" (its friction rows, OpenDRAG's; the default), "tyre"
        (the tyre models' steady-state mu, as the lap uses it) or "auto" (tyre when the car has tyre models).

    Returns:
      A dict with name, type, mass_kg, front_mass_pct, cl, cd, cl_a_m2 and cd_a_m2 (scaled coefficients, times
      frontal area; OpenLAP signs, negative = downforce / drag), front_aero_pct, cg_height_m, tyre_radius_m, drive,
      rev_limited_top_speed_mps, drag_limited_top_speed_mps, top_speed_reached_mps, time_0_100_kph_s, time_75m_s,
      braking_distance_m (from the top speed reached to rest; each None where the straight-line test does not
      reach it), grip (the friction they use, `grip_text`), gears (list of dicts with gear, ratio, overall_ratio,
      upshift_speed_mps, upshift_to_gear and rpm_before / rpm_after, None in the top gear), peak_torque_Nm,
      peak_torque_rpm, peak_power_W, peak_power_rpm, max_rpm, and tyres (None without tyre models; else front and
      rear, each with its file name or a grid's `label`, tyre_side (TYRESIDE upper case, None for a grid) and
      tyre_pressure_Pa). Speeds in m/s, times in s.
    """
    veh, model = friction_vehicle(car, friction)
    if model == "workbook":
        for note in workbook_grip_warnings(car):
            warnings.warn(note, stacklevel=2)
    table, v_rev = _tables(veh)
    drag = straight_line(veh)
    shifts = {s["from_gear"]: s for s in solver.shift_points(veh, table)}
    reduction = float(veh.primary_drive) * float(veh.final_drive)
    gears = []
    for i, ratio in enumerate(np.asarray(veh.gear_ratios, float)):
        shift = shifts.get(i + 1)
        gears.append(
            {
                "gear": i + 1,
                "ratio": float(ratio),
                "overall_ratio": float(ratio) * reduction,
                "upshift_speed_mps": None if shift is None else shift["speed"],
                "upshift_to_gear": None if shift is None else shift["to_gear"],
                "rpm_before": None if shift is None else shift["engine_speed_before"] / RPM,
                "rpm_after": None if shift is None else shift["engine_speed_after"] / RPM,
            }
        )
    area = float(veh.frontal_area)
    cl, cd = float(veh.cl * veh.cl_scale), float(veh.cd * veh.cd_scale)
    return {
        "name": car.name,
        "type": car.type,
        "mass_kg": float(veh.mass),
        "front_mass_pct": 100 * float(veh.front_mass_fraction),
        "cl": cl,
        "cd": cd,
        "cl_a_m2": cl * area,
        "cd_a_m2": cd * area,
        "front_aero_pct": 100 * float(veh.front_aero_fraction),
        "cg_height_m": float(car.cg_height),
        "tyre_radius_m": float(veh.tyre_radius),
        "drive": veh.drive,
        "rev_limited_top_speed_mps": float(v_rev),
        "drag_limited_top_speed_mps": float(drag.drag_limited_top_speed),
        "top_speed_reached_mps": _reached(drag.top_speed),
        "time_0_100_kph_s": _reached(drag.time_0_100_kph),
        "time_75m_s": _reached(drag.time_75m),
        "braking_distance_m": _reached(drag.braking_distance),
        "grip": grip_text(car, veh, model),
        "gears": gears,
        **_engine_peaks(veh),
        "tyres": _tyres(car),
    }


def _tyres(car: Car) -> dict | None:
    """Per axle, the tyre model's name and side and the tyre pressure (Pa); None for a car without tyre models."""
    if not car.has_tyre_models:
        return None
    axles = {}
    for axle in ("front", "rear"):
        model = getattr(car, f"tyre_{axle}")
        is_grid = isinstance(model, tyre.CoefficientGrid)
        axles[axle] = {
            "name": model.label if is_grid else model.name,
            "tyre_side": None if is_grid else model.tyreside,
            "tyre_pressure_Pa": float(getattr(car, f"tyre_pressure_{axle}")),
        }
    return axles


def _per_axle(front: str, rear: str) -> str:
    """One text for both axles where they are the same, else each axle's."""
    return f"{front}, both axles" if front == rear else f"front {front}; rear {rear}"


def _tyre_text(axle: dict) -> str:
    """A tyre model's name and what its side means on the car."""
    return axle["name"] if axle["tyre_side"] is None else f"{axle['name']} ({side_text(axle['tyre_side'])})"


def _speed(v: float) -> str:
    return f"{v:.2f} m/s ({v / KPH:.1f} km/h)"


def _speed_or_not(v: float | None) -> str:
    return "not reached" if v is None else _speed(v)


def workbook_grip_warnings(car: Car) -> list[str]:
    """A note where the workbook's load-sensitive friction (`Friction.mu_x_at`, `mu_y_at`) is not positive at the
    car's static tyre load: the straight-line test's car then has no grip (a mass far above the
    load rating, or a sensitivity of the wrong size)."""
    f = friction(jax.tree.map(np.asarray, car.vehicle), 1.0)
    fz = float(car.mass) * solver.G / 4
    notes = []
    for axis, row, at_load in (("x", "Longitudinal", f.mu_x_at(fz)), ("y", "Lateral", f.mu_y_at(fz))):
        at_load = float(at_load)
        if not at_load > 0:
            notes.append(
                f"the workbook's mu_{axis} at the car's static tyre load ({fz:.0f} N) is {at_load:.3g}: its load "
                f"sensitivity leaves no grip, so the straight-line figures are not reached; check the mass and the "
                f"'{row} Friction Sensitivity' and '{row} Friction Load Rating' rows"
            )
    return notes


def grip_text(car: Car, vehicle: solver.Vehicle, model: str) -> str:
    """The friction of the straight-line test and the figures, `vehicle` of `friction_vehicle` with its `model`:
    the workbook's rows (OpenDRAG's model), saying so where the car's lap uses its tyre models instead, or those
    models' steady-state mu."""
    if model == "tyre":
        return (
            f"tyre models' steady-state mu (as the lap): mu_x {float(vehicle.mu_x):.3f}, mu_y "
            f"{float(vehicle.mu_y):.3f}, load transfer included"
        )
    text = (
        f"workbook friction rows (OpenDRAG): mu_x {float(car.mu_x):.3f}, mu_y {float(car.mu_y):.3f} at the rated load"
    )
    if car.has_tyre_models:
        text += "; the lap uses the tyre models' steady-state mu instead (--friction tyre)"
    return text


def format_vehicle_report(report: dict) -> str:
    """The report of `vehicle_report` as readable text, with units on every figure."""
    r = report
    rows = [
        ("mass", f"{r['mass_kg']:.1f} kg, {r['front_mass_pct']:.1f} % on the front axle"),
        (
            "aero",
            f"CL {r['cl']:.3f}, CD {r['cd']:.3f}, ClA {r['cl_a_m2']:.3f} m^2, CdA {r['cd_a_m2']:.3f} m^2, "
            f"{r['front_aero_pct']:.1f} % of the downforce on the front axle",
        ),
        ("CG height", f"{r['cg_height_m'] * 1e3:.0f} mm"),
        ("tyre radius", f"{r['tyre_radius_m'] * 1e3:.1f} mm"),
        ("drive", r["drive"]),
        ("peak torque", f"{r['peak_torque_Nm']:.1f} N*m at {r['peak_torque_rpm']:.0f} rpm"),
        ("peak power", f"{r['peak_power_W'] / 1e3:.1f} kW at {r['peak_power_rpm']:.0f} rpm"),
        ("engine speed limit", f"{r['max_rpm']:.0f} rpm"),
        ("rev-limited top speed", _speed(r["rev_limited_top_speed_mps"])),
        ("drag-limited top speed", _speed(r["drag_limited_top_speed_mps"])),
        ("top speed reached", _speed_or_not(r["top_speed_reached_mps"]) + " (straight-line test)"),
        ("0-100 km/h", straight_line_text(r["time_0_100_kph_s"], ".3f", "s")),
        ("75 m from rest", straight_line_text(r["time_75m_s"], ".3f", "s")),
        ("braking to rest", straight_line_text(r["braking_distance_m"], ".1f", "m") + " from the top speed reached"),
        ("grip", r["grip"]),
    ]
    if r["tyres"] is not None:
        t = r["tyres"]
        rows.append(("tyres", _per_axle(*(_tyre_text(t[axle]) for axle in ("front", "rear")))))
        pressures = (f"{t[axle]['tyre_pressure_Pa'] / 1e3:.1f} kPa" for axle in ("front", "rear"))
        rows.append(("tyre pressure", _per_axle(*pressures)))
    title = f"Vehicle: {r['name']}" + (f" ({r['type']})" if r["type"] else "")
    lines = [title, *(f"  {label:<24}{text}" for label, text in rows)]
    lines.append(f"  {'gear':<6}{'ratio':>7}{'overall':>9}   {'up-shift at':<24}rpm before -> after")
    for g in r["gears"]:
        shift = "-"
        if g["upshift_speed_mps"] is not None:
            shift = f"{_speed(g['upshift_speed_mps']):<24}{g['rpm_before']:.0f} -> {g['rpm_after']:.0f} rpm"
            if g["upshift_to_gear"] != g["gear"] + 1:  # gears out of order, or one the ideal choice skips
                shift += f" (into gear {g['upshift_to_gear']})"
        lines.append(f"  {g['gear']:<6}{g['ratio']:7.3f}{g['overall_ratio']:9.3f}   {shift}")
    return "\n".join(lines)
