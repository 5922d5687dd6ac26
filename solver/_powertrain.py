"""Powertrain: tractive force envelope from the torque curve, ratios and efficiencies (OpenVEHICLE's model).

Everything is written in `jax.numpy` as a function of the vehicle's leaves, so it can be differentiated with
respect to ratios, efficiencies and the torque curve. The ideal gear choice (maximum force over gears) lives in
one place, `best_gear`.

`smoothing` (m/s of road speed, static, default 0 = OpenVEHICLE's exact, piecewise model) rounds what makes the
force curve piecewise, each over that width of speed, for gradient-based optimisation (`gear_forces`,
`best_gear`, `tractive_table`).
"""

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._numerics import interp_zero_outside, safe_div, safe_sqrt
from ._vehicle import Vehicle

SPEED_STEP = 0.5 / 3.6  # m/s, OpenVEHICLE's nominal speed-grid step (0.5 km/h)


class GearCurves(NamedTuple):
    """Vehicle speed and wheel force along the torque curve, per gear (shape (n_gears, n_curve)).

    Attributes:
      speed: Vehicle speed at each torque-curve point in each gear, m/s.
      force: Tractive force at the contact patch, N (before `power_factor`).
    """

    speed: Float[Array, "n_gears n_curve"]
    force: Float[Array, "n_gears n_curve"]


class TractiveTable(NamedTuple):
    """OpenVEHICLE's tractive-force table on its speed grid (v = 0 first).

    Attributes:
      speed: Speed grid, m/s, shape (m,).
      force: Best-gear tractive force without `power_factor`, N.
      gear: Best gear (1-based) at each speed.
      rounding: None for OpenVEHICLE's linear interpolation; with smoothing, the half-width (m/s) over which
        `table_interp` rounds the interpolant's corner at each table speed.
    """

    speed: Float[Array, " m"]
    force: Float[Array, " m"]
    gear: Int[Array, " m"]
    rounding: Float[Array, ""] | None = None


def overall_ratios(vehicle: Vehicle) -> Float[Array, " n_gears"]:
    """Engine-to-wheel reduction in each gear (primary x gear x final), -."""
    return vehicle.primary_drive * vehicle.gear_ratios * vehicle.final_drive


def driveline_efficiency(vehicle: Vehicle) -> Float[Array, ""]:
    """Product of primary, gearbox and final drive efficiencies, -."""
    return vehicle.primary_efficiency * vehicle.gearbox_efficiency * vehicle.final_efficiency


def gear_curves(vehicle: Vehicle) -> GearCurves:
    """Vehicle speed (m/s) and tractive force (N) at every torque-curve point in every gear."""
    ratio = overall_ratios(vehicle)[:, None]
    speed = vehicle.engine_speed[None, :] / ratio * vehicle.tyre_radius
    force = vehicle.engine_torque[None, :] * ratio * driveline_efficiency(vehicle) / vehicle.tyre_radius
    return GearCurves(speed, force)


def rev_limited_top_speed(vehicle: Vehicle) -> Float[Array, ""]:
    """Highest speed of the torque curve in top gear (OpenLAP's `veh.v_max`), m/s; computed with NumPy (nothing
    compiles) for a vehicle of NumPy arrays."""
    return gear_curves(vehicle).speed.max()


def check_smoothing(smoothing: float) -> float:
    """`smoothing` as a float, m/s; ValueError unless it is a finite number >= 0 (static, never traced)."""
    value = float(smoothing)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"smoothing must be a finite speed >= 0 m/s (0: the exact model), got {smoothing!r}")
    return value


def _rounded_ramp(u, half_width):
    """max(u, 0) averaged over [u - h, u + h], h = `half_width` >= 0: the quadratic (u + h)^2 / (4 h) for
    |u| < h, exact outside (C1 in u and h; finite gradients at h = 0)."""
    inside = jnp.abs(u) < half_width
    h = jnp.where(inside, half_width, 1.0)
    return jnp.where(inside, (u + h) ** 2 / (4 * h), jnp.maximum(u, 0.0))


def _taper(distance, width: float):
    """C1 smoothstep 3u^2 - 2u^3 of u = distance / width clipped to [0, 1]: 0 at the end, 1 from `width` in."""
    u = jnp.clip(distance / width, 0.0, 1.0)
    return u**2 * (3 - 2 * u)


def _smooth_gear_force(speed, knots, force, smoothing: float, taper_low: bool, taper_high: bool):
    """One gear's force (N) at `speed` (m/s) with its torque-curve corners rounded and its ends tapered.

    The piecewise-linear force through (`knots`, `force`) is written as a line plus one ramp max(v - x_i, 0) per
    interior knot, each averaged over +-smoothing/2 (`_rounded_ramp`). Outside the gear's speed range the force
    is 0 as before; with `taper_high` (`taper_low`) it falls to 0 over the last (first) `smoothing` m/s of the
    range (`_taper`).
    """
    slope = jnp.diff(force) / jnp.diff(knots)
    v = speed[..., None]
    ramps = jnp.sum(jnp.diff(slope) * _rounded_ramp(v - knots[1:-1], smoothing / 2), axis=-1)
    curve = force[0] + slope[0] * (speed - knots[0]) + ramps
    if taper_high:
        curve = curve * _taper(knots[-1] - speed, smoothing)
    if taper_low:
        curve = curve * _taper(speed - knots[0], smoothing)
    return jnp.where((speed >= knots[0]) & (speed <= knots[-1]), curve, 0.0)


def gear_forces(curves: GearCurves, speed: Float[Array, "..."], smoothing: float = 0.0) -> Float[Array, "n_gears ..."]:
    """Force (N) of every gear at `speed` (m/s), 0 outside each gear's speed range.

    At `smoothing` 0, OpenVEHICLE's linear interpolation of the torque curve in each gear. With `smoothing` s
    (m/s) > 0, each corner of a gear's curve (a torque-curve point) is averaged over +-s/2 of road speed, and the
    force of every gear but the top one tapers to 0 over the last s below its rev-limited speed, where the car
    would shift, that of every gear but the first over the first s above its lowest speed
    (`_smooth_gear_force`); every point further than that from a corner is exact. The top gear's limit is the
    top speed, which the speed passes reach as a cap (a minimum that is already differentiable), and first
    gear's lowest speed is where the table holds the force down to v = 0, so those two ends stay exact.
    """
    if smoothing == 0:
        return jnp.stack([interp_zero_outside(speed, s, f) for s, f in zip(curves.speed, curves.force)])
    top = curves.speed.shape[0] - 1
    return jnp.stack(
        [
            _smooth_gear_force(speed, s, f, smoothing, taper_low=g > 0, taper_high=g < top)
            for g, (s, f) in enumerate(zip(curves.speed, curves.force))
        ]
    )


def _soft_max(per_gear, width):
    """Smooth maximum over axis 0 of the gears' forces (>= 0), N: with M1 >= M2 the two largest,
    M2 + max(M1 - M2, 0) with the ramp rounded over +-w, w = width M2 / (M2 + width) (`_rounded_ramp`; w -> 0
    where the second gear does not pull). Exact wherever the best gear leads the next by w or more, so where only
    one gear pulls; at most width / 4 above the maximum (at a tie); C1 except where a third gear comes within w
    of the best two at once."""
    if per_gear.shape[0] == 1:
        return per_gear[0]
    second, first = jnp.sort(per_gear, axis=0)[-2:]
    return second + _rounded_ramp(first - second, width * second / (second + width))


def shift_blend_width(curves: GearCurves, smoothing: float):
    """Force width of the smooth gear choice, N: `smoothing` (m/s) times the peak tractive force over the
    rev-limited top speed (N per m/s), so a shift where the two gears' forces cross at that relative slope is
    blended over +-`smoothing` of road speed."""
    return smoothing * jnp.max(curves.force) / jnp.max(curves.speed)


def best_gear(
    curves: GearCurves, speed: Float[Array, "..."], smoothing: float = 0.0
) -> tuple[Float[Array, "..."], Int[Array, "..."]]:
    """Ideal gear choice: the maximum force over gears at each speed, 0 outside a gear's speed range.

    Returns the force (N) and the 1-based gear (the lowest gear wins a tie). With `smoothing` (m/s) > 0, the
    smoothed gear forces (`gear_forces`) and a smooth maximum of the two best (`_soft_max`, blend width
    `shift_blend_width`); the gear is still the one with the largest (smoothed) force.
    """
    per_gear = gear_forces(curves, speed, smoothing)
    gear = jnp.argmax(per_gear, axis=0) + 1
    if smoothing == 0:
        return jnp.max(per_gear, axis=0), gear
    return _soft_max(per_gear, shift_blend_width(curves, smoothing)), gear


def tractive_table(vehicle: Vehicle, smoothing: float = 0.0) -> TractiveTable:
    """OpenVEHICLE's tractive-force table: v = 0, then `speed_grid_points` speeds from v_min to v_max.

    The grid length is the vehicle's static `speed_grid_points`; its end points follow the leaves, so changing
    a ratio moves the grid without changing shapes. `smoothing` (m/s, static): see `best_gear`; 0 is exact.
    With smoothing, the table's own corners (its linear pieces meet at every table speed, which move with the
    ratios) are rounded too, over +-min(smoothing, grid step) / 2 (`table_interp`).
    """
    smoothing = check_smoothing(smoothing)
    curves = gear_curves(vehicle)
    grid = jnp.linspace(jnp.min(curves.speed), jnp.max(curves.speed), vehicle.speed_grid_points)
    force, gear = best_gear(curves, grid, smoothing)
    zero = jnp.zeros((1,), grid.dtype)
    rounding = None if smoothing == 0 else jnp.minimum(smoothing, grid[1] - grid[0]) / 2
    return TractiveTable(
        jnp.concatenate([zero, grid]),
        jnp.concatenate([force[:1], force]),
        jnp.concatenate([gear[:1], gear]),
        rounding,
    )


def table_interp(table: TractiveTable, values, speed, extrapolate: bool = False):
    """Linear interpolation of `values` (one per table speed) at `speed` (m/s).

    Uses the grid's structure (v = 0, then a uniform grid) to find the interval directly instead of searching,
    which keeps the per-step cost of the speed passes low. Beyond the grid: 0, or linear extrapolation. With
    the table's `rounding` (smoothing), the corner at each table speed between the first and the last is
    averaged over +-rounding (`_rounded_ramp`, at most half a grid step, so only the nearest one counts): C1.
    """
    n = table.speed.shape[0]
    v_lo, v_hi = table.speed[1], table.speed[-1]
    h = (v_hi - v_lo) / (n - 2)
    k = jnp.where(speed < v_lo, 0, jnp.floor((speed - v_lo) / h).astype(int) + 1)
    k = jnp.clip(k, 0, n - 2)
    x0, x1 = table.speed[k], table.speed[k + 1]
    w = (speed - x0) / (x1 - x0)
    y = values[k] + w * (values[k + 1] - values[k])
    if table.rounding is not None:
        j = jnp.clip(jnp.where(w < 0.5, k, k + 1), 1, n - 2)  # nearest interior table speed
        xj = table.speed[j]
        turn = (values[j + 1] - values[j]) / (table.speed[j + 1] - xj) - (values[j] - values[j - 1]) / (
            xj - table.speed[j - 1]
        )
        d = speed - xj
        y = y + turn * (_rounded_ramp(d, table.rounding) - jnp.maximum(d, 0.0))
    if extrapolate:
        return y
    return jnp.where((speed < 0) | (speed > v_hi), 0.0, y)


def engine_force(vehicle: Vehicle, table: TractiveTable, speed: Float[Array, "..."]) -> Float[Array, "..."]:
    """Available tractive force at `speed` (m/s), N, including `power_factor`; 0 beyond the grid."""
    return vehicle.power_factor * table_interp(table, table.force, speed)


def sustained_speed(vehicle: Vehicle, table: TractiveTable, resistance_0, resistance_v2) -> Float[Array, "..."]:
    """The lowest speed (m/s) at which the engine force no longer beats the resistance `r0 + r2 v^2` (N).

    The speed a car accelerating from rest cannot pass: 0 if it cannot move off, the rev limit (the table's last
    speed, beyond which the engine gives no force) if the force stays ahead. `resistance_0` (N, negative when it
    slows the car) may vary per point; `resistance_v2` (N s^2/m^2) is one number. On each table interval the
    engine force is linear, so the crossing is the exact root of a quadratic (and differentiable). The first
    interval whose end is behind is found from the running minimum of the net force at the table speeds; with
    `resistance_v2 < 0` (drag beats rolling resistance, always unless the car has lift) the net force is concave
    on each interval, so it cannot dip below zero between two table speeds where it is ahead.
    """
    speed = table.speed
    force = vehicle.power_factor * table.force
    net = force + resistance_v2 * speed**2  # N, without resistance_0
    # Non-decreasing; only the index below depends on it (no gradient: its JVP would be an associative scan).
    behind = -jax.lax.cummin(jax.lax.stop_gradient(net))
    threshold = -jnp.asarray(resistance_0)
    # First table speed where net + r0 <= 0, by comparing with every table speed: one fused kernel, where a binary
    # search is a loop of several kernels per step.
    k = jnp.searchsorted(behind, -threshold, side="left", method="compare_all")
    n = speed.shape[0]
    k1 = jnp.clip(k, 1, n - 1)
    v0, v1 = speed[k1 - 1], speed[k1]
    slope = safe_div(force[k1] - force[k1 - 1], v1 - v0)
    # net + r0 on the interval, in w = v - v0: a w^2 + b w + c with c > 0 and a root in [0, v1 - v0].
    a = resistance_v2
    b = 2 * resistance_v2 * v0 + slope
    c = net[k1 - 1] + resistance_0
    den = -b + safe_sqrt(b**2 - 4 * a * c)
    w = jnp.clip(safe_div(2 * c, den, v1 - v0), 0.0, v1 - v0)
    return jnp.where(k == 0, 0.0, jnp.where(k >= n, speed[-1], v0 + w))


def engine_state(vehicle: Vehicle, table: TractiveTable):
    """Engine speed (rad/s), engine torque (N*m) and engine power (W) along the tractive table."""
    ratio = overall_ratios(vehicle)[table.gear - 1]
    omega = table.speed / vehicle.tyre_radius * ratio
    torque = table.force * vehicle.tyre_radius / ratio / driveline_efficiency(vehicle)
    return omega, torque, torque * omega


SHIFT_BISECTIONS = 48  # halvings of a table step (0.14 m/s) in `upshift_speeds`: well below 1e-12 m/s


@jax.jit
def upshift_speeds(vehicle: Vehicle, table: TractiveTable) -> Float[Array, " n_up"]:
    """Speed (m/s) at which each gear 1..n_gears-1 is left: the ideal up-shift, where a higher gear first pulls at
    least as hard as it (its force is 0 past its rev limit, so the rev limit if that comes first).

    The table brackets it (the last table speed before one whose ideal gear is higher, and that one); bisection
    on the gears' own forces (`gear_forces`) finds it between them, so it moves smoothly with the ratios instead
    of stepping along the table's grid. A gear the table never leaves is left at its rev limit.
    """
    curves = gear_curves(vehicle)
    n_up = vehicle.n_gears - 1
    gear = jnp.arange(1, n_up + 1)
    higher = table.gear[None, :] > gear[:, None]
    k = jnp.argmax(higher, axis=1)
    rev = jnp.max(curves.speed[:-1], axis=1)

    def pulls_higher(speed):
        force = gear_forces(curves, speed)  # (n_gears, n_up)
        own = force[gear - 1, jnp.arange(n_up)]
        above = jnp.max(jnp.where(jnp.arange(1, n_up + 2)[:, None] > gear[None, :], force, -jnp.inf), axis=0)
        return above >= own

    def halve(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        up = pulls_higher(mid)
        return jnp.where(up, lo, mid), jnp.where(up, mid, hi)

    bracket = (table.speed[jnp.maximum(k - 1, 0)], table.speed[k])
    _, found = jax.lax.fori_loop(0, SHIFT_BISECTIONS, halve, bracket)
    return jnp.where(jnp.any(higher, axis=1), jnp.minimum(found, rev), rev)


def shift_points(vehicle: Vehicle, table: TractiveTable):
    """Ideal up-shift points (`upshift_speeds`) where the table changes to a higher gear (NumPy values).

    Returns a list of dicts, one per gear change: from/to gear, speed (m/s) and engine speed before/after (rad/s).
    """
    gear = np.asarray(table.gear)
    ratio = np.asarray(overall_ratios(vehicle))
    radius = float(vehicle.tyre_radius)
    shift_at = np.asarray(upshift_speeds(vehicle, table))
    changes = np.nonzero(np.diff(gear) > 0)[0]
    return [
        {
            "from_gear": int(gear[i]),
            "to_gear": int(gear[i + 1]),
            "speed": float(shift_at[gear[i] - 1]),
            "engine_speed_before": float(shift_at[gear[i] - 1] / radius * ratio[gear[i] - 1]),
            "engine_speed_after": float(shift_at[gear[i] - 1] / radius * ratio[gear[i + 1] - 1]),
        }
        for i in changes
    ]


def speed_grid_points(vehicle: Vehicle) -> int:
    """Length of OpenLAP's tractive-force speed grid (without the v = 0 point) for the vehicle's ratios and torque
    curve: floor((v_max - v_min) / SPEED_STEP) over every gear and torque-curve point (eager, in NumPy: a
    reader calls it, and each JAX operation outside `jit` would compile)."""
    speeds = gear_curves(jax.tree.map(np.asarray, vehicle)).speed
    return int(np.floor((speeds.max() - speeds.min()) / SPEED_STEP))
