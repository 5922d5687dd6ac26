"""Forward (accelerating) and backward (braking) speed passes as `jax.lax.scan`s over the mesh.

One step is OpenLAP's `vehicle_model_comb`: from the speed at point j, the largest speed reachable at the next
point within the friction ellipse, the engine force and the cornering envelope there. Each pass carries the
lowest speed of all passes that reach a point, which is what OpenLAP's apex-by-apex marching computes with its
final point-wise minimum. The combination of the passes is `combine_passes` (the one place where the minimum is
taken).
"""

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
from ._vehicle import Vehicle


class PointInputs(NamedTuple):
    """Per-point scan inputs (already ordered in the pass direction)."""

    dx: jnp.ndarray
    curvature: jnp.ndarray
    grade: jnp.ndarray
    bank: jnp.ndarray
    grip: jnp.ndarray
    v_max: jnp.ndarray
    v_max_next: jnp.ndarray
    apex: jnp.ndarray


class StepOutput(NamedTuple):
    """What a pass records at each point: speed (m/s), longitudinal and lateral acceleration (m/s^2), throttle
    (0..1) and brake pressure (Pa)."""

    speed: jnp.ndarray
    ax: jnp.ndarray
    ay: jnp.ndarray
    throttle: jnp.ndarray
    brake: jnp.ndarray


def step(vehicle: Vehicle, table: TractiveTable, top_speed, p: PointInputs, v, mode: int):
    """One OpenLAP march step from speed `v` (m/s) at a point to the next point.

    `mode` is +1 for the forward pass and -1 for the backward pass (which forces all-wheel braking/drive
    factors, as OpenLAP does). Returns (v_next before clamping, ax, ay, throttle, brake pressure).
    """
    m = vehicle.mass
    f = friction(vehicle, p.grip)
    loads = point_loads(vehicle, v, p.grade, p.bank)
    factors = drive_factors(vehicle) if mode == 1 else (1.0, 1.0, 4.0)
    ax_max = mode * (p.v_max_next**2 - v**2) / (2 * p.dx)
    ax_drag = loads.resistance / m
    ax_needed = ax_max - ax_drag
    ay = v**2 * p.curvature + G * jnp.sin(p.bank)
    ay_max = lateral_limit(f, loads, jnp.sign(ay), m, include_banking=True)
    ratio = safe_div(ay, ay_max)
    ellipse = jnp.where(ay != 0, jnp.where(jnp.abs(ratio) > 1, 0.0, safe_sqrt(1 - ratio**2)), 1.0)
    # Throttle branch.
    ax_traction = traction_limit(f, loads, m, factors) * ellipse
    ax_power = engine_force(vehicle, table, v) / m
    demand = jnp.minimum(ax_traction, ax_needed)
    throttle = jnp.where(ax_power > 0, jnp.clip(safe_div(demand, ax_power), 0.0, 1.0), jnp.where(demand > 0, 1.0, 0.0))
    ax_throttle = throttle * ax_power
    # Brake branch: brake only as much as needed.
    ax_brake = jnp.maximum(braking_limit(f, loads, m) * ellipse, ax_needed)
    accelerating = ax_needed >= 0
    ax_com = jnp.where(accelerating, ax_throttle, ax_brake)
    throttle = jnp.where(accelerating, throttle, 0.0)
    brake = jnp.where(accelerating, 0.0, jnp.maximum(-ax_brake * m, 0.0) * brake_pressure_per_force(vehicle))
    ax = ax_com + ax_drag
    v_next = safe_sqrt(v**2 + 2 * mode * ax * p.dx)
    throttle = jnp.where((throttle > 0) & (v / top_speed >= 0.999), 1.0, throttle)
    return v_next, ax, ay, throttle, brake


def run_pass(vehicle: Vehicle, table: TractiveTable, top_speed, inputs: PointInputs, v_start, mode: int, flat_apex):
    """Scan one pass over `inputs` (in pass order) from speed `v_start` at the first point.

    The speed carried to the next point is the reachable speed, capped by the envelope there (OpenLAP stops a
    pass that would overshoot; capping instead keeps it a fixed-length scan, and the final minimum is the same).
    With `flat_apex`, the point after an envelope apex keeps the apex speed (OpenLAP's flat three-point apex).
    """

    def body(v, p: PointInputs):
        v_next, ax, ay, throttle, brake = step(vehicle, table, top_speed, p, v, mode)
        v_next = jnp.minimum(v_next, p.v_max_next)
        if flat_apex:
            v_next = jnp.where(p.apex, jnp.minimum(v_next, p.v_max), v_next)
        return v_next, StepOutput(v, ax, ay, throttle, brake)

    _, out = jax.lax.scan(body, v_start, inputs)
    return out


def combine_passes(forward: StepOutput, backward: StepOutput):
    """Point-wise minimum of the two passes; channels come from the pass that wins (ties go forward)."""
    use_forward = forward.speed <= backward.speed
    return use_forward, jax.tree.map(lambda a, b: jnp.where(use_forward, a, b), forward, backward)
