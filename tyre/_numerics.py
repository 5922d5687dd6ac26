"""Safe math for the Magic Formula: sign conventions, guarded divisions and NaN-free square roots."""

import jax.numpy as jnp
from jaxtyping import Array, ArrayLike


def sgn(x: ArrayLike) -> Array:
    """Sign with sgn(0) := +1 (MFeval's convention for denominators and for sgn(αy) in Ey)."""
    x = jnp.asarray(x)
    return jnp.where(x >= 0, jnp.ones_like(x), -jnp.ones_like(x))


def sign0(x: ArrayLike) -> Array:
    """Sign with sign(0) = 0 (MATLAB ``sign``; used for sgn(κx) in Ex, book 4.E14)."""
    return jnp.sign(x)


def guarded_div(num: ArrayLike, den: ArrayLike, eps: float) -> Array:
    """``num / (den + eps·sgn(den))``: the ε-guarded division of the Magic Formula (never divides by zero)."""
    return num / (den + eps * sgn(den))


def cos_atan(x: ArrayLike) -> Array:
    """cos(atan(x)) = 1/sqrt(1 + x²), smooth everywhere."""
    x = jnp.asarray(x)
    return 1.0 / jnp.sqrt(1.0 + x * x)


def safe_hypot(x: ArrayLike, y: ArrayLike) -> Array:
    """sqrt(x² + y²) with a zero (not NaN) gradient at x = y = 0 (double-``where``)."""
    s = jnp.asarray(x) ** 2 + jnp.asarray(y) ** 2
    positive = s > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, s, 1.0)), 0.0)


def signed_combined_slip(alpha: ArrayLike, b: ArrayLike) -> Array:
    """sign(α)·atan(sqrt(tan²α + b²)) (book 4.E77/4.E78, sign(0) = 0 as in MFeval).

    Equal to ``alpha`` with its exact gradient wherever b = 0, and NaN-free at α = b = 0.
    """
    alpha = jnp.asarray(alpha)
    b = jnp.asarray(b)
    zero = b == 0
    return jnp.where(zero, alpha, sign0(alpha) * jnp.arctan(safe_hypot(jnp.tan(alpha), jnp.where(zero, 1.0, b))))
