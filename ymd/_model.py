"""The four-wheel steady-state model: for an input lateral acceleration, the tyre forces and the resulting Ay, N, μ.

Conventions (ISO 8855): x forward, y left, z up; steer δ is the road-wheel angle of both front wheels (δ > 0
turns left); body slip β = atan(vy/vx) of the CG velocity (β > 0 when it points left of the heading); Ay > 0 to
the left; yaw moment N > 0 counter-clockwise seen from above. Tyres use ISO-W: α = atan(vy/vx) of the contact
point in wheel axes (α > 0 gives Fy < 0), γ > 0 when the top of the wheel leans to the right (−y).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

import tyre

from ._chassis import Axles, Chassis, axles, downforce, roll_per_acc
from ._numerics import G

# Corner arrays have shape (2, 2) = (front, rear) × (left, right). Left tyres are the mirror image of the
# right-hand data: their slip and inclination enter with the sign flipped and their Fy and Mz come out flipped.
_SIDE_Y = (0.5, -0.5)  # y position per unit track
_MIRROR = (-1.0, 1.0)  # built per call in the inputs' dtype (float32 stays float32)


class Output(NamedTuple):
    """The model's answer for one input lateral acceleration (SI units, ISO axes).

    Attributes:
      lat_acc: Lateral acceleration the tyre forces produce, m/s² (body y axis).
      yaw_moment: Yaw moment of the tyre forces about the CG, N·m.
      mu: Lateral friction coefficient the point-mass model needs for it, m·Ay/ΣFz, - (ΣFz = weight +
        downforce: the load-weighted average of the tyres' body-lateral force over their load).
      rolls_over: True where the input Ay lifts an inner wheel on both axles: the car tips over before the tyres
        can hold it, so no steady state exists there (see `wheel_loads`).
    """

    lat_acc: Array
    yaw_moment: Array
    mu: Array
    rolls_over: Array


def wheel_loads(axle: Axles, lat_acc: ArrayLike) -> tuple[Array, Array]:
    """Vertical load of each corner (N, shape (2, 2): (front, rear) × (left, right)) at the input lateral
    acceleration (m/s², > 0 loads the right side), and whether the car rolls over there.

    Each axle transfers `transfer_per_acc` · Ay from its inner to its outer wheel until the inner wheel lifts
    (carries 0 N, the outer one the whole axle load). A rigid chassis then passes the roll moment that axle can
    no longer react to the other axle (the transfers times the track widths always add up to m·Ay·h). Where the
    other axle's inner wheel lifts too, the car rolls over: the loads are those at the tipping point.
    """
    cap = 0.5 * axle.static_load
    transfer = axle.transfer_per_acc * lat_acc
    held = jnp.clip(transfer, -cap, cap)
    moved = ((transfer - held) * axle.track)[::-1] / axle.track  # the other axle's unreacted roll moment, N
    transfer = transfer + moved
    held = jnp.clip(transfer, -cap, cap)
    rolls_over = jnp.all(jnp.abs(transfer) > cap)
    mirror = jnp.asarray(_MIRROR, dtype=held.dtype)
    return cap[:, None] + mirror * held[:, None], rolls_over


def _tyre(model, fz, alpha, gamma, pressure, vx, include_mz: bool):
    """Lateral force and aligning moment (zero unless asked) of a right-hand tyre, ISO-W, free rolling."""
    if isinstance(model, tyre.CoefficientGrid):
        if include_mz:
            raise ValueError("include_aligning_moment=True needs Magic Formula tyres: a CoefficientGrid has no Mz")
        return tyre.grid_forces(model, fz, 0.0, alpha, gamma, pressure).fy0, jnp.zeros_like(fz)
    if not include_mz:
        return tyre.lateral_force(model, fz, alpha, gamma, pressure, vx), jnp.zeros_like(fz)
    out = tyre.forces(model, fz, 0.0, alpha, gamma, pressure, vx)
    return out.fy, out.mz


def _tyres(models, fz, alpha, gamma, pressure, vx, include_mz: bool):
    """`_tyre` for the (2, 2) corners at each axle's `pressure` (2,), Pa: one vectorised call when both axles'
    models have the same structure."""
    front, rear = models
    if jax.tree.structure(front) == jax.tree.structure(rear):
        stacked = jax.tree.map(lambda a, b: jnp.stack([jnp.asarray(a), jnp.asarray(b)]), front, rear)
        return jax.vmap(_tyre, (0, 0, 0, 0, 0, 0, None))(stacked, fz, alpha, gamma, pressure, vx, include_mz)
    pairs = [_tyre(m, fz[i], alpha[i], gamma[i], pressure[i], vx[i], include_mz) for i, m in enumerate(models)]
    return tuple(jnp.stack(q) for q in zip(*pairs))


def evaluate(
    chassis: Chassis,
    speed: ArrayLike,
    steer: ArrayLike,
    slip: ArrayLike,
    lat_acc: ArrayLike,
    *,
    include_aligning_moment: bool = False,
) -> Output:
    """Ay, N and μ produced by the tyres when the car corners at the input lateral acceleration (scalars).

    Args:
      chassis: The car.
      speed: Speed of the CG, m/s (≥ 5 for meaningful results).
      steer: Road-wheel steer angle δ, rad.
      slip: Body slip angle β, rad.
      lat_acc: Input lateral acceleration, m/s²: it sets the yaw rate r = Ay/(V·cos β) (a steady turn), the
        lateral load transfer and the body roll.
      include_aligning_moment: Add the tyres' aligning moments to N (Magic Formula tyres only).

    Returns:
      `Output`; the car is in steady state where ``output.lat_acc == lat_acc`` (see `ymd.steady_state`).
    """
    axle = axles(chassis, speed)
    side_y, mirror = (jnp.asarray(c, dtype=axle.x.dtype) for c in (_SIDE_Y, _MIRROR))
    yaw_rate = lat_acc / (speed * jnp.cos(slip))
    roll = roll_per_acc(chassis) * lat_acc
    col = (slice(None), None)  # axle values against the (left, right) axis
    x, y = axle.x[col], side_y * axle.track[col]
    steer = jnp.stack([steer, jnp.zeros_like(steer)])[col]
    vx = speed * jnp.cos(slip) - yaw_rate * y
    vy = speed * jnp.sin(slip) + yaw_rate * x
    cos_d, sin_d = jnp.cos(steer), jnp.sin(steer)
    wheel_vx = vx * cos_d + vy * sin_d
    alpha = jnp.arctan2(vy * cos_d - vx * sin_d, wheel_vx)
    fz, rolls_over = wheel_loads(axle, lat_acc)
    gamma = mirror * axle.camber[col] + axle.camber_gain[col] * roll  # ISO-W inclination
    fy, mz = _tyres(axle.tyres, fz, mirror * alpha, mirror * gamma, axle.pressure, wheel_vx, include_aligning_moment)
    fy = mirror * fy * axle.force_factor[col]
    fy_body, fx_body = fy * cos_d, -fy * sin_d
    yaw_moment = jnp.sum(x * fy_body - y * fx_body) + jnp.sum(mirror * mz * axle.force_factor[col])
    total_load = chassis.mass * G + downforce(chassis, speed)
    lat_out, mu = jnp.sum(fy_body) / chassis.mass, jnp.sum(fy_body) / total_load
    return Output(lat_acc=lat_out, yaw_moment=yaw_moment, mu=mu, rolls_over=rolls_over)
