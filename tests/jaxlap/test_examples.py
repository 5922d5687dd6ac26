"""Tests of the bundled example car, autocross track and skidpad."""

import importlib.util
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import openpyxl
import pytest

from jaxlap import examples
from jaxlap.io.vehicle_workbook import load_vehicle

REPO = examples.vehicle.parents[2]


def shape(path):
    rows = openpyxl.load_workbook(path)["Shape"].iter_rows(min_row=2, values_only=True)
    return [row[:3] for row in rows if row[0] is not None]


def test_example_car():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        car = load_vehicle(examples.vehicle)
    v = car.vehicle
    assert car.extra_rows == () and v.drive == "RWD" and 5 <= v.n_gears <= 6
    assert 280 <= float(v.mass) <= 320 and 55 <= float(np.max(v.engine_torque)) <= 65
    assert float(v.engine_speed[-1]) * 60 / (2 * math.pi) == pytest.approx(13000)
    assert -3.5 <= float(v.cl) <= -3.0 and -1.4 <= float(v.cd) <= -1.2
    assert float(v.tyre_radius) == pytest.approx(0.228)
    top = float(v.engine_speed[-1] / (v.primary_drive * v.gear_ratios[-1] * v.final_drive) * v.tyre_radius)
    assert 35 < top < 45  # rev-limited top speed, m/s
    # the four-wheel rows and the bundled tyre on both axles
    assert car.has_tyre_models and car.tyre_front.name == car.tyre_rear.name == examples.tyre.name
    assert 0.2 < float(car.cg_height) < 0.35 and 1.1 < float(car.track_front) < 1.3
    assert float(car.tyre_pressure_front) == float(car.tyre_pressure_rear) == pytest.approx(83e3)
    assert float(car.camber_front) < 0


def test_example_track_shape():
    rows = shape(examples.track)
    lengths = np.array([length for _, length, _ in rows])
    assert 900 < lengths.sum() < 1100
    straights = lengths[[kind == "Straight" for kind, _, _ in rows]]
    assert straights.max() <= 80
    radii = [radius for kind, _, radius in rows if kind != "Straight"]
    assert 4.5 <= min(radii) <= 6
    turn = sum(
        {"Left": 1, "Right": -1}.get(kind, 0) * length / radius if radius else 0 for kind, length, radius in rows
    )
    assert turn == pytest.approx(2 * math.pi)
    # every corner is entry (1 m) + middle + exit (1 m) at one radius
    corners = [row for row in rows if row[0] != "Straight"]
    for i in range(0, len(corners), 3):
        entry, middle, end = corners[i : i + 3]
        assert entry[0] == middle[0] == end[0] and entry[2] == middle[2] == end[2]
        assert entry[1] == end[1] == 1.0 and middle[1] > 1.0


def test_example_tracks_load():
    track_io = pytest.importorskip("jaxlap.io.track")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        track = track_io.load_track(examples.track)
        skidpad = track_io.load_track(examples.skidpad)
    assert track.closed and track.n_sectors == 3
    assert 2 <= float(np.ptp(track.elevation)) <= 6
    assert float(np.max(np.abs(track.curvature))) == pytest.approx(1 / 5)
    assert skidpad.closed and float(skidpad.length) == pytest.approx(4 * math.pi * 9.125)
    # constant curvature through the middle of each circle, right first
    distance, curvature = np.asarray(skidpad.distance), np.asarray(skidpad.curvature)
    circle = 2 * math.pi * 9.125
    right = (distance > 1) & (distance < circle - 1)
    left = (distance > circle + 1) & (distance < 2 * circle - 1)
    np.testing.assert_allclose(curvature[right], -1 / 9.125, rtol=1e-12)
    np.testing.assert_allclose(curvature[left], 1 / 9.125, rtol=1e-12)


def test_examples_are_up_to_date(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("make_examples", REPO / "scripts" / "make_examples.py")
    if spec is None or not (REPO / "scripts" / "make_examples.py").exists():
        pytest.skip("scripts/ not available (installed package)")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "OUT", tmp_path)
    module.main()
    for name in ("fsae_car.xlsx", "fsae_track.xlsx", "fsae_skidpad.xlsx"):
        ours, bundled = (
            openpyxl.load_workbook(tmp_path / name),
            openpyxl.load_workbook(examples.vehicle.parent / name),
        )
        assert ours.sheetnames == bundled.sheetnames
        for sheet in ours.sheetnames:
            assert list(ours[sheet].values) == list(bundled[sheet].values), (name, sheet)


def test_reading_the_example_files_compiles_nothing():
    """The readers put arrays on the device and compute the speed grid on the host: an eager JAX operation would
    compile (or load from the cache) on its own, each a few tens of milliseconds of every CLI command."""
    code = "import jaxlap; jaxlap.load_vehicle(jaxlap.examples.vehicle); jaxlap.load_track(jaxlap.examples.track)"
    env = {**os.environ, "JAX_LOG_COMPILES": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=REPO)
    assert "Compiling" not in out.stderr, out.stderr[:2000]
