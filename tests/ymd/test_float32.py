"""float32 works: the dtype is kept and the results agree with float64."""

import jax
import jax.numpy as jnp
import numpy as np

import ymd

from .cars import as_float32, chassis

OPTIONS = ymd.Options()


def test_diagram_and_steady_mu_in_float32():
    car64 = chassis()
    car32 = as_float32(car64)
    steer = jnp.deg2rad(jnp.array([-6.0, 0.0, 4.0, 10.0]))
    slip = jnp.deg2rad(jnp.array([-5.0, -1.0, 3.0]))
    diagram = jax.jit(ymd.diagram, static_argnums=4)
    d64 = diagram(car64, 16.0, steer, slip, OPTIONS)
    d32 = diagram(car32, jnp.float32(16.0), steer.astype(jnp.float32), slip.astype(jnp.float32), OPTIONS)
    assert d32.lat_acc.dtype == jnp.float32 and d32.derivatives["trim"]["dN_dbeta"].dtype == jnp.float32
    assert bool(jnp.all(d32.converged))
    np.testing.assert_allclose(d32.lat_acc, d64.lat_acc, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(d32.yaw_moment, d64.yaw_moment, rtol=1e-4, atol=0.05)
    for where in ("trim", "limit"):
        for name in ymd.DERIVATIVE_NAMES:
            np.testing.assert_allclose(d32.derivatives[where][name], d64.derivatives[where][name], rtol=1e-3)

    speeds = jnp.array([12.0, 20.0])
    steer, slip = jnp.deg2rad(jnp.linspace(0, 12, 7)), jnp.deg2rad(jnp.linspace(-6, 6, 7))
    steady = jax.jit(ymd.steady_mu, static_argnums=5)
    mu64 = steady(car64, speeds, 16.0, steer, slip, OPTIONS)
    f32 = lambda x: x.astype(jnp.float32)  # noqa: E731
    mu32 = steady(car32, f32(speeds), jnp.float32(16.0), f32(steer), f32(slip), OPTIONS)
    assert mu32.mu.dtype == jnp.float32
    np.testing.assert_allclose(mu32.mu_per_speed, mu64.mu_per_speed, rtol=1e-5)
