"""The passes' linear-recurrence derivative rule equals plain AD through the `lax.scan` to round-off."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver
import solver._passes as passes

from . import reference

CHANNELS = ("speed", "long_acc", "lat_acc", "throttle", "brake_pressure")


def hilly_track(closed: bool, n: int = 240) -> solver.Track:
    """Straights, left and right corners of several radii, a hill and some banking (1 m mesh)."""
    s = np.arange(n, dtype=float)
    curvature = np.zeros(n)
    for start, length, radius in [(20, 25, 9.0), (70, 15, -6.0), (110, 40, 25.0), (170, 20, -12.0), (205, 10, 7.0)]:
        curvature[start : start + length] = 1 / radius
    grade = 0.04 * np.sin(2 * np.pi * s / n)
    return solver.Track(
        distance=jnp.asarray(s),
        dx=jnp.ones(n),
        curvature=jnp.asarray(curvature),
        elevation=jnp.asarray(np.cumsum(np.sin(grade))),
        inclination=jnp.asarray(grade),
        banking=jnp.asarray(0.03 * np.cos(2 * np.pi * s / n)),
        grip=jnp.asarray(1.0 - 0.05 * (s > n / 2)),
        sector=jnp.ones(n, int),
        closed=closed,
    )


def derivatives(vehicle, track, flat_apex, plain, monkeypatch):
    """Reverse-mode gradient of the lap time w.r.t. every vehicle number, and forward-mode tangents of the
    channels along one direction of all of them, with the custom rule or with plain AD through the scans."""
    monkeypatch.setattr(passes, "_PLAIN_SCAN_AD", plain)

    def solve(v):
        return solver.solve_lap(v, track, flat_apex=flat_apex)

    direction = jax.tree.map(lambda x: 1e-3 * jnp.cos(jnp.arange(jnp.size(x)).reshape(jnp.shape(x)) + 1.0), vehicle)

    @jax.jit  # a new function per call: the flag is read when it is traced
    def run(v):
        grad = jax.grad(lambda v: solve(v).lap_time)(v)
        _, tangents = jax.jvp(lambda v: {c: solve(v).channels[c] for c in CHANNELS}, (v,), (direction,))
        return grad, tangents

    return run(vehicle)


@pytest.mark.parametrize(("closed", "flat_apex"), [(True, True), (False, False)])
def test_rule_equals_plain_ad(closed, flat_apex, monkeypatch):
    vehicle = jax.tree.map(lambda x: jnp.asarray(x, float), reference.simple_vehicle())
    track = hilly_track(closed)
    lap_time = float(solver.solve_lap(vehicle, track, flat_apex=flat_apex).lap_time)
    assert np.isfinite(lap_time)
    grad, tangents = derivatives(vehicle, track, flat_apex, False, monkeypatch)
    grad_plain, tangents_plain = derivatives(vehicle, track, flat_apex, True, monkeypatch)
    for name in solver.VEHICLE_NUMBERS:
        x = np.abs(np.asarray(getattr(vehicle, name))).reshape(-1)
        got, want = np.asarray(getattr(grad, name)).reshape(-1), np.asarray(getattr(grad_plain, name)).reshape(-1)
        # Compared as elasticities (x/T dT/dx): what a change of the parameter does to the lap time.
        np.testing.assert_allclose(got * x / lap_time, want * x / lap_time, rtol=0, atol=1e-12, err_msg=name)
    assert max(np.abs(np.asarray(getattr(grad_plain, n))).max() for n in ("mass", "cl", "final_drive")) > 0
    for c in CHANNELS:
        want = np.asarray(tangents_plain[c])
        assert np.abs(want).max() > 0, c
        np.testing.assert_allclose(tangents[c], want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=c)


def test_reference_lap_rule_equals_plain_ad(shared, monkeypatch):
    """The FSAE endurance case: drag-compensated corners, apex plateaus, 1825 points."""
    vehicle = jax.tree.map(lambda x: jnp.asarray(x, float), reference.vehicle_from_reference(shared, "fsae"))
    track = reference.track_from_reference(shared, "fsae")
    lap_time = float(solver.solve_lap(vehicle, track).lap_time)
    got = derivatives(vehicle, track, True, False, monkeypatch)[0]
    want = derivatives(vehicle, track, True, True, monkeypatch)[0]
    for name in solver.VEHICLE_NUMBERS:
        x = np.abs(np.asarray(getattr(vehicle, name), float)).reshape(-1)
        g, w = np.asarray(getattr(got, name)).reshape(-1), np.asarray(getattr(want, name)).reshape(-1)
        np.testing.assert_allclose(g * x / lap_time, w * x / lap_time, rtol=0, atol=1e-12, err_msg=name)
