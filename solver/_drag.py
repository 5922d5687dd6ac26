"""Straight-line acceleration and braking test (OpenLAP's OpenDRAG), as a fixed-step `lax.scan`.

The car starts from rest on a flat road with no bank, accelerates with the gear held and changed at the ideal
up-shift speeds (`upshift_speeds`) (no engine force for `shift_time` after each change), stops accelerating
at the rev limit or when drag-limited, then brakes on all four wheels down to rest. Integration is OpenDRAG's
explicit Euler step: x += v dt + a dt^2 / 2, v += a dt.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._forces import (
    FLAT,
    braking_limit,
    drive_factors,
    friction,
    point_loads,
    resistance_coefficients,
    traction_limit,
    traction_limited_speed,
)
from ._numerics import interp_zero_outside
from ._powertrain import (
    TractiveTable,
    driveline_efficiency,
    overall_ratios,
    sustained_speed,
    tractive_table,
    upshift_speeds,
)
from ._vehicle import Vehicle

DRAG_LIMIT_ACCELERATION = 0.05  # m/s^2, OpenDRAG's "drag limited" threshold on the net acceleration
KPH_100 = 100 / 3.6  # m/s
FSAE_ACCELERATION_DISTANCE = 75.0  # m, FSAE acceleration event length


class DragResult(NamedTuple):
    """Traces (one entry per time step, the initial state first) and key figures of the straight-line test.

    Attributes:
      time: Time, s, shape (n,).
      speed: Speed, m/s.
      distance: Distance from the start, m.
      gear: Gear engaged (1-based).
      acceleration: Longitudinal acceleration applied over the step that starts here, m/s^2.
      braking: True where the car is in its braking phase.
      time_0_100_kph: Time from rest to 100 km/h, s (NaN if not reached).
      time_75m: Time from rest to 75 m, s (FSAE acceleration event); a car whose acceleration ends first (at its
        rev limit) holds that speed to 75 m.
      top_speed: Highest speed reached in the run, m/s.
      drag_limited_top_speed: Speed where the tractive envelope equals drag + rolling resistance, m/s
        (the rev-limited top speed if it never does).
      braking_time: Time from the end of the acceleration phase to rest, s (NaN if the run ends first).
      braking_distance: Distance from the end of the acceleration phase to rest, m (NaN if the run ends
        first).
    """

    time: Float[Array, " n"]
    speed: Float[Array, " n"]
    distance: Float[Array, " n"]
    gear: Int[Array, " n"]
    acceleration: Float[Array, " n"]
    braking: Bool[Array, " n"]
    time_0_100_kph: Float[Array, ""]
    time_75m: Float[Array, ""]
    top_speed: Float[Array, ""]
    drag_limited_top_speed: Float[Array, ""]
    braking_time: Float[Array, ""]
    braking_distance: Float[Array, ""]


def held_gear_force(vehicle: Vehicle, speed, gear):
    """Tractive force (N) in a held `gear` (1-based) at `speed` (m/s), with `power_factor`.

    The torque curve gets a 0 rad/s point (OpenDRAG's prepended 0 rpm, at the first torque) and is 0 beyond
    its highest engine speed.
    """
    ratio = overall_ratios(vehicle)[gear - 1]
    omega = speed / vehicle.tyre_radius * ratio
    curve_speed = jnp.concatenate([jnp.zeros((1,), vehicle.engine_speed.dtype), vehicle.engine_speed])
    curve_torque = jnp.concatenate([vehicle.engine_torque[:1], vehicle.engine_torque])
    torque = interp_zero_outside(omega, curve_speed, curve_torque)
    return vehicle.power_factor * torque * ratio * driveline_efficiency(vehicle) / vehicle.tyre_radius


def _flat_accelerations(vehicle: Vehicle, speed):
    """Traction limit, braking limit and drag + rolling resistance on a flat road at `speed`, m/s^2."""
    loads = point_loads(vehicle, speed, FLAT)
    f = friction(vehicle, 1.0)
    m = vehicle.mass
    return (
        traction_limit(f, loads, m, drive_factors(vehicle)),
        braking_limit(f, loads, m),
        (loads.drag + loads.rolling) / m,
    )


def drag_limited_top_speed(vehicle: Vehicle, table: TractiveTable | None = None) -> Float[Array, ""]:
    """The car's reachable top speed on a flat road, m/s: where the tractive force, capped by traction, no longer
    beats drag + rolling resistance.

    The lower of the engine's crossing (`sustained_speed`, exact on the piecewise-linear tractive table) and the
    driven tyres' (`traction_limited_speed`); the rev-limited top speed if neither comes first, 0 if the car
    cannot move off.
    """
    table = tractive_table(vehicle) if table is None else table
    r0, r2 = resistance_coefficients(vehicle, FLAT)
    engine = sustained_speed(vehicle, table, r0, r2)
    tyres = traction_limited_speed(vehicle, friction(vehicle, 1.0), FLAT, drive_factors(vehicle))
    return jnp.minimum(engine, tyres)


def _first_crossing(time, value, target, valid):
    """Time (s) at which `value` first reaches `target` where `valid`, linearly interpolated; NaN if never."""
    reached = valid & (value >= target)
    k = jnp.argmax(reached)
    k0 = jnp.maximum(k - 1, 0)
    dv = value[k] - value[k0]
    w = jnp.where(dv != 0, (target - value[k0]) / jnp.where(dv != 0, dv, 1.0), 1.0)
    return jnp.where(jnp.any(reached), time[k0] + w * (time[k] - time[k0]), jnp.nan)


def _time_to_distance(time, x, v, accelerating, k_end, distance):
    """Time (s) at which the car first covers `distance` (m) from rest. A car whose acceleration ends sooner (at
    its rev limit, or drag-limited: step `k_end`) holds the speed it ended at, as a driver on the limiter would,
    instead of braking: the event time of a short-geared car. NaN if it covers no distance."""
    reached = _first_crossing(time, x, distance, accelerating)
    held = time[k_end] + (distance - x[k_end]) / jnp.where(v[k_end] > 0, v[k_end], jnp.nan)
    return jnp.where(jnp.isnan(reached) & (x[k_end] < distance), held, reached)


@functools.partial(jax.jit, static_argnames=("dt", "t_max"))
def straight_line(vehicle: Vehicle, *, dt: float = 1e-3, t_max: float = 60.0) -> DragResult:
    """OpenDRAG's straight-line test: full acceleration from rest, then full braking to rest.

    Args:
      vehicle: The car.
      dt: Time step, s (static).
      t_max: Simulated time, s (static); the traces have round(t_max / dt) + 1 entries.

    Returns:
      The traces and key figures, see `DragResult`.
    """
    table = tractive_table(vehicle)
    shift_at = upshift_speeds(vehicle, table)
    v_rev = table.speed[-1]
    shift_steps = jnp.round(vehicle.shift_time / dt)
    n_steps = round(t_max / dt)
    dtype = jnp.result_type(vehicle.engine_torque, vehicle.mass)
    zero = jnp.zeros((), dtype)

    def step(state, _):
        x, v, gear, shift_left, braking, stopped = state
        target = 1 + jnp.sum(v >= shift_at)
        shifting = target > gear
        gear = jnp.maximum(gear, target)
        shift_left = jnp.where(shifting, shift_steps, shift_left)
        traction, brake, resistance = _flat_accelerations(vehicle, v)
        power = jnp.where(shift_left > 0, 0.0, held_gear_force(vehicle, v, gear) / vehicle.mass)
        a_drive = jnp.minimum(power, traction) + resistance
        drag_limited = (shift_left <= 0) & (a_drive <= DRAG_LIMIT_ACCELERATION)
        braking = braking | (v >= v_rev) | drag_limited
        a = jnp.where(stopped, 0.0, jnp.where(braking, brake + resistance, a_drive))
        a = jnp.where(braking, a, jnp.maximum(a, -v / dt))  # resistance slows the car, never reverses it
        v_next = v + a * dt
        halts = braking & ~stopped & (v_next <= 0)
        # The last braking step ends at rest: cover v^2 / (-2 a) instead of overshooting into negative speed.
        dx = jnp.where(halts, v**2 / jnp.where(halts, -2 * a, 1.0), v * dt + 0.5 * a * dt**2)
        x_next = jnp.where(stopped, x, x + dx)
        v_next = jnp.where(halts | stopped, 0.0, v_next)
        new = (x_next, v_next, gear, shift_left - 1, braking, stopped | halts)
        return new, (x, v, gear, a, braking & ~stopped, stopped)

    start_gear = 1 + jnp.sum(shift_at <= 0)  # the gear that pulls best from rest: no shift standing still
    init = (zero, zero, start_gear, zero, jnp.asarray(False), jnp.asarray(False))
    final, (x, v, gear, a, braking, stopped) = jax.lax.scan(step, init, length=n_steps)
    x = jnp.append(x, final[0])
    v = jnp.append(v, final[1])
    gear = jnp.append(gear, final[2])
    a = jnp.append(a, 0.0)
    braking = jnp.append(braking, final[4] & ~final[5])
    stopped = jnp.append(stopped, final[5])
    time = jnp.arange(n_steps + 1, dtype=dtype) * dt

    accelerating = ~braking & ~stopped
    k_brake = jnp.argmax(braking | stopped)
    k_rest = jnp.argmax(stopped)
    came_to_rest = jnp.any(stopped)
    return DragResult(
        time=time,
        speed=v,
        distance=x,
        gear=gear,
        acceleration=a,
        braking=braking,
        time_0_100_kph=_first_crossing(time, v, KPH_100, accelerating),
        time_75m=_time_to_distance(time, x, v, accelerating, k_brake, FSAE_ACCELERATION_DISTANCE),
        top_speed=jnp.max(v),
        drag_limited_top_speed=drag_limited_top_speed(vehicle, table),
        braking_time=jnp.where(came_to_rest, time[k_rest] - time[k_brake], jnp.nan),
        braking_distance=jnp.where(came_to_rest, x[k_rest] - x[k_brake], jnp.nan),
    )
