"""A summary of a Magic Formula tyre for design reports: peaks, stiffnesses and radii at several loads."""

import math

import equinox as eqx
import numpy as np

import tyre

LOAD_FRACTIONS = (0.5, 1.0, 1.5)  # of FNOMIN
_ALPHA = np.deg2rad(np.linspace(-30.0, 30.0, 1201))  # rad, pure-lateral sweep for the peaks, both sides
_KAPPA = np.linspace(-1.0, 1.0, 2001)  # pure-longitudinal sweep for the peaks (locked wheel to 100 % spin)
#: The peaks reported, key -> (force, the side of its slip: +1 or -1): Fy at positive and negative slip angles
#: (a tyre with conicity or ply steer differs between them), Fx in traction and braking.
_PEAKS = {"fy": ("fy", 1), "fy_negative": ("fy", -1), "fx": ("fx", 1), "fx_braking": ("fx", -1)}


_forces = eqx.filter_jit(tyre.forces)


def side_text(tyre_side: str) -> str:
    """What a tyre's TYRESIDE (upper case) makes of it on a car (`tyre.right_hand`), in words."""
    sides = {
        "LEFT": "a left tyre: a car mirrors it for its right wheels",
        "RIGHT": "a right tyre: a car mirrors it for its left wheels",
    }
    return sides.get(tyre_side, f"no side (TYRESIDE {tyre_side!r}): a car takes it as a right tyre")


def evaluate(model: tyre.MagicFormula, fields: tuple[str, ...], cases: dict) -> dict:
    """`tyre.forces` at γ = 0, its INFLPRES and LONGVL for each case of broadcast (fz [N], κ, α [rad]) inputs, all
    in one compiled call (run eagerly, each of its operations would compile on its own: seconds for a report or
    its figures). Returns, per case, a dict of the `Forces` `fields` shaped like its broadcast inputs."""
    inputs = {name: np.broadcast_arrays(*(np.asarray(x, float) for x in case)) for name, case in cases.items()}
    fz, kappa, alpha = (np.concatenate([a[k].ravel() for a in inputs.values()]) for k in range(3))
    out = _forces(model, fz, kappa, alpha, 0.0)
    ends = np.cumsum([a[0].size for a in inputs.values()])[:-1]
    parts = {f: np.split(np.asarray(getattr(out, f)), ends) for f in fields}
    return {name: {f: parts[f][i].reshape(a[0].shape) for f in fields} for i, (name, a) in enumerate(inputs.items())}


def _peak(force: np.ndarray, slip: np.ndarray, side: int, tested: tuple) -> dict:
    """The largest |force| (N) on one `side` of a slip sweep, where it lies, whether it lies at the sweep's end
    (still rising) and whether beyond the `tested` (min, max) slips of the file."""
    on_side = side * slip > 0
    i = int(np.argmax(np.where(on_side, np.abs(force), -np.inf)))
    limit = tested[1] if side > 0 else tested[0]
    return {
        "N": float(np.abs(force[i])),
        "slip": float(slip[i]),
        "at_sweep_end": i == (len(slip) - 1 if side > 0 else 0),
        "beyond_tested": limit is not None and side * slip[i] > side * limit,
    }


def tyre_report(model: tyre.MagicFormula) -> dict:
    """Summarise a tyre at γ = 0, its INFLPRES and LONGVL (ISO-W signs; peaks as magnitudes).

    Returns:
      A dict with name, version (52 or 61: the equations), version_label ('5.2', '6.1' or '6.2': what the file
      declares), tyre_side (TYRESIDE, upper case: the side the data was measured on), fnomin_N,
      unloaded_radius_m, pressure_Pa, speed_mps and ``loads``:
      one dict per load (0.5, 1 and 1.5 x FNOMIN) with fz_N; the peaks of Fy at positive slip angles (peak_fy_N,
      peak_fy_alpha_deg), at negative ones (peak_fy_negative_N, peak_fy_negative_alpha_deg: a tyre with
      conicity or ply steer differs), of Fx in traction (peak_fx_N, peak_fx_kappa) and braking
      (peak_fx_braking_N, peak_fx_braking_kappa), each as a magnitude at its slip (degrees, or the slip ratio)
      with peak_*_at_sweep_end (True where the force still rises at ±30° or κ = ±1) and peak_*_beyond_tested
      (True where the peak lies beyond the file's ALPMIN..ALPMAX / KPUMIN..KPUMAX, where the data end and the
      model extrapolates); muy, mux (|4.E23|, |4.E13|: a file may sign D negative, with B, for the same forces),
      cornering_stiffness_N_per_rad (|Kyα|), kxk_N, effective_radius_m and rolling_moment_Nm (My at zero slip).
    """
    fnomin = float(model["FNOMIN"])
    fz = np.asarray(LOAD_FRACTIONS)[:, None] * fnomin
    at = evaluate(
        model,
        ("fx", "fy", "muy", "mux", "kya", "kxk", "re", "my"),
        {"lateral": (fz, 0.0, _ALPHA), "longitudinal": (fz, _KAPPA, 0.0), "free": (fz[:, 0], 0.0, 0.0)},
    )
    sweeps = {
        "fy": (at["lateral"]["fy"], _ALPHA, tyre.tested_range(model, "ALP", "SLIP_ANGLE_RANGE")),
        "fx": (at["longitudinal"]["fx"], _KAPPA, tyre.tested_range(model, "KPU", "LONG_SLIP_RANGE")),
    }
    loads = []
    for j, load in enumerate(fz[:, 0]):
        free = {name: float(value[j]) for name, value in at["free"].items()}
        row = {"fz_N": float(load)}
        for key, (force, side) in _PEAKS.items():
            values, slip, tested = sweeps[force]
            peak = _peak(values[j], slip, side, tested)
            at_slip = f"peak_{key}_alpha_deg" if force == "fy" else f"peak_{key}_kappa"
            row |= {
                f"peak_{key}_N": peak["N"],
                at_slip: math.degrees(peak["slip"]) if force == "fy" else peak["slip"],
                f"peak_{key}_at_sweep_end": peak["at_sweep_end"],
                f"peak_{key}_beyond_tested": peak["beyond_tested"],
            }
        loads.append(
            row
            | {
                "muy": abs(free["muy"]),
                "mux": abs(free["mux"]),
                "cornering_stiffness_N_per_rad": abs(free["kya"]),
                "kxk_N": free["kxk"],
                "effective_radius_m": free["re"],
                "rolling_moment_Nm": free["my"],
            }
        )
    return {
        "name": model.name,
        "version": model.version,
        "version_label": model.version_label,
        "tyre_side": model.tyreside,
        "fnomin_N": fnomin,
        "unloaded_radius_m": float(model["UNLOADED_RADIUS"]),
        "pressure_Pa": float(model["INFLPRES"]) if model.version == 61 else None,
        "speed_mps": float(model["LONGVL"]),
        "loads": loads,
    }


def format_tyre_report(report: dict) -> str:
    """The report of `tyre_report` as readable text, with units on every figure."""
    r = report
    pressure = "-" if r["pressure_Pa"] is None else f"{r['pressure_Pa'] / 1e3:.1f} kPa"
    lines = [
        f"Tyre: {r['name']} (Magic Formula {r['version_label']})",
        f"  {'measured on':<24}{side_text(r['tyre_side'])}",
        f"  {'nominal load':<24}{r['fnomin_N']:.0f} N",
        f"  {'unloaded radius':<24}{r['unloaded_radius_m'] * 1e3:.1f} mm",
        f"  {'evaluated at':<24}gamma 0, pressure {pressure}, {r['speed_mps']:.1f} m/s",
        f"  {'Fz [N]':>8}{'peak Fy [N]':>13}{'at [deg]':>10}{'muy':>7}{'Ca [N/deg]':>13}"
        f"{'peak Fx [N]':>13}{'at kappa':>10}{'mux':>7}{'Re [mm]':>9}",
    ]

    def mark(row, key):  # one character after a peak: "+" still rising, "*" beyond the tested range
        return "+" if row[f"peak_{key}_at_sweep_end"] else "*" if row[f"peak_{key}_beyond_tested"] else " "

    for row in r["loads"]:
        lines.append(
            f"  {row['fz_N']:8.0f}{row['peak_fy_N']:12.0f}{mark(row, 'fy')}{row['peak_fy_alpha_deg']:10.1f}"
            f"{row['muy']:7.3f}{row['cornering_stiffness_N_per_rad'] * math.pi / 180:13.0f}{row['peak_fx_N']:12.0f}"
            f"{mark(row, 'fx')}{row['peak_fx_kappa']:10.3f}{row['mux']:7.3f}{row['effective_radius_m'] * 1e3:9.1f}"
        )
    lines.append("  the other side, negative slip angles and braking (magnitudes):")
    lines.append(f"  {'Fz [N]':>8}{'peak Fy [N]':>13}{'at [deg]':>10}{'peak Fx [N]':>13}{'at kappa':>10}")
    for row in r["loads"]:
        lines.append(
            f"  {row['fz_N']:8.0f}{row['peak_fy_negative_N']:12.0f}{mark(row, 'fy_negative')}"
            f"{row['peak_fy_negative_alpha_deg']:10.1f}{row['peak_fx_braking_N']:12.0f}{mark(row, 'fx_braking')}"
            f"{row['peak_fx_braking_kappa']:10.3f}"
        )

    def flagged(flag):
        return any(row[f"peak_{key}_{flag}"] for row in r["loads"] for key in _PEAKS)

    if flagged("at_sweep_end"):
        lines.append("  +: still rising at the end of the sweep (slip angle +-30 deg, slip ratio +-1)")
    if flagged("beyond_tested"):
        lines.append(
            "  *: beyond the tested slip angles or slip ratios (ALPMIN..ALPMAX, KPUMIN..KPUMAX): the model extrapolates"
        )
    return "\n".join(lines)
