"""The passes' linear-recurrence derivative rule equals plain AD through the `lax.scan` to round-off.

Marked slow: the default suite runs this file in a process of its own (`test_passes_jvp_own_process.py`), so
that its plain-AD compilations, the suite's largest, do not add to the memory mappings of the main process.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver
import solver._passes as passes

from . import reference

pytestmark = pytest.mark.slow

CHANNELS = ("speed", "long_acc", "lat_acc", "throttle", "brake_pressure")


def hilly_track(closed: bool, n: int = 240) -> solver.Mesh:
    """Straights, left and right corners of several radii, a hill and some banking (1 m mesh)."""
    s = np.arange(n, dtype=float)
    curvature = np.zeros(n)
    for start, length, radius in [(20, 25, 9.0), (70, 15, -6.0), (110, 40, 25.0), (170, 20, -12.0), (205, 10, 7.0)]:
        curvature[start : start + length] = 1 / radius
    grade = 0.04 * np.sin(2 * np.pi * s / n)
    return solver.Mesh(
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


def derivatives(vehicle, track, flat_apex, plain, monkeypatch, channels=True):
    """The lap time (s), its reverse-mode gradient w.r.t. every vehicle number and (with `channels`) forward-mode
    tangents of the channels along one direction of all of them, with the custom rule or with plain AD through
    the scans. One compilation each."""
    monkeypatch.setattr(passes, "_PLAIN_SCAN_AD", plain)

    def solve(v):
        return solver.solve_lap(v, track, flat_apex=flat_apex)

    direction = jax.tree.map(lambda x: 1e-3 * jnp.cos(jnp.arange(jnp.size(x)).reshape(jnp.shape(x)) + 1.0), vehicle)

    @jax.jit  # a new function per call: the flag is read when it is traced
    def run(v):
        lap_time, grad = jax.value_and_grad(lambda v: solve(v).lap_time)(v)
        if not channels:
            return lap_time, grad, {}
        return lap_time, grad, jax.jvp(lambda v: {c: solve(v).channels[c] for c in CHANNELS}, (v,), (direction,))[1]

    lap_time, grad, tangents = run(vehicle)
    return float(lap_time), grad, tangents


def assert_same_gradient(vehicle, lap_time, got, want):
    """Equal as elasticities (x/T dT/dx, what a relative change of each number does to the lap time)."""
    for name in solver.VEHICLE_NUMBERS:
        x = np.abs(np.asarray(getattr(vehicle, name))).reshape(-1)
        g, w = np.asarray(getattr(got, name)).reshape(-1), np.asarray(getattr(want, name)).reshape(-1)
        np.testing.assert_allclose(g * x / lap_time, w * x / lap_time, rtol=0, atol=1e-12, err_msg=name)
    assert max(np.abs(np.asarray(getattr(want, n))).max() for n in ("mass", "cl", "final_drive")) > 0


def test_rule_equals_plain_ad_open_track(monkeypatch):
    """Standing start, no flat apex: the gradient of the lap time and the tangents of every channel the passes
    produce (the closed lap with the flat apex is the reference case below)."""
    vehicle = jax.tree.map(lambda x: jnp.asarray(x, float), reference.simple_vehicle())
    track = hilly_track(closed=False)
    lap_time, grad, tangents = derivatives(vehicle, track, False, False, monkeypatch)
    assert np.isfinite(lap_time)
    _, grad_plain, tangents_plain = derivatives(vehicle, track, False, True, monkeypatch)
    assert_same_gradient(vehicle, lap_time, grad, grad_plain)
    for c in CHANNELS:
        want = np.asarray(tangents_plain[c])
        assert np.abs(want).max() > 0, c
        np.testing.assert_allclose(tangents[c], want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=c)


def test_reference_lap_rule_equals_plain_ad(shared, monkeypatch):
    """The FSAE endurance case, closed with the flat apex: drag-compensated corners, apex plateaus, 1825 points."""
    vehicle = jax.tree.map(lambda x: jnp.asarray(x, float), reference.vehicle_from_reference(shared, "fsae"))
    track = reference.track_from_reference(shared, "fsae")
    lap_time, got, _ = derivatives(vehicle, track, True, False, monkeypatch, channels=False)
    want = derivatives(vehicle, track, True, True, monkeypatch, channels=False)[1]
    assert_same_gradient(vehicle, lap_time, got, want)
