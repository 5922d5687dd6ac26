"""Safe math for gradients at limits (double-`where` pattern), and tangents that skip symbolic zeros."""

import functools

import jax
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

G = 9.81  # m/s^2, the constant OpenLAP uses everywhere


# The two guarded operations below get their derivative from a rule written in terms of their result: the same
# values as differentiating the guarded expressions (the double `where`), in fewer operations. Reverse mode through
# them (the envelope and the passes' tangent rules use them throughout) ran about 10 % faster.


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def safe_sqrt(x, floor=0.0):
    """sqrt(max(x, floor)) with a finite gradient where x <= floor (the gradient there is 0)."""
    ok = x > floor
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, x, 1.0)), jnp.sqrt(floor) if floor > 0 else 0.0)


@safe_sqrt.defjvp
def _safe_sqrt_jvp(floor, primals, tangents):
    """d sqrt(x) = dx / (2 sqrt(x)) where x > floor, else 0."""
    (x,), (dx,) = primals, tangents
    root = safe_sqrt(x, floor)
    ok = x > floor
    return root, jnp.where(ok, 0.5 * dx / jnp.where(ok, root, 1.0), 0.0)


@jax.custom_jvp
def safe_div(num, den, fallback=0.0):
    """num / den where den != 0, else `fallback`, without NaN cotangents from the unused branch."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)


@safe_div.defjvp
def _safe_div_jvp(primals, tangents):
    """d (num / den) = (d num - (num / den) d den) / den where den != 0, else d fallback."""
    (num, den, fallback), (d_num, d_den, d_fallback) = primals, tangents
    ok = den != 0
    quotient = safe_div(num, den, fallback)
    return quotient, jnp.where(ok, (d_num - quotient * d_den) / jnp.where(ok, den, 1.0), d_fallback)


def minimum(x, y):
    """The smaller of `x` and `y`, differentiated as the one chosen (`x` at a tie): `jnp.minimum` splits a tie
    half and half, through a comparison, a selection and a division per argument that reverse mode keeps at
    every point."""
    return jnp.where(x <= y, x, y)


def maximum(x, y):
    """The larger of `x` and `y`, differentiated as the one chosen (`x` at a tie; see `minimum`)."""
    return jnp.where(x >= y, x, y)


def interp_zero_outside(x, xp, fp):
    """Linear interpolation of (xp, fp) at x, 0 outside [xp[0], xp[-1]] (MATLAB interp1 with 0 extrapolation).

    `jnp.interp`'s formula, with the interval found by comparing each x with every xp (`xp` is a short table,
    such as a torque curve) instead of a binary search, which XLA compiles to a loop of several kernels per
    step: the same values, and a lap and its gradient compile to 3-8 % fewer kernels."""
    i = jnp.clip(jnp.searchsorted(xp, x, side="right", method="compare_all"), 1, xp.shape[-1] - 1)
    dx = xp[i] - xp[i - 1]
    repeated = dx == 0  # a repeated xp: its first value, without a 0 / 0 in the gradient
    f = jnp.where(repeated, fp[i - 1], fp[i - 1] + (x - xp[i - 1]) / jnp.where(repeated, 1, dx) * (fp[i] - fp[i - 1]))
    return jnp.where((x < xp[0]) | (x > xp[-1]), 0.0, f)


def jvp_of_live(fn, primals, tangents):
    """`jax.jvp(fn, (primals,), (tangents,))` for a `custom_jvp` rule with `symbolic_zeros=True`: `tangents` has
    the structure of `primals` with `SymbolicZero` leaves where nothing is differentiated, and only the other
    leaves are differentiated. Instantiated zeros would be carried through every operation of `fn` (a lap's
    gradient with respect to 5 parameters has zero tangents for the track and most of the car's numbers).
    Returns (fn(primals), tangent)."""
    leaves, treedef = jax.tree.flatten(primals)
    tangent_leaves = treedef.flatten_up_to(tangents)
    live = [not isinstance(t, SymbolicZero) for t in tangent_leaves]

    def of_live(*values):
        it = iter(values)
        return fn(treedef.unflatten([next(it) if keep else p for p, keep in zip(leaves, live)]))

    chosen = tuple(p for p, keep in zip(leaves, live) if keep)
    return jax.jvp(of_live, chosen, tuple(t for t, keep in zip(tangent_leaves, live) if keep))


def at_points(tree, shape):
    """`tree` with its scalar leaves broadcast to `shape`, the points of an element-wise computation. Reverse mode
    then sums each scalar's cotangent over the points once, where each use of the scalar would get a sum of its
    own (two kernels each on XLA:CPU, by its tree-reduction rewrite). Used where the car's numbers meet the
    points in the tangent rules and the steady corner speed: the 5-parameter gradient of a lap ran 5-6 % faster
    (one core); the every-parameter one, most of whose scalars meet the points through a product of several
    (which is broadcast once either way), at most 2 %."""
    return jax.tree.map(lambda leaf: jnp.broadcast_to(leaf, shape) if jnp.ndim(leaf) == 0 else leaf, tree)


def instantiate(tangent, primal):
    """A tangent that may be a `SymbolicZero`, as an array like `primal`."""
    return jnp.zeros_like(primal) if isinstance(tangent, SymbolicZero) else tangent
