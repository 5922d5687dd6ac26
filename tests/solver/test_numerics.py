"""The solver's guarded numerics against independent references."""

import jax
import jax.numpy as jnp
import numpy as np

from solver._numerics import interp_zero_outside

# A torque-curve-like table with a repeated knot (a step), queried at its knots, between them, at its ends and
# outside it.
XP = np.array([0.0, 50.0, 120.0, 120.0, 300.0, 410.5])
FP = np.array([80.0, 95.0, 110.0, 104.0, 90.0, 60.0])
X = np.concatenate([XP, [-1e-9, -3.0, 1e-12, 25.0, 119.999, 120.001, 200.0, 410.4999, 410.5 + 1e-9, 500.0]])


def test_interp_zero_outside_equals_numpy_interp_with_zero_outside():
    got = np.asarray(interp_zero_outside(jnp.asarray(X), jnp.asarray(XP), jnp.asarray(FP)))
    np.testing.assert_allclose(got, np.interp(X, XP, FP, left=0.0, right=0.0), rtol=1e-15, atol=0)


def test_interp_zero_outside_derivatives_equal_jnp_interp_and_are_finite_at_a_repeated_knot():
    def ours(x, fp):
        return jnp.sum(interp_zero_outside(x, jnp.asarray(XP), fp) ** 2)

    def theirs(x, fp):
        return jnp.sum(jnp.interp(x, jnp.asarray(XP), fp, left=0.0, right=0.0) ** 2)

    args = (jnp.asarray(X), jnp.asarray(FP))
    for got, want in zip(jax.grad(ours, argnums=(0, 1))(*args), jax.grad(theirs, argnums=(0, 1))(*args)):
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12)
