"""`jaxlap.sweep`: equal to a Python loop of lap times, sharded equal to unsharded, across processes with
`jax.distributed`, failures flagged; and the `jaxlap sweep` command."""

import csv
import dataclasses
import json
import os
import socket
import subprocess
import sys
import warnings

import numpy as np
import pytest

import jaxlap
from jaxlap import examples
from jaxlap.cli import main

MESH = 5.0  # m: a coarse mesh keeps the tests fast (the lap still has every corner)
AXES = {"cl": [-3.5, -2.5, -1.5], "aero_efficiency": [2.0, 3.0]}
SETUP = f"""
import jax
jax.config.update("jax_enable_x64", True)
import dataclasses, json, numpy as np, jaxlap
from jaxlap import examples
car = dataclasses.replace(jaxlap.load_vehicle(examples.vehicle), tyre_front=None, tyre_rear=None)
track = jaxlap.load_track(examples.track, mesh_size={MESH})
def dump(r):
    print("RESULT " + json.dumps({{"lap": r.lap_time.tolist(), "sectors": r.sector_times.tolist(),
                                  "devices": jax.device_count(), "processes": jax.process_count()}}))
"""


@pytest.fixture(scope="module")
def car_track():
    return dataclasses.replace(
        jaxlap.load_vehicle(examples.vehicle), tyre_front=None, tyre_rear=None
    ), jaxlap.load_track(examples.track, mesh_size=MESH)


@pytest.fixture(scope="module")
def grid(car_track):
    car, track = car_track
    return jaxlap.sweep(car, track, AXES, sectors=True)


def test_grid_equals_a_loop_of_lap_times(car_track, grid):
    car, track = car_track
    assert grid.lap_time.shape == (3, 2) and grid.sector_times.shape == (3, 2, 3) and grid.ok.all()
    for i, cl in enumerate(AXES["cl"]):
        for j, efficiency in enumerate(AXES["aero_efficiency"]):
            c = jaxlap.with_params(car, cl=cl, cd=-abs(cl) / efficiency)  # CD < 0 in OpenLAP's convention
            sol = jaxlap.solve(c, track).solution
            assert grid.lap_time[i, j] == pytest.approx(float(sol.lap_time), rel=1e-13)
            np.testing.assert_allclose(grid.sector_times[i, j], sol.sector_times, rtol=1e-13)
    assert grid.baseline_lap_time == pytest.approx(float(jaxlap.lap_time(car, track)), rel=1e-14)
    np.testing.assert_allclose(grid.percent_of_baseline, 100 * grid.lap_time / grid.baseline_lap_time)
    assert grid.baseline == {"cl": pytest.approx(float(car.cl)), "aero_efficiency": pytest.approx(car.cl / car.cd)}


def test_zipped_custom_axis_and_failed_cases(car_track):
    """A Python function of the car as an axis; a NaN value fails that case only."""
    car, track = car_track

    def ballast(c, kg):
        return jaxlap.with_params(c, mass=c.mass + kg)

    cl = [-3.0, np.nan, -2.0, -3.0, -2.5]
    kg = [0.0, 10.0, 20.0, 30.0, 40.0]
    with pytest.warns(UserWarning, match=r"sweep axis 'cl': 1 of 5 values \(nan\) outside its range, a finite"):
        r = jaxlap.sweep(car, track, {"cl": cl, "ballast": (kg, ballast)}, grid=False)
    np.testing.assert_array_equal(r.ok, [True, False, True, True, True])
    assert np.isinf(r.lap_time[1]) and r.baseline["ballast"] is None
    for i in np.flatnonzero(r.ok):
        expected = jaxlap.lap_time(jaxlap.with_params(car, cl=cl[i], mass=float(car.mass) + kg[i]), track)
        assert r.lap_time[i] == pytest.approx(float(expected), rel=1e-13)


def test_unknown_axis_is_a_value_error(car_track):
    with pytest.raises(ValueError, match="unknown parameter 'downforce'"):
        jaxlap.sweep(*car_track, {"downforce": [1.0, 2.0]})


def test_a_vector_axis_takes_a_vector_per_case_and_an_axis_is_given_once(car_track, capsys):
    with pytest.raises(ValueError, match=r"'gear_ratios': a vector parameter \(6 values on this car\) takes a vector"):
        jaxlap.sweep(*car_track, {"gear_ratios": [2.0, 3.0]})
    one_gear = jaxlap.with_params(car_track[0], gear_ratios=[3.0])
    with pytest.raises(
        ValueError, match=r"a vector parameter \(1 value on this car\) .* shape \(cases, n\), got shape \(2,\)"
    ):
        jaxlap.sweep(one_gear, car_track[1], {"gear_ratios": [2.0, 3.0]})
    with pytest.raises(ValueError, match="'cl_area': .* is >= 0 .* got -3"):
        jaxlap.sweep(*car_track, {"cl_area": [-3.0, 3.0]})
    with pytest.raises(ValueError, match=r"'aero_efficiency': \|CL/CD\| is > 0, got 0"):
        jaxlap.sweep(*car_track, {"aero_efficiency": [2.0, 0.0]})
    # Checked before anything compiles: a torque curve of the wrong length, a function without its values.
    points = car_track[0].engine_torque.size
    with pytest.raises(
        ValueError, match=f"'engine_torque': the car's torque curve has {points} points .* got 3 per case"
    ):
        jaxlap.sweep(*car_track, {"engine_torque": np.full((1, 3), 60.0)})
    with pytest.raises(ValueError, match=r"'ballast': a function axis is \(values, setter\(car, value\) -> car"):
        jaxlap.sweep(*car_track, {"ballast": lambda car, value: car})
    assert main(["sweep", "--param", "mass=250:300:3", "--param", "mass=200:210:2"]) == 2
    assert "--param mass given more than once" in capsys.readouterr().err


def _run(code: str, env: dict) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", code],
        env={**os.environ, **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _result(proc: subprocess.Popen, timeout: float = 300) -> dict:
    try:
        out, _ = proc.communicate(timeout=timeout)
    finally:
        proc.kill()
    assert proc.returncode == 0, out[-3000:]
    return json.loads(next(line for line in out.splitlines() if line.startswith("RESULT "))[7:])


def test_two_processes_of_two_host_devices_equal_one_device(grid):
    """`jax.distributed` with two processes on 127.0.0.1, each with two CPU host devices: the chunks (4 cases,
    one per device) are sharded over all four devices and every process gathers the whole sweep, equal to the
    one-device sweep of this process."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    init = (
        "import os, jax\n"
        f"jax.distributed.initialize('127.0.0.1:{port}', num_processes=2, process_id=int(os.environ['PID']))\n"
    )
    code = f"dump(jaxlap.sweep(car, track, {AXES!r}, sectors=True, chunk_size=4))"
    env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    procs = [_run(init + SETUP + code, {**env, "PID": str(i)}) for i in range(2)]
    try:
        results = [_result(p) for p in procs]
    finally:
        for p in procs:
            p.kill()
    for got in results:
        assert got["processes"] == 2 and got["devices"] == 4
        np.testing.assert_allclose(got["lap"], grid.lap_time, rtol=1e-14)
        np.testing.assert_allclose(got["sectors"], grid.sector_times, rtol=1e-14)


def test_sweep_command_writes_grid_and_plots(tmp_path, capsys, grid):
    args = ["sweep", "--mesh-size", str(MESH), "--friction", "workbook", "--param", "cl=-3.5:-1.5:3"]
    args += ["--param", "aero_efficiency=2,3"]
    assert main([*args, "--sectors", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "6 cases, 0 failed" in out and "best lap" in out
    with open(tmp_path / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and float(rows[1]["aero_efficiency [-]"]) == 3.0
    np.testing.assert_allclose([float(r["lap_time [s]"]) for r in rows], grid.lap_time.reshape(-1), rtol=1e-12)
    saved = np.load(tmp_path / "sweep.npz")
    np.testing.assert_allclose(saved["percent_of_baseline"], grid.percent_of_baseline, rtol=1e-12)
    assert str(saved["unit_axis_aero_efficiency"]) == "-" and str(saved["unit_lap_time"]) == "s"
    assert float(saved["baseline_axis_cl"]) == grid.baseline["cl"]  # the car's own value, marked in the plots
    for name in ("sweep_contour.png", "sweep_surface.png"):
        assert (tmp_path / name).stat().st_size > 0
    one = ["sweep", "--mesh-size", str(MESH), "--friction", "workbook", "--param", "cl=-3.5:-1.5:6"]
    one += ["--param", "aero_efficiency=2.5"]
    assert main([*one, "--sectors", "--out", str(tmp_path)]) == 0  # a single-value axis: a line plot
    assert (tmp_path / "sweep_line.png").stat().st_size > 0
    saved = np.load(tmp_path / "sweep.npz")
    assert saved["baseline_sector_times"].shape == saved["sector_times"].shape[-1:]
    assert str(saved["unit_sector_times"]) == "s" and str(saved["unit_axis_cl"]) == "-"
    zipped = ["sweep", "--mesh-size", str(MESH), "--friction", "workbook", "--param", "cl=-3.5:-1.5:3", "--zip"]
    assert main([*zipped, "--param", "aero_efficiency=2:3:3", "--out", str(tmp_path / "zipped")]) == 0
    assert "no plots: they show one or two varied axes of a grid" in capsys.readouterr().out
    assert main(["sweep", "--param", "cl=1:2"]) == 2
    assert "START:STOP:N" in capsys.readouterr().err
    assert main(["sweep", "--param", "cl=-3.5:-1.5:1"]) == 2
    assert "has N = 1, which would sweep START alone and ignore STOP" in capsys.readouterr().err


def test_a_baseline_outside_the_grid_is_a_note_not_a_mark(grid, tmp_path, monkeypatch):
    """A mark outside the grid would stretch the contour's axes over empty space."""
    import matplotlib.figure

    from jaxlap.plots.sweep import plot_sweep

    limits = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, path, **kw: limits.append(fig.axes[0]))
    far = dataclasses.replace(grid, baseline={**grid.baseline, "cl": 10 * max(abs(v) for v in AXES["cl"])})
    plot_sweep(far, tmp_path)
    contour = limits[0]
    assert contour.get_xlim()[1] <= max(AXES["cl"]) + 1e-9
    assert any("outside the swept range" in text.get_text() for text in contour.texts)


def test_axes_that_contradict_each_other_are_errors(car_track):
    car, track = car_track
    with pytest.raises(ValueError, match=r"sweep axes 'aero_efficiency' and 'cd': aero_efficiency sets cd"):
        jaxlap.sweep(car, track, {"cd": [-1.0, -1.6], "aero_efficiency": [2.0, 3.0]})
    with pytest.raises(ValueError, match=r"sweep axes 'cl_area' and 'cl_scale'"):
        jaxlap.sweep(car, track, {"cl_area": [2.0, 3.0], "cl_scale": [1.0, 1.1]})
    with pytest.raises(ValueError, match=r"'aero_efficiency': the car has no downforce \(cl = 0\)"):
        jaxlap.sweep(jaxlap.with_params(car, cl=0.0), track, {"aero_efficiency": [2.0, 3.0]})
    with pytest.raises(ValueError, match=r"sweep axis 'mass': a scalar parameter takes one number per case, got "):
        jaxlap.sweep(car, track, {"mass": [[200.0, 210.0], [220.0, 230.0]]})
    with pytest.raises(ValueError, match=r"sweep axis 'mass': values must be numbers, got \['a'\]"):
        jaxlap.sweep(car, track, {"mass": ["a"]})


def test_a_failing_baseline_is_named_and_its_percentages_are_nan(car_track, capsys):
    car, track = car_track
    slow = jaxlap.with_params(car, final_drive=0.05)  # far too tall a gear to leave the start
    with pytest.warns(UserWarning, match=r"the baseline car fails, .* NaN: car .* cannot complete the lap"):
        r = jaxlap.sweep(slow, track, {"final_drive": [0.05, 3.0]})
    assert np.isinf(r.baseline_lap_time) and r.ok.tolist() == [False, True]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no inf / inf
        assert np.isnan(r.percent_of_baseline).all()
    args = ["sweep", "--mesh-size", str(MESH), "--friction", "workbook", "--set", "final_drive=0.05"]
    assert main([*args, "--param", "final_drive=0.05,3"]) == 0
    out = capsys.readouterr().out
    assert "baseline lap  failed" in out and "best lap" in out and "% of baseline" not in out
    assert "  failed        final_drive=0.05\n" in out and "--set NAME=VALUE for a parameter axis says why" in out
    assert main([*args, "--param", "mass=-5,-1"]) == 0
    out, err = capsys.readouterr()
    assert "2 cases, 2 failed" in out and "no case completed the lap" in out
    assert "  failed        mass=-5 kg; mass=-1 kg\n" in out
    assert "sweep axis 'mass': 2 of 2 values (-5, -1) outside its range, > 0 kg" in err and "usual span" not in err


def test_values_outside_the_usual_span_are_named():
    from jaxlap._sweep import _warn_of_unusual_values

    with pytest.warns(UserWarning, match=r"sweep axis 'mass': 250000 kg is outside 50..3000 kg, the usual span"):
        _warn_of_unusual_values({"mass": np.array([250.0, 250000.0])})  # grams typed for kg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_of_unusual_values({"mass": np.array([250.0, np.nan, -5.0])})  # out of range: named elsewhere


def _figure_axes(monkeypatch) -> list:
    import matplotlib.figure

    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, path, **kw: drawn.append(fig.axes[0]))
    return drawn


def test_a_baseline_off_the_plotted_slice_is_a_note(grid, tmp_path, monkeypatch):
    """A single-value axis at another value than the car's: the baseline lap is not on the plotted line."""
    from jaxlap.plots.sweep import plot_sweep

    drawn = _figure_axes(monkeypatch)
    sliced = dataclasses.replace(
        grid,
        axes={"cl": grid.axes["cl"], "aero_efficiency": grid.axes["aero_efficiency"][:1]},
        lap_time=grid.lap_time[:, :1],
        ok=grid.ok[:, :1],
        sector_times=grid.sector_times[:, :1],
        outputs={"lap_time": grid.lap_time[:, :1]},
    )
    plot_sweep(sliced, tmp_path)
    (line,) = drawn
    efficiency = grid.baseline["aero_efficiency"]
    assert [t.get_text() for t in line.texts] == [
        f"baseline not on this slice (aero_efficiency = 2, the car's {efficiency:g})"
    ]
    assert all(artist.get_label() != "baseline" for artist in line.lines)


def test_a_vector_axis_is_plotted_against_the_case(tmp_path, monkeypatch):
    from jaxlap._sweep import SweepResult
    from jaxlap.plots.sweep import plot_sweep

    drawn = _figure_axes(monkeypatch)
    lap = np.array([50.0, 50.5, 51.0])
    result = SweepResult(
        axes={"gear_ratios": np.array([[3.0, 2.0], [3.1, 2.1], [3.2, 2.2]])}, units={"gear_ratios": "-"}, grid=True,
        lap_time=lap, ok=np.ones(3, bool), sector_times=None, baseline_lap_time=50.0, baseline_sector_times=None,
        baseline={"gear_ratios": None}, outputs={"lap_time": lap}, output_units={"lap_time": "s"},
        baseline_outputs={"lap_time": 50.0},
    )  # fmt: skip
    plot_sweep(result, tmp_path)
    (line,) = drawn
    (curve,) = line.lines
    np.testing.assert_array_equal(curve.get_xdata(), [1, 2, 3])
    assert line.get_xlabel() == "case (row of the gear_ratios axis)"


def _made_result(axes: dict, lap: np.ndarray):
    """A `SweepResult` made by hand (a grid over `axes`, lap times `lap`, inf where failed), for the figures."""
    from jaxlap._sweep import SweepResult

    ok = np.isfinite(lap)
    return SweepResult(
        axes={k: np.asarray(v, float) for k, v in axes.items()}, units=dict.fromkeys(axes, "-"), grid=True,
        lap_time=lap, ok=ok, sector_times=None, baseline_lap_time=50.0, baseline_sector_times=None,
        baseline=dict.fromkeys(axes), outputs={"lap_time": lap}, output_units={"lap_time": "s"},
        baseline_outputs={"lap_time": 50.0},
    )  # fmt: skip


def test_axes_in_any_order_are_drawn_in_order_and_too_few_cases_get_markers(tmp_path, monkeypatch):
    from jaxlap.plots.sweep import plot_sweep

    drawn = _figure_axes(monkeypatch)
    plot_sweep(_made_result({"final_drive": [4.0, 2.5, 3.0]}, np.array([52.0, 51.0, 50.0])), tmp_path)
    (curve,) = drawn[0].lines
    np.testing.assert_array_equal(curve.get_xdata(), [2.5, 3.0, 4.0])
    np.testing.assert_array_equal(curve.get_ydata(), [102.0, 100.0, 104.0])
    # a 3 x 2 grid given out of order whose mu_x = 0.001 row fails: no 2 x 2 block for a contour, so markers
    lap = np.array([[np.inf, 50.0], [np.inf, 51.0], [np.inf, 52.0]])
    plot_sweep(_made_result({"mu_y": [0.05, 1.5, 0.001], "mu_x": [0.001, 1.5]}, lap), tmp_path)
    contour = drawn[1]
    assert "one marker per case; x: failed" in contour.get_title()
    done, failed = (c.get_offsets() for c in contour.collections[:2])
    np.testing.assert_array_equal(np.asarray(done)[:, 0], [0.001, 0.05, 1.5])  # sorted along mu_y
    assert len(failed) == 3


def test_the_csv_writes_15_significant_digits(tmp_path):
    result = _made_result({"final_drive": np.linspace(3.0, 4.5, 6)}, np.array([50.0, 50.1, 50.2, 50.3, 50.4, np.inf]))
    rows = list(csv.reader(open(result.write_csv(tmp_path / "s.csv"))))
    assert [row[0] for row in rows[1:]] == ["3", "3.3", "3.6", "3.9", "4.2", "4.5"]  # 3.9000000000000004 in float
    assert rows[-1][1:] == ["inf", "nan", "0"] and rows[1][2] == "100"
