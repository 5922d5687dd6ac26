"""Cornering envelope: the maximum steady speed at every mesh point (OpenLAP's `vehicle_model_lat`)."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._forces import (
    drive_factors,
    friction,
    lateral_limit,
    point_loads,
    traction_limit,
    braking_limit,
    brake_pressure_per_force,
)
from ._numerics import G, safe_div, safe_sqrt
from ._powertrain import TractiveTable, engine_force
from ._track import Track
from ._vehicle import Vehicle

DRAG_COMPENSATION_STEP = 1e-3  # m/s, OpenLAP's speed decrement per drag-compensation iteration
DRAG_COMPENSATION_ITERATIONS = 64  # fixed count (differentiable); converged points stop changing


class Envelope(NamedTuple):
    """Cornering envelope per mesh point.

    Attributes:
      speed: Maximum steady cornering speed, m/s.
      throttle: Throttle (0..1) needed to hold that speed against drag.
      brake_pressure: Brake pressure needed to hold it downhill, Pa.
      converged: False where the drag-compensation loop had not converged after its fixed iteration count.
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

    The loop lowers the speed until the tyres can also hold it against drag (friction ellipse). It runs a fixed
    number of iterations so that it stays differentiable; points that converge stop changing.
    """
    r = track.curvature
    bank = track.banking
    f = friction(vehicle, track.grip)
    m = vehicle.mass
    beta = brake_pressure_per_force(vehicle)
    factors = drive_factors(vehicle)
    s = jnp.sign(r)
    corner = r != 0

    def evaluate(v):
        loads = point_loads(vehicle, v, track.inclination, bank)
        ax_drag = loads.resistance / m
        ay_max = lateral_limit(f, loads, s, m, include_banking=False)
        ay_needed = v**2 * r + G * jnp.sin(bank)
        # Holding speed needs throttle (ax_drag <= 0) or, downhill, braking.
        ax_acc = traction_limit(f, loads, m, factors)
        ax_dec = braking_limit(f, loads, m)
        ax_tyre = jnp.where(ax_drag <= 0, ax_acc, ax_dec)
        ay = ay_max * safe_sqrt(1 - safe_div(ax_drag, ax_tyre) ** 2)
        ellipse = safe_sqrt(1 - safe_div(ay_needed, ay_max) ** 2)
        power = engine_force(vehicle, table, v) / m
        throttle = jnp.clip(safe_div(jnp.minimum(-ax_drag, ax_acc * ellipse), power, 1.0), 0.0, 1.0)
        brake = jnp.maximum(jnp.maximum(ax_drag, -ax_dec * ellipse) * m, 0.0) * beta
        throttle = jnp.where(ax_drag <= 0, throttle, 0.0)
        brake = jnp.where(ax_drag <= 0, 0.0, brake)
        short = corner & (safe_div(ay, ay_needed, 1.0) < 1)
        return ay, throttle, brake, short

    def body(_, state):
        v, _converged = state
        ay, _, _, short = evaluate(v)
        v_new = safe_sqrt(safe_div(ay - G * jnp.sin(bank), r)) - DRAG_COMPENSATION_STEP
        return jnp.where(short, v_new, v), ~short

    v0 = _steady_corner_speed(vehicle, track, top_speed)
    v, _ = jax.lax.fori_loop(0, DRAG_COMPENSATION_ITERATIONS, body, (v0, jnp.zeros(r.shape, bool)))
    _, throttle, brake, short = evaluate(v)
    throttle = jnp.where(corner, throttle, 1.0)
    brake = jnp.where(corner, brake, 0.0)
    return Envelope(v, throttle, brake, ~short)
