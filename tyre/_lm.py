"""A small bounded, robust Levenberg–Marquardt least-squares solver in JAX (jit- and vmap-able).

Minimises Σ ρ(rᵢ(x)) with the soft-L1 loss ρ(r) = 2(√(1 + r²) − 1) (≈ r² for |r| ≪ 1, ≈ 2|r| for outliers) by
iteratively reweighted Gauss–Newton steps with Marquardt's diagonal damping; steps are projected onto the box
bounds; parameters outside ``active`` stay fixed. Residuals should be scaled so that |r| ≈ 1 is "a few noise σ".
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array

_STALLED = 1e8  # damping at which the steps are negligible: the solver stops early
_FTOL = 1e-10  # ... as it does when an accepted step lowers the cost by less than this fraction


class LMResult(NamedTuple):
    """Solution of `least_squares`.

    Attributes:
      x: Parameters at the end.
      cost: Robust cost Σ ρ(r) at ``x``.
      initial_cost: Robust cost at the start values.
      accepted: Number of accepted steps.
      damping: Final Marquardt damping λ (large means the last steps stalled).
      residual: The residual vector at ``x``.
    """

    x: Array
    cost: Array
    initial_cost: Array
    accepted: Array
    damping: Array
    residual: Array


def soft_l1(r: Array, robust: bool) -> tuple[Array, Array]:
    """Soft-L1 loss ρ(r) and IRLS weight ρ'(r²) per residual (plain squares and weight 1 when not robust)."""
    if not robust:
        return r * r, jnp.ones_like(r)
    z = 1.0 + r * r
    return 2.0 * (jnp.sqrt(z) - 1.0), 1.0 / jnp.sqrt(z)


def least_squares(
    residual: Callable[..., Array],
    x0: Array,
    lower: Array,
    upper: Array,
    *args,
    active: Array | None = None,
    iterations: int = 40,
    robust: bool = True,
) -> LMResult:
    """Bounded robust Levenberg–Marquardt on ``residual(x, *args)`` (a vector), with forward-mode Jacobians.

    Args:
      residual: Function of the parameter vector (and ``args``) returning the scaled residual vector.
      x0: Start values (clipped to the bounds).
      lower, upper: Box bounds (±inf allowed).
      *args: Data passed to ``residual`` (arrays; traced, so new data does not recompile).
      active: Boolean mask of the parameters to fit (default: all).
      iterations: Most LM iterations (each evaluates the residual and its Jacobian once); fewer when the damping
        grows past 1e8 (no step reduces the cost any more) or a step lowers the cost by less than 1e-10 of it.
      robust: Soft-L1 loss (True) or plain least squares.
    """
    x0 = jnp.clip(jnp.asarray(x0, dtype=float), lower, upper)
    n = x0.shape[0]
    active = jnp.ones(n, dtype=bool) if active is None else jnp.asarray(active)
    mask2 = active[:, None] & active[None, :]
    eye = jnp.eye(n, dtype=x0.dtype)

    def evaluate(x):
        jac, r = jax.jacfwd(lambda y: (residual(y, *args),) * 2, has_aux=True)(x)
        return jnp.sum(soft_l1(r, robust)[0]), r, jac

    def step(state):
        # The Jacobian is evaluated once per iteration, at the trial point (kept when the step is accepted), so
        # the residual is traced only once; iteration 0 "steps" to x0 itself (zero Jacobian, infinite cost).
        i, x, c, r, jac, lam, accepted, c0, _ = state
        w = soft_l1(r, robust)[1]
        a = jac.T @ (w[:, None] * jac)
        g = jac.T @ (w * r)
        diag = jnp.maximum(jnp.diag(a), 1e-12 * jnp.max(jnp.diag(a)) + 1e-30)
        a = jnp.where(mask2, a + lam * jnp.diag(diag), eye)
        delta = jnp.linalg.solve(a, -jnp.where(active, g, 0.0))
        x_new = jnp.clip(x + jnp.where(active, delta, 0.0), lower, upper)
        c_new, r_new, jac_new = evaluate(x_new)
        better = jnp.isfinite(c_new) & (c_new < c)
        return (
            i + 1,
            jnp.where(better, x_new, x),
            jnp.where(better, c_new, c),
            jnp.where(better, r_new, r),
            jnp.where(better, jac_new, jac),
            jnp.where(i == 0, lam, jnp.where(better, lam / 3.0, lam * 4.0)),
            accepted + (better & (i > 0)),
            jnp.where(i == 0, c_new, c0),
            better & (i > 0) & (c - c_new <= _FTOL * c),  # converged: the last step gained almost nothing
        )

    def more(state):
        return (state[0] <= iterations) & (state[5] < _STALLED) & ~state[8]

    r_shape = jax.eval_shape(residual, x0, *args)
    zeros_r = jnp.zeros(r_shape.shape, x0.dtype)
    init = (0, x0, jnp.asarray(jnp.inf, x0.dtype), zeros_r, jnp.zeros(r_shape.shape + (n,), x0.dtype))
    init += (jnp.asarray(1e-3, x0.dtype), 0, jnp.asarray(jnp.inf, x0.dtype), jnp.asarray(False))
    _, x, c, r, _, lam, accepted, c0, _ = jax.lax.while_loop(more, step, init)
    return LMResult(x=x, cost=c, initial_cost=c0, accepted=accepted, damping=lam, residual=r)
