"""Constants and safe math of the four-wheel model."""

import jax.numpy as jnp

G = 9.81  # m/s², the value of the lap solver (OpenLAP); tests/ymd check that the two agree


def safe_div(num, den, fallback=0.0):
    """num / den where den != 0, else ``fallback``, without NaN cotangents from the unused branch."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)
