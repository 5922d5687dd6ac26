"""Scalar root finding with a bracket, a safeguarded Newton refinement and implicit differentiation.

The roots are wrapped in `jax.lax.custom_root`: derivatives come from the implicit function theorem at the
root (−∂g/∂θ ÷ ∂g/∂x), never from the iterations, so the bracket search and the bisection fallback carry no
gradient of their own.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array

from ._numerics import safe_div


class Options(NamedTuple):
    """Settings of the lateral-acceleration fixed point (all static).

    Attributes:
      bracket_points: Points of the bracketing grid over ±``bracket_max`` (the original tool used 400; Newton
        refines the root, so a coarse grid is enough: on a 41 × 41 FSAE YMD at 16 m/s 8 points give the roots of
        400; at 6 m/s 2 of 1,681 points have three fixed points within 4 m/s², and 32 points then find the inner
        one where 64 and 400 find the outermost; see benchmarks/bench_ymd.py).
      bracket_max: Half-width of the bracketing grid, m/s² (the original tool's 40).
      newton_steps: Safeguarded Newton iterations after the bracket.
      tolerance: |a_out − a_in| below which a point counts as converged, m/s².
      include_aligning_moment: Add the tyres' aligning moments to the yaw moment (Magic Formula tyres only).
    """

    bracket_points: int = 32
    bracket_max: float = 40.0
    newton_steps: int = 6
    tolerance: float = 1e-3
    include_aligning_moment: bool = False


class Root(NamedTuple):
    """A root x of g(x) = 0 with its diagnostics.

    Attributes:
      value: The root (differentiable by the implicit function theorem).
      converged: True when a sign change bracketed it and |g(value)| is within tolerance.
      residual: g(value), in the units of g.
    """

    value: Array
    converged: Array
    residual: Array


def _tangent_solve(g_lin, y):
    return safe_div(y, g_lin(jnp.ones_like(y)))


def refine(f, lo, hi, f_lo, f_hi, steps: int):
    """Safeguarded Newton on [lo, hi] (f(lo), f(hi) of opposite sign), started at the secant point: a Newton step
    that leaves the bracket is replaced by bisection, and each iterate shrinks the bracket. Returns the last
    iterate evaluated and f there. Not differentiated (`custom_root` differentiates the root implicitly)."""
    inside = lambda x, lo, hi: (x >= jnp.minimum(lo, hi)) & (x <= jnp.maximum(lo, hi))  # noqa: E731

    def step(_, carry):
        x, _, lo, hi, f_lo = carry
        fx, dfx = jax.jvp(f, (x,), (jnp.ones_like(x),))
        keep_lo = jnp.sign(fx) == jnp.sign(f_lo)
        lo, f_lo, hi = jnp.where(keep_lo, x, lo), jnp.where(keep_lo, fx, f_lo), jnp.where(keep_lo, hi, x)
        newton = x - safe_div(fx, dfx, jnp.inf)
        return jnp.where(inside(newton, lo, hi), newton, 0.5 * (lo + hi)), (x, fx), lo, hi, f_lo

    x0 = lo - safe_div(f_lo * (hi - lo), f_hi - f_lo)
    x0 = jnp.where(inside(x0, lo, hi), x0, 0.5 * (lo + hi))
    _, last, *_ = jax.lax.fori_loop(0, steps, step, (x0, (x0, f_lo), lo, hi, f_lo))
    return last


def fixed_point(g, options: Options, like: Array) -> Root:
    """Root of the fixed-point residual g(a) = a_out(a) − a (m/s²), as the original tool does it.

    The residual is evaluated on a grid over ±``bracket_max``; of the sign changes the one at the largest |a|
    is refined by safeguarded Newton. Without a sign change the output acceleration at the grid point of least
    error is returned (flagged not converged, with its residual), as in the original tool.
    """
    grid = jnp.linspace(-options.bracket_max, options.bracket_max, options.bracket_points, dtype=like.dtype)

    # `custom_root` hands `solve` a copy of g with every gradient stopped (so jvp would give 0): use g itself.
    def solve(_, __):
        f = g
        values = jax.vmap(f)(grid)
        change = values[:-1] * values[1:] <= 0
        outer = jnp.maximum(jnp.abs(grid[:-1]), jnp.abs(grid[1:]))
        k = jnp.argmax(jnp.where(change, outer, -1.0))
        root, root_residual = refine(f, grid[k], grid[k + 1], values[k], values[k + 1], options.newton_steps)
        k_min = jnp.argmin(jnp.abs(values))
        found = jnp.any(change)
        x = jnp.where(found, root, grid[k_min] + values[k_min])
        residual = jnp.where(found, root_residual, values[k_min])  # of the fallback: at the least-error input
        return x, (found.astype(x.dtype), residual)  # aux must be float under jvp

    value, (found, residual) = jax.lax.custom_root(g, jnp.zeros_like(like), solve, _tangent_solve, has_aux=True)
    return Root(value, (found > 0) & (jnp.abs(residual) <= options.tolerance), residual)


def _solve2(g_lin, y):
    """Solve the 2 × 2 linear system g_lin(x) = y (the tangent solve of `trim_root`)."""
    jac = jax.vmap(g_lin, out_axes=1)(jnp.eye(2, dtype=y.dtype))
    det = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
    inverse = jnp.stack([jnp.stack([jac[1, 1], -jac[0, 1]]), jnp.stack([-jac[1, 0], jac[0, 0]])])
    return safe_div(inverse @ y, det)


def trim_root(g, start: Array, lo: Array, hi: Array, found: Array, options: Options) -> Root:
    """Root z = (a, β) of the 2-vector residual g (the fixed point and N = 0 at one steer angle).

    Newton from ``start``, with β kept inside the bracketing slip interval [lo, hi] and a inside
    ±``bracket_max``; differentiated implicitly (2 × 2 tangent solve). ``converged`` needs ``found`` (a sign change
    of N on the slip grid), both residuals within tolerance (g's second component is N scaled to m/s²) and β
    strictly inside the bracket.
    """
    low = jnp.stack([-options.bracket_max, jnp.minimum(lo, hi)])
    high = jnp.stack([options.bracket_max, jnp.maximum(lo, hi)])

    def solve(_, __):
        f = g  # not the gradient-stopped copy `custom_root` passes (see `fixed_point`)

        def step(_, z):
            value, jac = f(z), jax.jacfwd(f)(z)
            return jnp.clip(z - _solve2(lambda t: jac @ t, value), low, high)

        z = jax.lax.fori_loop(0, options.newton_steps, step, start)
        return z, f(z)

    z, residual = jax.lax.custom_root(g, jax.lax.stop_gradient(start), solve, _solve2, has_aux=True)
    ok = found & jnp.all(jnp.abs(residual) <= options.tolerance) & (z[1] > low[1]) & (z[1] < high[1])
    return Root(z, ok, residual)
