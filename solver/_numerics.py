"""Safe math for gradients at limits (double-`where` pattern), and tangents that skip symbolic zeros."""

import jax
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

G = 9.81  # m/s^2, the constant OpenLAP uses everywhere


def safe_sqrt(x, floor=0.0):
    """sqrt(max(x, floor)) with a finite gradient where x <= floor (the gradient there is 0)."""
    ok = x > floor
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, x, 1.0)), jnp.sqrt(floor) if floor > 0 else 0.0)


def safe_div(num, den, fallback=0.0):
    """num / den where den != 0, else `fallback`, without NaN cotangents from the unused branch."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)


def interp_zero_outside(x, xp, fp):
    """Linear interpolation of (xp, fp) at x, 0 outside [xp[0], xp[-1]] (MATLAB interp1 with 0 extrapolation)."""
    return jnp.interp(x, xp, fp, left=0.0, right=0.0)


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


def instantiate(tangent, primal):
    """A tangent that may be a `SymbolicZero`, as an array like `primal`."""
    return jnp.zeros_like(primal) if isinstance(tangent, SymbolicZero) else tangent
