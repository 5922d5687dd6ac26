"""`jaxlap.sweep` of the yaw moment diagram outputs and the steady mu: equal to a Python loop of
`jaxlap.yaw_moment_diagram` / `jaxlap.steady_mu`, failures flagged, errors, CSV/NPZ and the CLI.

Every sweep here has the same axes, outputs and options and 5 to 8 cases (one chunk of 8), so they share one
compiled function; the loop shares the compiled diagram and steady mu of the sweep's baseline.
"""

import csv
import dataclasses

import numpy as np
import pytest

import jaxlap
from jaxlap.cli import main

MESH = 5.0  # m
OUTPUTS = ("max_lat_acc", "trim_dN_dbeta", "steady_mu")
YMD = {"resolution": 5}  # a coarse diagram; the steady mu keeps jaxlap.steady_mu's defaults (as `jaxlap ymd`)
AXES = {"cg_height": [0.24, 0.28, 0.32], "roll_stiffness_front": [15000.0, 25000.0]}  # m, N*m/rad
UNITS = {"max_lat_acc": "m/s^2", "trim_dN_dbeta": "N*m/rad", "steady_mu": "-"}


@pytest.fixture(scope="module")
def car():
    return jaxlap.load_vehicle(jaxlap.examples.vehicle)


@pytest.fixture(scope="module")
def result(car):
    return jaxlap.sweep(car, None, AXES, outputs=OUTPUTS, ymd_options=YMD)


def _expected(car) -> dict[str, float]:
    diagram = jaxlap.yaw_moment_diagram(car, 16.0, **YMD)
    return {
        "max_lat_acc": float(diagram.max_lat_acc),
        "trim_dN_dbeta": float(diagram.derivatives["trim"]["dN_dbeta"]),
        "steady_mu": float(jaxlap.steady_mu(car).mu),
    }


def test_outputs_equal_a_loop_of_the_public_functions(car, result):
    assert result.shape == (3, 2) and result.ok.all() and result.lap_time is None
    assert result.percent_of_baseline is None and result.baseline_lap_time is None
    assert list(result.outputs) == list(OUTPUTS) and result.output_units == UNITS
    for i, cg in enumerate(AXES["cg_height"]):
        for j, k_roll in enumerate(AXES["roll_stiffness_front"]):
            want = _expected(jaxlap.with_params(car, cg_height=cg, roll_stiffness_front=k_roll))
            for name in OUTPUTS:
                assert result.outputs[name][i, j] == pytest.approx(want[name], rel=1e-10), (name, i, j)
    assert result.baseline_outputs == pytest.approx(_expected(car), rel=1e-12)
    # physics: a lower CG carries less load transfer, so it corners harder and is more stable at trim
    assert np.all(np.diff(result.outputs["steady_mu"], axis=0) < 0)
    assert np.all(result.outputs["trim_dN_dbeta"] > 0)


def test_failed_cases_are_flagged_not_fatal(car, result):
    """A NaN value and a CG height outside the parameter table's range fail their case only (NaN, `.ok` False)."""
    cg = [0.24, np.nan, 0.32, -1.0, 0.28]
    k_roll = [15000.0, 15000.0, 25000.0, 25000.0, 15000.0]
    zipped = jaxlap.sweep(car, None, {"cg_height": cg, "roll_stiffness_front": k_roll}, grid=False, outputs=OUTPUTS,
                          ymd_options=YMD)  # fmt: skip
    np.testing.assert_array_equal(zipped.ok, [True, False, True, False, True])
    grid_index = {0: (0, 0), 2: (2, 1), 4: (1, 0)}
    for name in OUTPUTS:
        assert np.isnan(zipped.outputs[name][[1, 3]]).all(), name
        for case, (i, j) in grid_index.items():
            assert zipped.outputs[name][case] == pytest.approx(result.outputs[name][i, j], rel=1e-12), name


def test_errors(car):
    plain = dataclasses.replace(car, tyre_front=None, tyre_rear=None)
    with pytest.raises(ValueError, match=r"outputs \['steady_mu'\] need the four-wheel model.*no tyre models"):
        jaxlap.sweep(plain, None, AXES, outputs=["steady_mu"])
    with pytest.raises(ValueError, match="unknown sweep output.*'max_lat'"):
        jaxlap.sweep(car, None, AXES, outputs=["max_lat"])
    with pytest.raises(ValueError, match="'lap_time' needs a track"):
        jaxlap.sweep(car, None, AXES)
    with pytest.raises(ValueError, match=r"sectors=True \(--sectors\) needs the output 'lap_time' \(--output"):
        jaxlap.sweep(car, None, AXES, outputs=OUTPUTS, sectors=True)
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['points'\] of jaxlap.yaw_moment_diagram"):
        jaxlap.sweep(car, None, AXES, outputs=OUTPUTS, ymd_options={"points": 5})
    with pytest.raises(ValueError, match="below 5 m/s"):
        jaxlap.sweep(car, None, AXES, outputs=OUTPUTS, ymd_speed=3.0)


def test_csv_and_npz_hold_the_outputs_with_units(result, tmp_path):
    with open(result.write_csv(tmp_path / "s.csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["cg_height [m]", "roll_stiffness_front [N*m/rad]"] + [
        f"{name} [{UNITS[name]}]" for name in OUTPUTS
    ] + ["ok"]
    np.testing.assert_allclose([float(r["steady_mu [-]"]) for r in rows], result.outputs["steady_mu"].reshape(-1))
    saved = np.load(result.write_npz(tmp_path / "s.npz"))
    np.testing.assert_array_equal(saved["max_lat_acc"], result.outputs["max_lat_acc"])
    assert str(saved["unit_trim_dN_dbeta"]) == "N*m/rad" and "lap_time" not in saved
    assert float(saved["baseline_steady_mu"]) == result.baseline_outputs["steady_mu"]


def test_sweep_command_writes_the_outputs(result, tmp_path, capsys):
    """One varied axis (a line plot per output); the fixed second axis keeps the compiled sweep of the fixture."""
    args = ["sweep", "--param", "cg_height=0.24:0.32:6", "--param", "roll_stiffness_front=15000"]
    args += [arg for name in OUTPUTS for arg in ("--output", name)]
    assert main([*args, "--resolution", str(YMD["resolution"]), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "6 cases, 0 failed\n" in out and "steady_mu [-]: baseline" in out and "best lap" not in out  # no friction
    # the diagram's settings without a diagram output would be ignored: an error
    steady_only = ["sweep", "--param", "cg_height=0.24:0.32:2", "--output", "steady_mu", "--ymd-speed", "20"]
    assert main(steady_only) == 2
    assert "--ymd-speed: the yaw moment diagram's settings, for the outputs max_lat" in capsys.readouterr().err
    with open(tmp_path / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and float(rows[-1]["cg_height [m]"]) == pytest.approx(0.32)
    first = {name: float(rows[0][f"{name} [{UNITS[name]}]"]) for name in OUTPUTS}
    assert first == pytest.approx({name: result.outputs[name][0, 0] for name in OUTPUTS}, rel=1e-12)
    for name in OUTPUTS:
        assert (tmp_path / f"sweep_{name}_line.png").stat().st_size > 0
    assert not (tmp_path / "sweep_line.png").exists()


@pytest.mark.slow  # its own compilation (the lap and the diagram in one function): about 30 s
def test_lap_time_and_a_ymd_output_in_one_sweep(car, tmp_path):
    track = jaxlap.load_track(jaxlap.examples.track, mesh_size=MESH)
    masses = [290.0, 310.0]  # kg
    r = jaxlap.sweep(car, track, {"mass": masses}, outputs=["lap_time", "max_lat_acc"], ymd_options=YMD,
                     friction="workbook")  # fmt: skip
    assert r.ok.all() and r.outputs["lap_time"] is r.lap_time and r.output_units["lap_time"] == "s"
    for i, mass in enumerate(masses):
        c = jaxlap.with_params(car, mass=mass)
        lap = jaxlap.solve(c, track, friction="workbook").solution.lap_time
        assert r.lap_time[i] == pytest.approx(float(lap), rel=1e-12)
        assert r.outputs["max_lat_acc"][i] == pytest.approx(_expected(c)["max_lat_acc"], rel=1e-10)
    baseline = float(jaxlap.lap_time(car, track, friction="workbook"))
    assert r.baseline_outputs["lap_time"] == r.baseline_lap_time == pytest.approx(baseline, rel=1e-13)
    assert r.lap_time[1] > r.lap_time[0]
    with open(r.write_csv(tmp_path / "s.csv")) as fh:
        header = next(csv.reader(fh))
    assert header == ["mass [kg]", "lap_time [s]", "percent_of_baseline [%]", "max_lat_acc [m/s^2]", "ok"]
