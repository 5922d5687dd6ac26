"""The steady-state friction coefficient: the zero-yaw-moment μ, maximised over steer, weighted over speeds.

For each speed (as the original QFSAE ``calculateSteadyMu``): a yaw moment diagram over steer ∈ [0, δmax] ×
slip ∈ [−βmax, βmax]; in each steer column the body slip where N = 0 (a sign change of N along β, refined to
the exact root, not interpolated); μ there; the largest μ over the columns. The original tool searches a
steer window instead, which after the first speed narrows around the best column (at least ±2 steps), and a
speed without any zero crossing in its window falls back to the full window (``narrow_steer``). The speeds' μ
are averaged with weights w = v_w / max(|v − v_w|, 1), peaked at the weighting speed v_w.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

from ._chassis import Chassis, axles
from ._diagram import MIN_SPEED, points
from ._model import evaluate, wheel_loads
from ._numerics import safe_div
from ._solve import Options, trim_root


class SteadyMu(NamedTuple):
    """Steady-state μ over speeds.

    Attributes:
      mu: Speed-weighted average of ``mu_per_speed`` over the speeds that found a zero-yaw-moment state, -.
      speeds: m/s, shape (k,).
      mu_per_speed: Largest zero-yaw-moment μ at each speed, - (0 where none was found, or where the largest is
        not positive).
      weights: Weight of each speed, - (0 where none was found).
      steer: Road-wheel steer of the best column at each speed, rad.
      slip: Body slip of the zero-yaw-moment state there, rad.
      lat_acc: Ay there, m/s².
      wheel_loads: Corner loads there, N, shape (k, 2, 2): (front, rear) × (left, right) (the static loads where
        no state was found).
      found: Whether a zero-yaw-moment state was found at each speed.
    """

    mu: Array
    speeds: Array
    mu_per_speed: Array
    weights: Array
    steer: Array
    slip: Array
    lat_acc: Array
    wheel_loads: Array
    found: Array


def speed_weights(speeds: ArrayLike, weighting_speed: ArrayLike) -> Array:
    """The original tool's weights v_w / max(|v − v_w|, 1) (speeds in m/s)."""
    return weighting_speed / jnp.maximum(jnp.abs(jnp.asarray(speeds) - weighting_speed), 1.0)


def _column_states(chassis: Chassis, speeds: Array, steer: Array, slip: Array, options: Options):
    """Per speed and steer column: the zero-yaw-moment body slip (an exact root), μ and Ay there, and whether
    one exists; each of shape (len(speeds), len(steer)).

    Of a column's sign changes of N along β (between converged points), the one where N rises most steeply is
    used (N rising with β is a stable trim). The fixed point and N = 0 are then solved together for (Ay, β).
    Every point and every column is one flat `vmap` (see `points`).
    """
    states = jax.lax.stop_gradient(points(chassis, speeds[:, None, None], steer[:, None], slip, options))
    n, ok, a = states.yaw_moment, states.converged, states.lat_acc
    change = (n[..., :-1] * n[..., 1:] <= 0) & ok[..., :-1] & ok[..., 1:]
    k = jnp.argmax(jnp.where(change, n[..., 1:] - n[..., :-1], -jnp.inf), axis=-1)

    def at(x, offset):  # x[speed, column, k + offset]
        return jnp.take_along_axis(x, (k + offset)[..., None], axis=-1)[..., 0]

    n_lo, n_hi = at(n, 0), at(n, 1)
    t = safe_div(n_lo, n_lo - n_hi, 0.5)  # secant position of N = 0 in the interval
    beta0 = slip[k] + t * (slip[k + 1] - slip[k])
    a0 = at(a, 0) + t * (at(a, 1) - at(a, 0))
    scale = chassis.mass * chassis.wheelbase  # N·m per m/s²: puts N on the scale of the Ay residual

    def column(speed, delta, z0, lo, hi, has):
        def model(z):
            return evaluate(chassis, speed, delta, z[1], z[0], include_aligning_moment=options.include_aligning_moment)

        def residual(z):
            out = model(z)
            return jnp.stack([out.lat_acc - z[0], out.yaw_moment / scale])

        root = trim_root(residual, z0, lo, hi, has & (speed >= MIN_SPEED), options)
        out = model(root.value)
        return root.value[1], out.mu, root.value[0], root.converged & ~out.rolls_over

    shape = k.shape
    columns = (jnp.broadcast_to(speeds[:, None], shape), jnp.broadcast_to(steer, shape), jnp.stack([a0, beta0], -1))
    columns += (slip[k], slip[k + 1], jnp.any(change, axis=-1))
    flat = jax.vmap(column)(*(x.reshape(-1, *x.shape[2:]) for x in columns))
    return tuple(x.reshape(shape) for x in flat)


def _window_choice(mu: Array, found: Array, speeds: Array, narrow: bool) -> tuple[Array, Array]:
    """Best column per speed under the original tool's steer-window rule (``narrow``) or over all columns;
    returns (index (k,), found (k,))."""
    n_cols = mu.shape[1]
    cols = jnp.arange(n_cols)

    def step(carry, inputs):
        lo, hi, prev_speed, prev_j, prev_found = carry
        mu_s, found_s, speed = inputs
        in_window = found_s & (cols >= lo) & (cols <= hi) if narrow else found_s
        use_window = jnp.any(in_window)
        allowed = jnp.where(use_window, in_window, found_s)  # fallback: the full window
        j = jnp.argmax(jnp.where(allowed, mu_s, -jnp.inf))
        lo_b, hi_b = jnp.where(use_window, lo, 0), jnp.where(use_window, hi, n_cols - 1)
        half = jnp.maximum(jnp.minimum(j - lo_b, hi_b - j), 2)
        repeat = speed == prev_speed  # a repeated speed reuses the previous answer and window
        new = (jnp.maximum(j - half, 0), jnp.minimum(j + half, n_cols - 1), speed, j, jnp.any(allowed))
        carry = jax.tree.map(lambda old, fresh: jnp.where(repeat, old, fresh), carry, new)
        return carry, (carry[3], carry[4])

    init = (jnp.array(0), jnp.array(n_cols - 1), jnp.array(jnp.nan, dtype=speeds.dtype), jnp.array(0), False)
    return jax.lax.scan(step, init, (mu, found, speeds))[1]


def steady_mu(
    chassis: Chassis,
    speeds: ArrayLike,
    weighting_speed: ArrayLike,
    steer: ArrayLike,
    slip: ArrayLike,
    options: Options,
    *,
    narrow_steer: bool = False,
) -> SteadyMu:
    """Steady-state μ of the car over ``speeds`` (m/s, each ≥ 5), vectorised and differentiable.

    Args:
      chassis: The car.
      speeds: Speeds, m/s, in the order the steer window narrows (the original tool's ascending speeds).
      weighting_speed: Speed of the largest weight, m/s (16 in the original tool).
      steer: Steer columns, rad, increasing from 0 (the full window; the original used 0..20° in 1° steps).
      slip: Body slip grid, rad, used to bracket N = 0 (the original used ±15° in 1° steps).
      options: Fixed-point settings.
      narrow_steer: Narrow the steer window from speed to speed as the original tool does (its numbers, which
        depend on the steer step); False (the default) searches every column at every speed.
    """
    speeds, steer, slip = jnp.atleast_1d(jnp.asarray(speeds)), jnp.asarray(steer), jnp.asarray(slip)
    beta, mu, lat_acc, found = _column_states(chassis, speeds, steer, slip, options)
    j, any_found = _window_choice(jax.lax.stop_gradient(mu), found, speeds, narrow_steer)
    rows = jnp.arange(speeds.shape[0])
    any_found = any_found & (mu[rows, j] > 0)  # a state without grip to the turn's side is no cornering limit
    mu_best = jnp.where(any_found, mu[rows, j], 0.0)
    weights = jnp.where(any_found, speed_weights(speeds, weighting_speed), 0.0)
    total = jnp.sum(weights)
    lat_acc_best = jnp.where(any_found, lat_acc[rows, j], 0.0)
    loads = jax.vmap(lambda speed, ay: wheel_loads(axles(chassis, speed), ay)[0])(speeds, lat_acc_best)
    return SteadyMu(
        mu=jnp.where(total > 0, jnp.sum(weights * mu_best) / jnp.where(total > 0, total, 1.0), 0.0),
        speeds=speeds,
        mu_per_speed=mu_best,
        weights=weights,
        steer=steer[j],
        slip=beta[rows, j],
        lat_acc=lat_acc_best,
        wheel_loads=loads,
        found=any_found,
    )
