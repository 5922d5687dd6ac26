"""Steady-state μ: the friction limit of a balanced car, gradients, the original tool's steer window and weights."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ymd
from ymd._steady_mu import _window_choice

from .cars import chassis, fsae_tyre

OPTIONS = ymd.Options()
STEADY_MU = jax.jit(ymd.steady_mu, static_argnums=5, static_argnames="narrow_steer")


@pytest.mark.parametrize("grip_scaling", ["friction", pytest.param("force", marks=pytest.mark.slow)])
def test_load_independent_tyre_without_load_transfer_gives_tyre_mu_times_grip_factor(grip_scaling):
    # μy = PDY1 = 3 at every load and pressure; no CG height (no load transfer); aero balance = weight balance.
    # A stiff tyre peaks at a small slip angle, so the front forces point almost along the body y axis.
    model = fsae_tyre(PDY2=0.0, PPY3=0.0, PPY4=0.0, PKY1=-300.0)
    car = chassis(
        model, grip_scaling, cg_height=0.0, roll_centre_front=0.0, roll_centre_rear=0.0, front_aero_fraction=0.47,
        camber_front=0.0, camber_rear=0.0, camber_gain_front=0.0, camber_gain_rear=0.0,
    )  # fmt: skip
    steer = jnp.deg2rad(jnp.linspace(0.0, 8.0, 17))
    slip = jnp.deg2rad(jnp.linspace(-6.0, 6.0, 13))
    result = STEADY_MU(car, jnp.array([26.0, 32.0]), 16.0, steer, slip, OPTIONS, narrow_steer=False)
    limit = 3.0 * 0.75
    assert bool(jnp.all(result.found))
    assert np.all(np.asarray(result.mu_per_speed) <= limit * (1 + 1e-9))
    # the only loss is the front force's direction: μ·cos δ on the limiting axle
    np.testing.assert_allclose(result.mu_per_speed, limit * np.cos(result.steer), rtol=1e-3)
    np.testing.assert_allclose(result.mu, limit, rtol=4e-3)


@pytest.fixture(scope="module")
def small_problem():
    car = chassis()
    speeds = jnp.array([10.0, 16.0, 22.0])
    steer = jnp.deg2rad(jnp.linspace(0.0, 16.0, 9))
    slip = jnp.deg2rad(jnp.linspace(-8.0, 8.0, 9))
    return car, speeds, steer, slip


def test_steady_mu_gradient_matches_central_differences(small_problem):
    car, speeds, steer, slip = small_problem
    fields = lambda c: (c.cg_height, c.track_front, c.roll_stiffness_front, c.camber_front, c.tyre_grip_factor)  # noqa: E731

    def mu(values):
        changed = eqx.tree_at(fields, car, tuple(values[:5]))
        changed = eqx.tree_at(lambda c: c.tyre_rear.params["LMUY"], changed, values[5])
        return ymd.steady_mu(changed, speeds, 16.0, steer, slip, OPTIONS).mu

    p0 = jnp.stack([*fields(car), car.tyre_rear.params["LMUY"]])
    value, grad = jax.jit(jax.value_and_grad(mu))(p0)
    assert 1.0 < float(value) < 2.5
    f = jax.jit(mu)
    for i in range(p0.shape[0]):
        h = 1e-6 * abs(float(p0[i])) if float(p0[i]) != 0 else 1e-6
        e = jnp.zeros_like(p0).at[i].set(h)
        fd = (f(p0 + e) - f(p0 - e)) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-5, atol=1e-7, err_msg=str(i))
    assert grad[0] < 0  # a higher CG transfers more load: less grip from load-sensitive tyres


def test_steer_window_narrows_and_falls_back():
    # The rule: window = best ± max(distance from the best to the nearer window edge, 2 columns).
    mu = jnp.array(
        [
            [0.1, 0.2, 0.3, 0.4, 0.5, 0.9, 0.3, 0.1],  # full window: best 5, next window [3, 7]
            [0.9, 0.1, 0.2, 0.3, 0.7, 0.5, 0.6, 0.1],  # column 0 is outside: best 4, next window [2, 6]
            [0.9, 0.1, 0.2, 0.3, 0.7, 0.5, 0.6, 0.1],  # a repeated speed: same answer, same window
            [0.9, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.95],  # column 7 is outside: best 6, next window [4, 7]
            [0.9, 0.5, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8],  # no zero crossing in [4, 7]: the full window, best 0
        ]
    )
    found = jnp.ones_like(mu, dtype=bool).at[4, 4:].set(False)
    speeds = jnp.array([6.0, 8.0, 8.0, 10.0, 12.0])
    index, any_found = _window_choice(mu, found, speeds, True)
    np.testing.assert_array_equal(index, [5, 4, 4, 6, 0])
    assert bool(jnp.all(any_found))
    index, _ = _window_choice(mu, found, speeds, False)
    np.testing.assert_array_equal(index, [5, 0, 0, 7, 0])
    none = _window_choice(mu, jnp.zeros_like(found), speeds, True)[1]
    assert not bool(jnp.any(none))


def test_speed_weights_peak_at_the_weighting_speed():
    np.testing.assert_allclose(ymd.speed_weights(jnp.array([5.0, 15.5, 16.0, 20.0]), 16.0), [16 / 11, 16, 16, 4])
