"""The `smoothing` lap option (m/s) on the bundled six-gear FSAE example: exact at 0, the lap time converges to
the exact one as it shrinks, finite gradients equal to central differences of the smoothed lap, and the
command-line option (`optimise` on the smoothed model: tests/jaxlap/test_optimise.py)."""

import dataclasses

import jax
import numpy as np
import pytest

import jaxlap
from jaxlap import examples
from jaxlap._sensitivity_cli import _lap_options
from jaxlap.cli import build_parser

MESH = 5.0  # m
# Final drives from a tall gearing to one whose top speed (about 29 m/s) the straights reach: the lap then runs
# through the shifts and into the rev limiter.
FINAL_DRIVES = (2.6, 3.0, 3.55, 4.4)


@pytest.fixture(scope="module")
def car_track():
    car = dataclasses.replace(jaxlap.load_vehicle(examples.vehicle), tyre_front=None, tyre_rear=None)
    return car, jaxlap.load_track(examples.track, mesh_size=MESH)


def lap(car, track, fd, smoothing):
    return jaxlap.lap_time(jaxlap.with_params(car, final_drive=fd), track, smoothing=smoothing)


@pytest.fixture(scope="module")
def gradients(car_track):
    """s -> compiled (lap time, dT/dfd) of the final drive, shared by the tests."""
    car, track = car_track
    return {s: jax.jit(jax.value_and_grad(lambda fd, s=s: lap(car, track, fd, s))) for s in (0.1, 1.0)}


def test_zero_is_the_exact_model(car_track):
    car, track = car_track
    exact = float(jaxlap.lap_time(car, track))
    assert float(jaxlap.lap_time(car, track, smoothing=0.0)) == exact
    assert float(jaxlap.lap_time(car, track, smoothing=0)) == exact
    with pytest.raises(ValueError, match="smoothing"):
        jaxlap.lap_time(car, track, smoothing=-1.0)


def test_lap_time_converges_to_the_exact_one(car_track):
    """|bias| falls monotonically as smoothing -> 0, to round-off at 1 mm/s."""
    car, track = car_track
    exact = float(jaxlap.lap_time(car, track))
    bias = [abs(float(jaxlap.lap_time(car, track, smoothing=s)) - exact) for s in (1.0, 0.1, 0.01, 0.001)]
    assert all(a >= b for a, b in zip(bias, bias[1:])), bias
    assert bias[0] > 1e-4 and bias[-1] < 1e-6, bias


@pytest.mark.parametrize("s", [0.1, 1.0])
def test_gradients_finite_and_equal_to_central_differences(car_track, gradients, s):
    """dT/dfd is finite at every final drive (through the shifts and at the rev limiter) and equals central
    differences of the smoothed lap time."""
    car, track = car_track
    value_and_grad = gradients[s]
    top_speeds = [
        float(jaxlap.solver.rev_limited_top_speed(jaxlap.with_params(car, final_drive=fd).vehicle))
        for fd in FINAL_DRIVES
    ]
    assert min(top_speeds) < 30.0 < max(top_speeds)  # m/s
    for fd in FINAL_DRIVES:
        value, grad = map(float, value_and_grad(fd))
        assert np.isfinite(value) and np.isfinite(grad), fd
        h = 1e-5 * fd
        central = (float(lap(car, track, fd + h, s)) - float(lap(car, track, fd - h, s))) / (2 * h)
        assert grad == pytest.approx(central, rel=2e-3, abs=1e-5), fd


def test_command_line_option():
    parser = build_parser()
    for command in (["lap"], ["sensitivity"], ["sweep", "--param", "mass=200:300:3"], ["optimise", "--wrt", "mass"]):
        args = parser.parse_args([*command, "--smoothing", "0.5"])
        assert args.smoothing == 0.5
    assert _lap_options(parser.parse_args(["optimise", "--wrt", "mass"]))["smoothing"] == 0.0
    assert parser.parse_args(["optimise", "--wrt", "mass"]).polish_steps is None  # optimise's default
    assert parser.parse_args(["optimise", "--wrt", "mass", "--smoothing", "1", "--polish-steps", "7"]).polish_steps == 7
