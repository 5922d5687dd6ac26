"""Steady-state points, yaw moment diagrams over steer × body-slip grids, and stability/control derivatives."""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

from ._chassis import Chassis
from ._model import evaluate
from ._solve import Options, fixed_point

MIN_SPEED = 5.0  # m/s; see `speed_error`
DERIVATIVE_NAMES = ("dN_dbeta", "dN_ddelta", "dAy_dbeta", "dAy_ddelta")


def speed_error(speed: float) -> str | None:
    """The reason a speed (m/s) is refused, or None."""
    if not math.isfinite(speed):
        return f"speed {speed:g} m/s is not a finite speed"
    if not speed >= MIN_SPEED:
        return (
            f"speed {speed:g} m/s is below {MIN_SPEED:g} m/s: the steady-state yaw model sets the yaw rate to Ay/V, "
            "which grows without bound at low speed (the fixed point has no reliable root), so the original QFSAE "
            "tool clamps its speeds to 5 m/s"
        )
    return None


class Point(NamedTuple):
    """The steady state at one (speed, δ, β): where the tyres produce the lateral acceleration they assume.

    Attributes:
      lat_acc: Ay, m/s². yaw_moment: N, N·m. mu: m·Ay/ΣFz, -.
      converged: Whether the fixed point had a root (else the original tool's least-error point), the car does
        not roll over there (`Output.rolls_over`) and the speed was at least 5 m/s.
      residual: a_out − a_in at the returned Ay, m/s².
    """

    lat_acc: Array
    yaw_moment: Array
    mu: Array
    converged: Array
    residual: Array


def steady_state(chassis: Chassis, speed: ArrayLike, steer: ArrayLike, slip: ArrayLike, options: Options) -> Point:
    """Steady state at one speed (m/s), road-wheel steer δ and body slip β (rad); scalars, differentiable."""
    dtype = jnp.result_type(chassis.mass, speed, steer, slip)
    speed, steer, slip = (jnp.asarray(x, dtype=dtype) for x in (speed, steer, slip))

    def model(a):
        return evaluate(chassis, speed, steer, slip, a, include_aligning_moment=options.include_aligning_moment)

    root = fixed_point(lambda a: model(a).lat_acc - a, options, speed)
    out = model(root.value)
    converged = root.converged & ~out.rolls_over & (speed >= MIN_SPEED)  # inside jit a low speed is a flag
    return Point(root.value, out.yaw_moment, out.mu, converged, root.residual)


def points(chassis: Chassis, speed: ArrayLike, steer: ArrayLike, slip: ArrayLike, options: Options) -> Point:
    """`steady_state` at every point of the broadcast speed (m/s), steer and slip (rad) arrays, by one `vmap`
    over the flattened points (nested vmaps batch the fixed point's `custom_root` once per level, which took
    most of the tracing time); fields have the broadcast shape."""
    shape = jnp.broadcast_shapes(jnp.shape(speed), jnp.shape(steer), jnp.shape(slip))
    flat = (jnp.ravel(jnp.broadcast_to(x, shape)) for x in (speed, steer, slip))
    out = jax.vmap(steady_state, (None, 0, 0, 0, None))(chassis, *flat, options)
    return jax.tree.map(lambda x: x.reshape(shape), out)


def grid(chassis: Chassis, speed: ArrayLike, steer: Array, slip: Array, options: Options) -> Point:
    """`steady_state` over every (δ, β) of two vectors: fields of shape (len(steer), len(slip))."""
    return points(chassis, speed, steer[:, None], slip[None, :], options)


def derivatives(chassis: Chassis, speed: ArrayLike, steer: ArrayLike, slip: ArrayLike, options: Options):
    """Stability and control derivatives at (δ, β): dN/dβ, dN/dδ (N·m/rad), dAy/dβ, dAy/dδ (m/s² per rad).

    Exact forward-mode derivatives of the steady state (through the implicit fixed point).
    """
    return _derivatives(chassis, speed, steer, slip, options)[0]


def _derivatives(chassis: Chassis, speed, steer, slip, options: Options) -> tuple[dict[str, Array], Array]:
    """`derivatives` and whether the steady state there converged (one evaluation)."""

    def outputs(angles):
        point = steady_state(chassis, speed, angles[0], angles[1], options)
        return jnp.stack([point.yaw_moment, point.lat_acc]), point.converged

    dtype = jnp.result_type(chassis.mass, speed, steer, slip)
    angles = jnp.stack([jnp.asarray(steer, dtype=dtype), jnp.asarray(slip, dtype=dtype)])
    jac, converged = jax.jacfwd(outputs, has_aux=True)(angles)
    names = {"dN_dbeta": jac[0, 1], "dN_ddelta": jac[0, 0], "dAy_dbeta": jac[1, 1], "dAy_ddelta": jac[1, 0]}
    return names, converged


class Diagram(eqx.Module):
    """A yaw moment diagram at one speed (ISO axes, SI units, angles in rad).

    Attributes:
      speed: m/s.
      steer: Road-wheel steer angles δ, rad, shape (n,). slip: Body slip angles β, rad, shape (m,).
      lat_acc, yaw_moment, mu, converged, residual: Steady states, shape (n, m) (steer × slip), see `Point`.
      limit_index: (i, j) of the converged grid point of largest Ay (`limit_steer`, `limit_slip`: its angles).
      max_lat_acc, max_lat_acc_yaw_moment, max_lat_acc_mu: Ay, N and μ there.
      derivatives: ``{"trim": {...}, "limit": {...}}`` at δ = β = 0 and at the limit point, each with
        ``dN_dbeta``, ``dN_ddelta`` (N·m/rad), ``dAy_dbeta``, ``dAy_ddelta`` (m/s² per rad).
      trim_converged: Whether the steady state at δ = β = 0 converged (else the trim derivatives are those of
        the least-error point).
    """

    speed: Array
    steer: Array
    slip: Array
    lat_acc: Array
    yaw_moment: Array
    mu: Array
    converged: Array
    residual: Array
    limit_index: tuple[Array, Array]
    max_lat_acc: Array
    max_lat_acc_yaw_moment: Array
    max_lat_acc_mu: Array
    derivatives: dict[str, dict[str, Array]]
    trim_converged: Array

    @property
    def limit_steer(self) -> Array:
        """Steer angle of the limit point, rad."""
        return self.steer[self.limit_index[0]]

    @property
    def limit_slip(self) -> Array:
        """Body slip angle of the limit point, rad."""
        return self.slip[self.limit_index[1]]


def diagram(chassis: Chassis, speed: ArrayLike, steer: ArrayLike, slip: ArrayLike, options: Options) -> Diagram:
    """The yaw moment diagram over the steer × slip grid (rad vectors) at ``speed`` (m/s), vectorised."""
    steer, slip = jnp.asarray(steer), jnp.asarray(slip)
    points = grid(chassis, speed, steer, slip, options)
    flat = jnp.argmax(jnp.where(points.converged, points.lat_acc, -jnp.inf))
    i, j = jnp.unravel_index(flat, points.lat_acc.shape)
    zero = jnp.zeros_like(steer[0])
    at = jax.vmap(_derivatives, (None, None, 0, 0, None))  # trim and limit in one trace
    both, converged = at(chassis, speed, jnp.stack([zero, steer[i]]), jnp.stack([zero, slip[j]]), options)
    return Diagram(
        speed=jnp.asarray(speed, dtype=steer.dtype),
        steer=steer,
        slip=slip,
        lat_acc=points.lat_acc,
        yaw_moment=points.yaw_moment,
        mu=points.mu,
        converged=points.converged,
        residual=points.residual,
        limit_index=(i, j),
        max_lat_acc=points.lat_acc[i, j],
        max_lat_acc_yaw_moment=points.yaw_moment[i, j],
        max_lat_acc_mu=points.mu[i, j],
        derivatives={where: {k: v[n] for k, v in both.items()} for n, where in enumerate(("trim", "limit"))},
        trim_converged=converged[0],
    )
