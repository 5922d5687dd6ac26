"""A plain NumPy/Python-loop implementation of jaxlap's two passes (the same algorithm, one point at a time).

A second implementation the tests check the `lax.scan` passes with, and the NumPy baseline of
`benchmarks/bench_lap.py`. The cornering envelope and the tractive-force table come in as arrays (vectorised
work in both implementations); the loops here are the forward and backward passes. `benchmarks/numba_lap.py` is
the compiled loop of the whole lap.
"""

import math

import numpy as np

G = 9.81


def _params(vehicle):
    """Plain floats of the vehicle leaves the pass needs."""
    names = (
        "mass",
        "air_density",
        "frontal_area",
        "cl",
        "cd",
        "cl_scale",
        "cd_scale",
        "rolling_resistance",
        "grip_factor",
        "mu_x",
        "mu_x_sensitivity",
        "mu_x_load_rating",
        "mu_y",
        "mu_y_sensitivity",
        "mu_y_load_rating",
        "front_mass_fraction",
        "front_aero_fraction",
        "power_factor",
    )
    p = {n: float(getattr(vehicle, n)) for n in names}
    if vehicle.drive == "RWD":
        p["drive"] = (1 - p["front_mass_fraction"], 1 - p["front_aero_fraction"], 2.0)
    elif vehicle.drive == "FWD":
        p["drive"] = (p["front_mass_fraction"], p["front_aero_fraction"], 2.0)
    else:
        p["drive"] = (1.0, 1.0, 4.0)
    return p


def _force(speed_grid, force_grid, v):
    if v < speed_grid[0] or v > speed_grid[-1]:
        return 0.0
    return float(np.interp(v, speed_grid, force_grid))


def _step(p, speed_grid, force_grid, v, dx, r, grade, bank, grip, v_next_max, mode):
    """One march step (OpenLAP's vehicle_model_comb), scalar math. Returns the uncapped next speed."""
    m = p["mass"]
    q = 0.5 * p["air_density"] * p["frontal_area"]
    wz = m * G * math.cos(bank) * math.cos(grade)
    wy = -m * G * math.sin(bank)
    wx = -m * G * math.sin(grade)
    downforce = q * p["cl_scale"] * p["cl"] * v * v
    drag = q * p["cd_scale"] * p["cd"] * v * v
    fz = wz - downforce
    rolling = p["rolling_resistance"] * fz
    k = grip * p["grip_factor"]
    mux, dmx, nx = k * p["mu_x"], k * p["mu_x_sensitivity"], p["mu_x_load_rating"] * G
    muy, dmy, ny = k * p["mu_y"], k * p["mu_y_sensitivity"], p["mu_y_load_rating"] * G
    f_drive, f_aero, wheels = p["drive"] if mode == 1 else (1.0, 1.0, 4.0)
    ax_max = mode * (v_next_max**2 - v * v) / (2 * dx)
    ax_drag = (drag + rolling + wx) / m
    ax_needed = ax_max - ax_drag
    ay = v * v * r + G * math.sin(bank)
    if ay != 0:
        ay_max = (math.copysign(1.0, ay) * (muy + dmy * (ny - fz / 4)) * fz + wy) / m
        ratio = ay / ay_max
        ellipse = 0.0 if abs(ratio) >= 1 else math.sqrt(1 - ratio * ratio)
    else:
        ellipse = 1.0
    if ax_needed >= 0:
        wd = (f_drive * wz - f_aero * downforce) / wheels
        ax_tyre = (mux + dmx * (nx - wd)) * wd * wheels / m * ellipse
        ax_power = p["power_factor"] * _force(speed_grid, force_grid, v) / m
        demand = min(ax_tyre, ax_needed)
        tps = min(max(demand / ax_power, 0.0), 1.0) if ax_power > 0 else (1.0 if demand > 0 else 0.0)
        ax_com = tps * ax_power
    else:
        ax_tyre = -(mux + dmx * (nx - fz / 4)) * fz / m * ellipse
        ax_com = max(ax_tyre, ax_needed)
    v2 = v * v + 2 * mode * (ax_com + ax_drag) * dx
    return math.sqrt(v2) if v2 > 0 else 0.0


def lap(vehicle, track, envelope, speed_grid, force_grid, apex):
    """Speeds (m/s) and lap time (s) of a closed or open track with Python loops over the mesh."""
    p = _params(vehicle)
    n = len(envelope)
    dx = np.asarray(track.dx, float)
    r = np.asarray(track.curvature, float)
    grade = np.asarray(track.inclination, float)
    bank = np.asarray(track.banking, float)
    grip = np.asarray(track.grip, float)
    sg, fg = np.asarray(speed_grid, float), np.asarray(force_grid, float)
    vmax = np.asarray(envelope, float)
    apex = np.asarray(apex, bool)

    def run(order, nxt, v, mode):
        out = np.empty(n)
        for i in range(n):
            j, k = order[i], nxt[i]
            out[j] = v
            v_next = _step(p, sg, fg, v, dx[j], r[j], grade[j], bank[j], grip[j], vmax[k], mode)
            v_next = min(v_next, vmax[k])
            if apex[j]:
                v_next = min(v_next, vmax[j])
            v = v_next
        return out

    idx = np.arange(n)
    if track.closed:
        s = int(np.argmin(vmax))
        fwd = run((s + idx) % n, (s + idx + 1) % n, vmax[s], 1)
        bwd = run((s - idx) % n, (s - idx - 1) % n, vmax[s], -1)
    else:
        fwd = run(idx, np.minimum(idx + 1, n - 1), 0.0, 1)
        bwd = run(n - 1 - idx, np.maximum(n - 2 - idx, 0), vmax[-1], -1)
    v = np.minimum(fwd, bwd)
    seg = dx / np.where(v > 0, v, np.nan)
    if not track.closed:
        seg[0] = seg[1]
    return v, float(np.sum(seg))
