"""The NumPy reference of `benchmarks/bench_ymd.py` computes the engine's algorithm (its timings compare like with
like): the same fixed points over a yaw moment diagram whose corners lift a wheel, and the same steady-state mu."""

import jax.numpy as jnp
import numpy as np
import pytest

import tyre
import ymd
from jaxlap import examples
from ymd._chassis import axles
from ymd._model import wheel_loads

bench = pytest.importorskip("benchmarks.bench_ymd", reason="benchmarks/ not available (installed package)")


@pytest.fixture(scope="module")
def car():
    model = tyre.load_tir(examples.tyre)  # a left tyre: the reference takes the car's right-hand one
    chassis = ymd.Chassis(**{k: jnp.asarray(v) for k, v in bench.CAR.items()}, tyre_front=model, tyre_rear=model)
    return chassis, {k: float(v) for k, v in tyre.right_hand(model).params.items()}


def test_the_diagram_equals_the_engines(car):
    chassis, p = car
    steer, slip = np.deg2rad(np.linspace(-12, 12, 9)), np.deg2rad(np.linspace(-8, 8, 9))
    points = ymd.grid(chassis, jnp.asarray(bench.SPEED), jnp.asarray(steer), jnp.asarray(slip), ymd.Options())
    a, n, _, ok = bench.np_fixed_point(bench.CAR, p, bench.SPEED, steer[:, None], slip[None, :])
    np.testing.assert_array_equal(np.asarray(points.converged), ok)
    np.testing.assert_allclose(np.asarray(points.lat_acc)[ok], a[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(points.yaw_moment)[ok], n[ok], rtol=0, atol=1e-6)
    # the diagram's corners lift an inner wheel (where the reference once kept loading the outer one past the axle
    # load)
    loads, _ = wheel_loads(axles(chassis, jnp.asarray(bench.SPEED)), jnp.asarray(np.max(np.abs(a[ok]))))
    assert float(jnp.min(loads)) == 0.0


def test_the_steady_mu_equals_the_engines(car):
    chassis, p = car
    speeds, steer, slip = (
        np.asarray([10.0, 16.0, 25.0]),
        np.deg2rad(np.arange(0, 21, 4.0)),
        np.deg2rad(np.arange(-15, 16, 3.0)),
    )
    got = ymd.steady_mu(
        chassis, jnp.asarray(speeds), jnp.asarray(16.0), jnp.asarray(steer), jnp.asarray(slip), ymd.Options()
    )
    mu, per_speed = bench.np_steady_mu(bench.CAR, p, speeds, steer, slip)
    assert float(got.mu) == pytest.approx(mu, rel=1e-12)
    np.testing.assert_allclose(np.asarray(got.mu_per_speed), per_speed, rtol=1e-12)
