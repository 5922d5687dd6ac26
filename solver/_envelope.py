"""Cornering envelope: the maximum steady speed at every mesh point (OpenLAP's `vehicle_model_lat`)."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._forces import (
    brake_pressure_per_force,
    braking_limit,
    drive_factors,
    friction,
    friction_ellipse,
    lateral_limit,
    point_loads,
    resistance_coefficients,
    traction_limit,
)
from ._numerics import G, safe_div, safe_sqrt
from ._powertrain import TractiveTable, engine_force, sustained_speed
from ._track import Track
from ._vehicle import Vehicle

DRAG_COMPENSATION_STEP = 1e-3  # m/s, OpenLAP's speed decrement per drag-compensation iteration
DRAG_COMPENSATION_MAX_ITERATIONS = 200  # bound of OpenLAP's loop; the reference cars and tracks need at most 11
DRAG_COMPENSATION_REPLAY = 12  # steps replayed with gradients (exact derivative up to this many)
DRAG_COMPENSATION_SLACK = 1e-2  # m/s; OpenLAP's loop ending further below the grip balance has overshot
BISECTION_STEPS = 64  # halvings of the grip-balance bracket: below float64 resolution for any speed
BALANCE_TOLERANCE = 1e-12  # relative; an exact grip balance is not "short of grip" because of round-off


class Envelope(NamedTuple):
    """Cornering envelope per mesh point.

    Attributes:
      speed: Maximum steady cornering speed, m/s.
      throttle: Throttle (0..1) needed to hold that speed against drag.
      brake_pressure: Brake pressure needed to hold it downhill, Pa.
      converged: True where the speed is one the grip holds (False would make the lap fail).
      power_limited: True at corner points whose grip-limited speed is above the car's reachable speed, so the
        envelope starts from that instead (OpenLAP's quirk 10; always False with `openlap_compat`).
      bisected: True where OpenLAP's drag-compensation loop overshot (ended more than `DRAG_COMPENSATION_SLACK`
        below the grip balance; not with `openlap_compat`), was undefined (drag beyond the grip) or did not
        converge, so the balance was solved by bisection instead.
    """

    speed: jnp.ndarray
    throttle: jnp.ndarray
    brake_pressure: jnp.ndarray
    converged: jnp.ndarray
    power_limited: jnp.ndarray
    bisected: jnp.ndarray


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
    # OpenLAP's roots (-b +- sq) / (2 a), written as 2 c / (-b -+ sq): no cancellation when a is tiny (a car
    # with almost no downforce), where the root that matters tends to the linear one, -c / b.
    root_plus = safe_div(2 * c, -b - sq, -1.0)
    root_minus = safe_div(2 * c, -b + sq, -1.0)
    quadratic = jnp.where(root_plus >= 0, root_plus, root_minus)
    v2 = jnp.where(a == 0, linear, jnp.where(disc >= 0, quadratic, -1.0))
    # No non-negative root: grip grows faster than the need (downforce), so only the top speed limits.
    v = jnp.where(v2 >= 0, safe_sqrt(v2), top_speed)
    return jnp.where(r == 0, top_speed, jnp.minimum(v, top_speed))


def cornering_envelope(
    vehicle: Vehicle, track: Track, table: TractiveTable, top_speed, *, openlap_compat: bool = False
) -> Envelope:
    """Maximum cornering speed at each mesh point, with OpenLAP's drag-compensation loop.

    The start is the speed at which lateral grip alone balances the corner (capped at `top_speed`, m/s).
    OpenLAP never limits corner speed by power (its quirk 10), so a car can be sent into a fast corner at a speed
    it cannot reach (the closed lap starts at the slowest envelope point, at envelope speed). Unless
    `openlap_compat` (static), a corner point's start is also capped at the car's reachable speed: the highest
    speed at which the engine still beats drag, rolling resistance and grade at some point of the track
    (`sustained_speed`, the maximum over the track, so a car that carries speed from a downhill into an uphill
    corner keeps it). No speed above it can be reached from below, so the cap never removes a speed the passes
    can reach. Straight points (r = 0) keep `top_speed`; the passes limit the speed there.

    Where drag takes part of the grip (friction ellipse), OpenLAP lowers the speed step by step to
    sqrt((ay_available - g sin(bank)) / r) - 1 mm/s until the remaining lateral grip suffices. The tractive force
    left after the lateral load therefore holds the speed against drag at the result. The loop runs as a
    `lax.while_loop` (no gradient) that counts each point's steps; each point's last `DRAG_COMPENSATION_REPLAY`
    steps are then replayed in a fixed-length loop that carries gradients, so `jax.grad` gives the derivative of
    the computed speed itself (what finite differences see). A point that took more steps starts its replay from
    the implicit derivative of the grip balance, a close approximation.

    OpenLAP's step is a fixed-point iteration that overshoots where the available grip falls steeply with speed
    (drag taking much of the tyres' grip without downforce to help): its first step can land far below the grip
    balance, where the loop stops. Where drag exceeds the grip (a tall gear on a car whose rev-limited top speed
    is far above its reachable one) the ellipse is undefined (complex numbers in OpenLAP) and the step falls to
    -1 mm/s. So where grip still holds `DRAG_COMPENSATION_SLACK` above the loop's result (or the loop did not
    converge within `DRAG_COMPENSATION_MAX_ITERATIONS`), the envelope is instead the highest speed below the
    start that the grip balances, found by bisection, less the slack (continuous with the loop's result), and
    differentiated through the implicit function theorem (exact at the root); such points are reported in
    `bisected`. With `openlap_compat` only undefined and unconverged points are, an overshoot is OpenLAP's
    answer. The reference cases have none in the default mode, and no bisection step runs when no point needs
    it.
    """
    r = track.curvature
    bank = track.banking
    f = friction(vehicle, track.grip)
    m = vehicle.mass
    factors = drive_factors(vehicle)
    s = jnp.sign(r)
    corner = r != 0
    g_sin_bank = G * jnp.sin(bank)

    def ellipse_terms(v):
        """Loads, drag deceleration, lateral limit and the ellipse argument 1 - (ax_drag / ax_tyre)^2."""
        loads = point_loads(vehicle, v, track.inclination, bank)
        ax_drag = loads.resistance / m
        ay_max = lateral_limit(f, loads, s, m, include_banking=False)
        ax_tyre = jnp.where(ax_drag <= 0, traction_limit(f, loads, m, factors), braking_limit(f, loads, m))
        return loads, ax_drag, ay_max, 1 - safe_div(ax_drag, ax_tyre) ** 2

    def available_ay(v):
        """Lateral acceleration left after holding speed against drag, m/s^2 (0 where drag exceeds the grip)."""
        _, _, ay_max, arg = ellipse_terms(v)
        return ay_max * safe_sqrt(arg)

    def short_of_grip(v, ay, tolerance=BALANCE_TOLERANCE):
        return corner & (safe_div(ay, v**2 * r + g_sin_bank, 1.0) < 1 - tolerance)

    def lowered(v, ay):
        """One OpenLAP drag-compensation step: the speed the available grip holds, less 1 mm/s."""
        return safe_sqrt(safe_div(ay - g_sin_bank, r)) - DRAG_COMPENSATION_STEP

    v_lateral = _steady_corner_speed(vehicle, track, top_speed)
    if openlap_compat:
        power_limited = jnp.zeros(r.shape, bool)
        v0 = v_lateral
    else:
        r0, r2 = resistance_coefficients(vehicle, track.inclination, bank)
        v_reachable = jnp.max(sustained_speed(vehicle, table, r0, r2))
        power_limited = corner & (v_reachable < v_lateral)
        v0 = jnp.where(power_limited, v_reachable, v_lateral)

    def grip_at(v):
        """Available lateral acceleration (m/s^2) and whether the ellipse is undefined (drag beyond the grip)."""
        _, _, ay_max, arg = ellipse_terms(v)
        return ay_max * safe_sqrt(arg), arg < 0

    def cond(state):
        i, _, _, short, _, _, _ = state
        return (i < DRAG_COMPENSATION_MAX_ITERATIONS) & jnp.any(short)

    def body(state):
        i, v, ay, short, count, beyond, undefined = state
        undefined = undefined | (short & beyond)
        v = jnp.where(short, lowered(v, ay), v)
        ay, beyond = grip_at(v)
        return i + 1, v, ay, short_of_grip(v, ay), count + short, beyond, undefined

    v_start = jax.lax.stop_gradient(v0)
    ay_start, beyond = grip_at(v_start)
    count = jnp.zeros(v_start.shape, jnp.int32)
    start = (0, v_start, ay_start, short_of_grip(v_start, ay_start), count, beyond, jnp.zeros(v_start.shape, bool))
    _, v_loop, _, short, count, _, undefined = jax.lax.while_loop(cond, body, start)
    above = v_loop + DRAG_COMPENSATION_SLACK
    overshot = (count > 0) & ~short & (above < v_start) & ~short_of_grip(above, available_ay(above))
    # OpenLAP's behaviour is kept wherever it is defined, overshoot included.
    bisected = short | (undefined if openlap_compat else overshot)

    # Bisection for those points: the highest speed below the start whose grip balance holds (above the loop's
    # result plus the slack where it overshot). It runs no step when no point needs it (most laps).
    def bisect(state):
        i, lo, hi = state
        mid = 0.5 * (lo + hi)
        mid_short = short_of_grip(mid, available_ay(mid), tolerance=0.0)  # strict: round-off cannot undo it
        return i + 1, jnp.where(mid_short, lo, mid), jnp.where(mid_short, mid, hi)

    def bisecting(state):
        return (state[0] < BISECTION_STEPS) & jnp.any(bisected)

    zero = jnp.zeros_like(v_start)
    lo = jnp.where(overshot & bisected, above, zero)
    _, v_root, _ = jax.lax.while_loop(bisecting, bisect, (0, lo, jnp.where(bisected, v_start, zero)))
    v_root = jax.lax.stop_gradient(v_root)

    def balance(v):
        return available_ay(v) - (v**2 * r + g_sin_bank)

    def implicit(v_fixed):
        """`v_fixed` (no gradient) with the implicit derivative of the grip balance held there."""
        value, slope = jax.jvp(balance, (v_fixed,), (jnp.ones_like(v_fixed),))
        slope = jax.lax.stop_gradient(jnp.where(slope != 0, slope, 1.0))
        return v_fixed - (value - jax.lax.stop_gradient(value)) / slope

    # Replay each point's last DRAG_COMPENSATION_REPLAY steps with gradients, so that the derivative is that of
    # the loop itself. Points that took more steps are first advanced (without gradient) to where their replay
    # starts, and that speed is given the implicit derivative of the grip balance, which the iterates approach.
    count = jax.lax.stop_gradient(jnp.where(bisected, 0, count))
    skip = jnp.maximum(count - DRAG_COMPENSATION_REPLAY, 0)

    def advance(state):
        i, v = state
        return i + 1, jnp.where(i < skip, lowered(v, available_ay(v)), v)

    _, v_skipped = jax.lax.while_loop(lambda st: jnp.any(st[0] < skip), advance, (0, v_start))
    v_first = jnp.where(skip > 0, implicit(jax.lax.stop_gradient(v_skipped)), v0)
    first_step = DRAG_COMPENSATION_REPLAY - jnp.minimum(count, DRAG_COMPENSATION_REPLAY)

    def replay(j, v):
        return jnp.where(j >= first_step, lowered(v, available_ay(v)), v)

    v = jax.lax.fori_loop(0, DRAG_COMPENSATION_REPLAY, replay, v_first)
    v = jnp.where(bisected, jnp.maximum(implicit(v_root) - DRAG_COMPENSATION_SLACK, 0.0), v)

    # The loop's points stopped once the grip sufficed; a bisected point's lower bracket holds it unless the
    # bracket never left 0 and 0 itself is short of grip.
    converged = ~bisected | (v_root > 0) | ~short_of_grip(zero, available_ay(zero), tolerance=0.0)
    loads, ax_drag, ay_max, _ = ellipse_terms(v)
    ay_needed = v**2 * r + g_sin_bank
    ellipse = friction_ellipse(ay_needed, ay_max)
    ax_acc = traction_limit(f, loads, m, factors)
    power = engine_force(vehicle, table, v) / m
    throttle = jnp.clip(safe_div(jnp.minimum(-ax_drag, ax_acc * ellipse), power, 1.0), 0.0, 1.0)
    brake = jnp.maximum(jnp.maximum(ax_drag, -braking_limit(f, loads, m) * ellipse) * m, 0.0)
    uphill_or_flat = ax_drag <= 0
    throttle = jnp.where(corner, jnp.where(uphill_or_flat, throttle, 0.0), 1.0)
    brake = jnp.where(corner & ~uphill_or_flat, brake * brake_pressure_per_force(vehicle), 0.0)
    return Envelope(v, throttle, brake, converged, power_limited, bisected)
