"""Cornering envelope: the maximum steady speed at every mesh point (OpenLAP's `vehicle_model_lat`)."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._forces import (
    brake_pressure_per_force,
    braking_limit,
    drive_factors,
    friction,
    lateral_limit,
    point_loads,
    traction_limit,
)
from ._numerics import G, safe_div, safe_sqrt
from ._powertrain import TractiveTable, engine_force
from ._track import Track
from ._vehicle import Vehicle

DRAG_COMPENSATION_STEP = 1e-3  # m/s, OpenLAP's speed decrement per drag-compensation iteration
DRAG_COMPENSATION_MAX_ITERATIONS = 200  # safety bound; the reference cars and tracks need at most 11
DRAG_COMPENSATION_REPLAY = 12  # steps replayed with gradients (exact derivative up to this many)
BALANCE_TOLERANCE = 1e-12  # relative; an exact grip balance is not "short of grip" because of round-off


class Envelope(NamedTuple):
    """Cornering envelope per mesh point.

    Attributes:
      speed: Maximum steady cornering speed, m/s.
      throttle: Throttle (0..1) needed to hold that speed against drag.
      brake_pressure: Brake pressure needed to hold it downhill, Pa.
      converged: False where the drag-compensation loop stopped at its iteration bound.
    """

    speed: jnp.ndarray
    throttle: jnp.ndarray
    brake_pressure: jnp.ndarray
    converged: jnp.ndarray


def _steady_corner_speed(vehicle: Vehicle, track: Track, top_speed):
    """Solve the quadratic in v^2 that balances lateral grip (with downforce) and centripetal force, m/s."""
    f = friction(vehicle, track.grip)
    loads = point_loads(vehicle, 0.0, track.inclination, track.banking)
    r = track.curvature
    s = jnp.sign(r)
    d = -point_loads(vehicle, 1.0, 0.0, 0.0).downforce  # N per (m/s)^2 of downforce, > 0 for downforce
    wz = loads.wz
    k = f.dmy / 4
    a = -s * k * d**2
    b = s * (f.muy * d + f.dmy * f.ny * d - 2 * k * wz * d) - vehicle.mass * r
    c = s * (f.muy * wz + f.dmy * f.ny * wz - k * wz**2) + loads.wy
    disc = b**2 - 4 * a * c
    sq = safe_sqrt(disc)
    linear = safe_div(-c, b, -1.0)
    root_plus = safe_div(-b + sq, 2 * a, -1.0)
    root_minus = safe_div(-b - sq, 2 * a, -1.0)
    quadratic = jnp.where(root_plus >= 0, root_plus, root_minus)
    v2 = jnp.where(a == 0, linear, jnp.where(disc >= 0, quadratic, -1.0))
    # No non-negative root: grip grows faster than the need (downforce), so only the top speed limits.
    v = jnp.where(v2 >= 0, safe_sqrt(v2), top_speed)
    return jnp.where(r == 0, top_speed, jnp.minimum(v, top_speed))


def cornering_envelope(vehicle: Vehicle, track: Track, table: TractiveTable, top_speed) -> Envelope:
    """Maximum cornering speed at each mesh point, with OpenLAP's drag-compensation loop.

    Where drag takes part of the tyres' grip (friction ellipse), OpenLAP lowers the speed step by step to
    sqrt((ay_available - g sin(bank)) / r) - 1 mm/s until the remaining lateral grip suffices. The loop runs as
    a `lax.while_loop` (no gradient) that counts each point's steps; each point's last
    `DRAG_COMPENSATION_REPLAY` steps are then replayed in a fixed-length loop that carries gradients, so
    `jax.grad` gives the derivative of the computed speed itself (what finite differences see). A point that
    took more steps starts its replay from the implicit derivative of the grip balance, a close approximation.
    """
    r = track.curvature
    bank = track.banking
    f = friction(vehicle, track.grip)
    m = vehicle.mass
    factors = drive_factors(vehicle)
    s = jnp.sign(r)
    corner = r != 0
    g_sin_bank = G * jnp.sin(bank)

    def available_ay(v):
        """Lateral acceleration left after holding speed against drag (m/s^2), and the drag deceleration."""
        loads = point_loads(vehicle, v, track.inclination, bank)
        ax_drag = loads.resistance / m
        ay_max = lateral_limit(f, loads, s, m, include_banking=False)
        ax_tyre = jnp.where(ax_drag <= 0, traction_limit(f, loads, m, factors), braking_limit(f, loads, m))
        return ay_max * safe_sqrt(1 - safe_div(ax_drag, ax_tyre) ** 2), ay_max, ax_drag, loads

    def short_of_grip(v, ay):
        return corner & (safe_div(ay, v**2 * r + g_sin_bank, 1.0) < 1 - BALANCE_TOLERANCE)

    def lowered(v, ay):
        """One OpenLAP drag-compensation step: the speed the available grip holds, less 1 mm/s."""
        return safe_sqrt(safe_div(ay - g_sin_bank, r)) - DRAG_COMPENSATION_STEP

    def cond(state):
        i, _, _, short, _ = state
        return (i < DRAG_COMPENSATION_MAX_ITERATIONS) & jnp.any(short)

    def body(state):
        i, v, ay, short, count = state
        v = jnp.where(short, lowered(v, ay), v)
        ay = available_ay(v)[0]
        return i + 1, v, ay, short_of_grip(v, ay), count + short

    v0 = _steady_corner_speed(vehicle, track, top_speed)
    v_start = jax.lax.stop_gradient(v0)
    ay_start = available_ay(v_start)[0]
    count = jnp.zeros(v_start.shape, jnp.int32)
    _, _, _, short, count = jax.lax.while_loop(
        cond, body, (0, v_start, ay_start, short_of_grip(v_start, ay_start), count)
    )

    # Replay each point's last DRAG_COMPENSATION_REPLAY steps with gradients, so that the derivative is that of
    # the loop itself. Points that took more steps are first advanced (without gradient) to where their replay
    # starts, and that speed is given the implicit derivative of the grip balance, which the iterates approach.
    count = jax.lax.stop_gradient(count)
    skip = jnp.maximum(count - DRAG_COMPENSATION_REPLAY, 0)

    def advance(state):
        i, v = state
        return i + 1, jnp.where(i < skip, lowered(v, available_ay(v)[0]), v)

    _, v_skipped = jax.lax.while_loop(lambda st: jnp.any(st[0] < skip), advance, (0, v_start))
    v_skipped = jax.lax.stop_gradient(v_skipped)

    def balance(v):
        return available_ay(v)[0] - (v**2 * r + g_sin_bank)

    value, slope = jax.jvp(balance, (v_skipped,), (jnp.ones_like(v_skipped),))
    slope = jax.lax.stop_gradient(jnp.where(slope != 0, slope, 1.0))
    v_first = jnp.where(skip > 0, v_skipped - (value - jax.lax.stop_gradient(value)) / slope, v0)
    first_step = DRAG_COMPENSATION_REPLAY - jnp.minimum(count, DRAG_COMPENSATION_REPLAY)

    def replay(j, v):
        return jnp.where(j >= first_step, lowered(v, available_ay(v)[0]), v)

    v = jax.lax.fori_loop(0, DRAG_COMPENSATION_REPLAY, replay, v_first)

    ay, ay_max, ax_drag, loads = available_ay(v)
    ay_needed = v**2 * r + g_sin_bank
    ellipse = safe_sqrt(1 - safe_div(ay_needed, ay_max) ** 2)
    ax_acc = traction_limit(f, loads, m, factors)
    power = engine_force(vehicle, table, v) / m
    throttle = jnp.clip(safe_div(jnp.minimum(-ax_drag, ax_acc * ellipse), power, 1.0), 0.0, 1.0)
    brake = jnp.maximum(jnp.maximum(ax_drag, -braking_limit(f, loads, m) * ellipse) * m, 0.0)
    uphill_or_flat = ax_drag <= 0
    throttle = jnp.where(corner, jnp.where(uphill_or_flat, throttle, 0.0), 1.0)
    brake = jnp.where(corner & ~uphill_or_flat, brake * brake_pressure_per_force(vehicle), 0.0)
    return Envelope(v, throttle, brake, ~short)
