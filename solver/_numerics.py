"""Safe math for gradients at limits (double-`where` pattern)."""

import jax.numpy as jnp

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
