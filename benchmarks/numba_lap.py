"""A compiled scalar loop of jaxlap's whole lap (OpenLAP's algorithm), in Numba: the speed reference.

The same algorithm as `solver.solve_lap(..., openlap_compat=True)`, one point at a time: the tractive-force table,
the cornering envelope (steady corner speed and OpenLAP's drag-compensation loop), the apexes, the forward and
backward passes with the flat apex, and the lap time. Numba is a benchmark-only dependency (the `bench` extra).

`lap_time(vehicle, track)` takes a `solver.Vehicle` and a `solver.Mesh`; `prepare` does the conversion to plain
arrays once, so the benchmark can time `lap_time_arrays` alone.
"""

import math

import numba
import numpy as np

G = 9.81  # m/s^2, as solver._numerics.G
DRAG_COMPENSATION_STEP = 1e-3  # m/s, as solver._envelope
DRAG_COMPENSATION_MAX_ITERATIONS = 200
BALANCE_TOLERANCE = 1e-12
APEX_RTOL = 1e-12  # as solver._lap._strict_minima

# Indices into the parameter vector.
(M, CL, CD, CR, MUX, DMX, NX, MUY, DMY, NY, F_DRIVE, F_AERO, WHEELS, POWER) = range(14)


def prepare(vehicle, track):
    """Plain float64 arrays of everything the lap needs: (params, gear speeds, gear forces, n_grid, mesh)."""
    grip = float(vehicle.grip_factor)
    q = 0.5 * float(vehicle.air_density) * float(vehicle.frontal_area)
    if vehicle.drive == "RWD":
        drive = (1 - float(vehicle.front_mass_fraction), 1 - float(vehicle.front_aero_fraction), 2.0)
    elif vehicle.drive == "FWD":
        drive = (float(vehicle.front_mass_fraction), float(vehicle.front_aero_fraction), 2.0)
    else:
        drive = (1.0, 1.0, 4.0)
    params = np.array(
        [
            float(vehicle.mass),
            q * float(vehicle.cl_scale) * float(vehicle.cl),
            q * float(vehicle.cd_scale) * float(vehicle.cd),
            float(vehicle.rolling_resistance),
            grip * float(vehicle.mu_x),
            grip * float(vehicle.mu_x_sensitivity),
            float(vehicle.mu_x_load_rating) * G,
            grip * float(vehicle.mu_y),
            grip * float(vehicle.mu_y_sensitivity),
            float(vehicle.mu_y_load_rating) * G,
            *drive,
            float(vehicle.power_factor),
        ]
    )
    ratio = float(vehicle.primary_drive) * np.asarray(vehicle.gear_ratios, float) * float(vehicle.final_drive)
    efficiency = float(vehicle.primary_efficiency) * float(vehicle.gearbox_efficiency) * float(vehicle.final_efficiency)
    radius = float(vehicle.tyre_radius)
    gear_speed = np.asarray(vehicle.engine_speed, float)[None, :] / ratio[:, None] * radius
    gear_force = np.asarray(vehicle.engine_torque, float)[None, :] * ratio[:, None] * efficiency / radius
    mesh = tuple(
        np.ascontiguousarray(np.asarray(getattr(track, name), float))
        for name in ("dx", "curvature", "inclination", "banking", "grip")
    )
    return params, gear_speed, gear_force, int(vehicle.speed_grid_points), mesh, bool(track.closed)


def lap_time(vehicle, track) -> float:
    """Lap time (s) of `vehicle` on `track` (inf if the car cannot complete it)."""
    params, gear_speed, gear_force, n_grid, mesh, closed = prepare(vehicle, track)
    return lap_time_arrays(params, gear_speed, gear_force, n_grid, *mesh, closed)


@numba.njit(cache=True)
def _tractive_table(gear_speed, gear_force, n_grid):
    """OpenVEHICLE's table: v = 0, then n_grid speeds from the lowest to the highest gear speed; best-gear force."""
    lo, hi = gear_speed.min(), gear_speed.max()
    speed = np.empty(n_grid + 1)
    force = np.empty(n_grid + 1)
    speed[0] = 0.0
    for i in range(n_grid):
        v = lo + (hi - lo) * i / (n_grid - 1) if i < n_grid - 1 else hi
        speed[i + 1] = v
        best = -np.inf
        for g in range(gear_speed.shape[0]):
            s = gear_speed[g]
            f = 0.0
            if s[0] <= v <= s[-1]:
                f = np.interp(v, s, gear_force[g])
            best = max(best, f)
        force[i + 1] = best
    force[0] = force[1]
    return speed, force


@numba.njit(inline="always")
def _engine_force(speed, force, v):
    """solver._powertrain.table_interp on the uniform grid (0 beyond it), N."""
    n = speed.shape[0]
    v_lo, v_hi = speed[1], speed[n - 1]
    if v < 0.0 or v > v_hi:
        return 0.0
    if v < v_lo:
        k = 0
    else:
        k = min(int(math.floor((v - v_lo) / ((v_hi - v_lo) / (n - 2)))) + 1, n - 2)
    w = (v - speed[k]) / (speed[k + 1] - speed[k])
    return force[k] + w * (force[k + 1] - force[k])


@numba.njit(inline="always")
def _safe_sqrt(x):
    return math.sqrt(x) if x > 0 else 0.0


@numba.njit(inline="always")
def _traction(p, wz, downforce, f_drive, f_aero, wheels, grip):
    """Driving acceleration limit of the driven wheels, m/s^2."""
    wd = (f_drive * wz - f_aero * downforce) / wheels
    return (grip * p[MUX] + grip * p[DMX] * (p[NX] - wd)) * wd * wheels / p[M]


@numba.njit(inline="always")
def _braking(p, fz, grip):
    """Braking deceleration limit of all four wheels, m/s^2 (< 0)."""
    return -(grip * p[MUX] + grip * p[DMX] * (p[NX] - fz / 4)) * fz / p[M]


@numba.njit(inline="always")
def _available_ay(p, v, r, grade, bank, grip):
    """Lateral acceleration left after holding v against drag (solver._envelope), m/s^2."""
    m = p[M]
    wz = m * G * math.cos(bank) * math.cos(grade)
    downforce = p[CL] * v * v
    fz = wz - downforce
    ax_drag = (p[CD] * v * v + p[CR] * fz - m * G * math.sin(grade)) / m
    s = 1.0 if r > 0 else -1.0
    ay_max = s * (grip * p[MUY] + grip * p[DMY] * (p[NY] - fz / 4)) * fz / m
    if ax_drag <= 0:
        ax_tyre = _traction(p, wz, downforce, p[F_DRIVE], p[F_AERO], p[WHEELS], grip)
    else:
        ax_tyre = _braking(p, fz, grip)
    ratio = ax_drag / ax_tyre if ax_tyre != 0 else 0.0
    return ay_max * _safe_sqrt(1 - ratio * ratio)


@numba.njit(inline="always")
def _corner_speed(p, r, grade, bank, grip, top_speed):
    """Steady cornering speed with OpenLAP's drag compensation, m/s (top speed on a straight)."""
    if r == 0:
        return top_speed
    m = p[M]
    s = 1.0 if r > 0 else -1.0
    muy, dmy, ny = grip * p[MUY], grip * p[DMY], p[NY]
    wz = m * G * math.cos(bank) * math.cos(grade)
    wy = -m * G * math.sin(bank)
    d = -p[CL]
    k = dmy / 4
    a = -s * k * d * d
    b = s * (muy * d + dmy * ny * d - 2 * k * wz * d) - m * r
    c = s * (muy * wz + dmy * ny * wz - k * wz * wz) + wy
    disc = b * b - 4 * a * c
    if a == 0:
        v2 = -c / b if b != 0 else -1.0
    elif disc >= 0:
        sq = _safe_sqrt(disc)
        v2 = (-b + sq) / (2 * a)
        if v2 < 0:
            v2 = (-b - sq) / (2 * a)
    else:
        v2 = -1.0
    v = min(math.sqrt(v2), top_speed) if v2 >= 0 else top_speed
    g_sin_bank = G * math.sin(bank)
    for _ in range(DRAG_COMPENSATION_MAX_ITERATIONS):
        ay = _available_ay(p, v, r, grade, bank, grip)
        need = v * v * r + g_sin_bank
        if not (need != 0 and ay / need < 1 - BALANCE_TOLERANCE):
            break
        v = _safe_sqrt((ay - g_sin_bank) / r) - DRAG_COMPENSATION_STEP
    return v


@numba.njit(inline="always")
def _step(p, speed, force, v, dx, r, grade, bank, grip, v_next_max, mode):
    """One march step (solver._passes.step): the uncapped speed at the next point, m/s."""
    m = p[M]
    wz = m * G * math.cos(bank) * math.cos(grade)
    wy = -m * G * math.sin(bank)
    downforce = p[CL] * v * v
    fz = wz - downforce
    ax_drag = (p[CD] * v * v + p[CR] * fz - m * G * math.sin(grade)) / m
    ax_needed = mode * (v_next_max * v_next_max - v * v) / (2 * dx) - ax_drag
    ay = v * v * r + G * math.sin(bank)
    ellipse = 1.0
    if ay != 0:
        s = 1.0 if ay > 0 else -1.0
        ay_max = (s * (grip * p[MUY] + grip * p[DMY] * (p[NY] - fz / 4)) * fz + wy) / m
        ratio = ay / ay_max if ay_max != 0 else 0.0
        ellipse = 0.0 if abs(ratio) > 1 else _safe_sqrt(1 - ratio * ratio)
    if ax_needed >= 0:
        if mode == 1:
            ax_tyre = _traction(p, wz, downforce, p[F_DRIVE], p[F_AERO], p[WHEELS], grip) * ellipse
        else:
            ax_tyre = _traction(p, wz, downforce, 1.0, 1.0, 4.0, grip) * ellipse
        ax_power = p[POWER] * _engine_force(speed, force, v) / m
        demand = min(ax_tyre, ax_needed)
        if ax_power > 0:
            throttle = min(max(demand / ax_power, 0.0), 1.0)
        else:
            throttle = 1.0 if demand > 0 else 0.0
        ax_com = throttle * ax_power
    else:
        ax_com = max(_braking(p, fz, grip) * ellipse, ax_needed)
    return _safe_sqrt(v * v + 2 * mode * (ax_com + ax_drag) * dx)


@numba.njit(inline="always")
def _pass(p, speed, force, dx, r, grade, bank, grip, vmax, apex, start, v, mode, closed, out):
    """One pass from point `start` at speed `v` in direction `mode`, each step capped by the envelope."""
    n = vmax.shape[0]
    for i in range(n):
        j = (start + mode * i) % n
        k = j + mode
        if closed:
            k %= n
        else:
            k = min(max(k, 0), n - 1)
        out[j] = v
        v_next = min(_step(p, speed, force, v, dx[j], r[j], grade[j], bank[j], grip[j], vmax[k], mode), vmax[k])
        if apex[j]:
            v_next = min(v_next, vmax[j])
        v = v_next


@numba.njit(cache=True)
def lap_time_arrays(params, gear_speed, gear_force, n_grid, dx, r, grade, bank, grip, closed):
    """Lap time (s) from the arrays of `prepare`."""
    n = dx.shape[0]
    speed, force = _tractive_table(gear_speed, gear_force, n_grid)
    top_speed = gear_speed.max()
    vmax = np.empty(n)
    for i in range(n):
        vmax[i] = _corner_speed(params, r[i], grade[i], bank[i], grip[i], top_speed)
    # Apexes: strict local minima, values within APEX_RTOL counting as equal (solver._lap._strict_minima).
    apex = np.zeros(n, np.bool_)
    rises_after = False
    for i in range(n - 2, 0, -1):
        tol = APEX_RTOL * abs(vmax[i])
        if abs(vmax[i + 1] - vmax[i]) > tol:
            rises_after = vmax[i + 1] > vmax[i]
        apex[i] = rises_after and vmax[i] < vmax[i - 1] - tol
    fwd = np.empty(n)
    bwd = np.empty(n)
    if closed:
        s = np.argmin(vmax)
        _pass(params, speed, force, dx, r, grade, bank, grip, vmax, apex, s, vmax[s], 1, True, fwd)
        _pass(params, speed, force, dx, r, grade, bank, grip, vmax, apex, s, vmax[s], -1, True, bwd)
    else:
        _pass(params, speed, force, dx, r, grade, bank, grip, vmax, apex, 0, 0.0, 1, False, fwd)
        _pass(params, speed, force, dx, r, grade, bank, grip, vmax, apex, n - 1, vmax[n - 1], -1, False, bwd)
    total = 0.0
    for i in range(n):
        v = min(fwd[i], bwd[i])
        if not v > 0 and (closed or i > 0):
            return np.inf
        if closed or i > 0:
            total += dx[i] / v
    if not closed:
        total += dx[1] / min(fwd[1], bwd[1])  # OpenLAP: the standing-start segment takes the next one's time
    return total
