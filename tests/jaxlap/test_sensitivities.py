"""`jaxlap.sensitivities` equals central differences (bundled and reference cases); the `jaxlap sensitivity`
command's table, JSON and report."""

import dataclasses
import json

import numpy as np
import pytest

import jaxlap
from jaxlap import _sensitivity, examples
from jaxlap._sensitivity import default_wrt, finite_difference_check
from jaxlap._sweep import lap_context, warn_without_effect
from jaxlap.cli import main

MESH = 5.0  # m
WRT = ["mass", "cl", "cd", "final_drive", "gear_ratios"]


def assert_matches_fd(sens, fd):
    """Every element within 1e-5 relative of central differences (plus the two lap times' round-off)."""
    for name in sens:
        h = 1e-6 * np.maximum(np.abs(sens.value[name]), 1e-3)
        noise = 1e-13 * sens.lap_time / h
        error = np.abs(sens[name] - fd[name])
        assert np.all(error <= 1e-5 * np.abs(fd[name]) + noise), (name, sens[name], fd[name])


@pytest.fixture(scope="module")
def case():
    car = dataclasses.replace(
        jaxlap.load_vehicle(examples.vehicle), tyre_front=None, tyre_rear=None
    )  # the machinery, on the point-mass friction (the tyre-based lap: test_gradients.py)
    track = jaxlap.load_track(examples.track, mesh_size=MESH)
    return car, track, jaxlap.sensitivities(car, track, WRT)


def test_gradients_equal_central_differences(case):
    car, track, sens = case
    assert sens.mode == "forward" and sens.lap_time == pytest.approx(float(jaxlap.lap_time(car, track)), rel=1e-14)
    assert sens["gear_ratios"].shape == (6,) and set(sens) == set(WRT)
    assert_matches_fd(sens, finite_difference_check(car, track, WRT))
    # physics signs: weight and drag cost time, downforce (more negative cl) saves it
    assert sens["mass"] > 0 and sens["cl"] > 0 and sens["cd"] < 0
    # The lap never leaves 4th gear: 5th gets 0; 6th a small derivative from the tractive table's speed grid, which
    # ends at its rev limit (README, "Sensitivities").
    gears = sens["gear_ratios"]
    assert gears[4] == 0 and 0 < abs(gears[5]) < 0.2 * abs(gears[2])


def test_sectors_elasticities_and_typical_effects(case):
    car, track, sens = case
    np.testing.assert_allclose(sens.sector_times.sum(), sens.lap_time, rtol=1e-12)
    for name in WRT:
        assert sens.sectors[name].shape == (3, *np.shape(sens[name]))
        np.testing.assert_allclose(sens.sectors[name].sum(axis=0), sens[name], rtol=1e-9, atol=1e-14)
        step = jaxlap.parameter_info(name).typical_step
        np.testing.assert_allclose(sens.typical_effect[name], sens[name] * step, rtol=1e-15)
        np.testing.assert_allclose(sens.elasticity[name], sens.value[name] / sens.lap_time * sens[name], rtol=1e-15)
    assert sens.units["mass"] == "kg"

    # Ranked by the largest effect, a vector's by the larger of its elements' and its all-at-once one (the gear
    # ratios' signed sum hides gears that cost and gain time).
    def worth(n):
        return max(abs(sens.total_effect(n)), float(np.max(np.abs(sens.typical_effect[n]))))

    assert sens.ranked() == sorted(WRT, key=worth, reverse=True)
    cancelling = np.zeros(6)
    cancelling[:2] = (1.0, -1.0)  # s: two gears worth a second each way, a signed sum of 0
    effects = {**sens.typical_effect, "gear_ratios": cancelling}
    assert dataclasses.replace(sens, typical_effect=effects).ranked()[0] == "gear_ratios"


def test_unknown_name_and_failing_car_are_value_errors(case):
    car, track, _ = case
    with pytest.raises(ValueError, match="unknown parameter 'downforce'"):
        jaxlap.sensitivities(car, track, ["mass", "downforce"])
    with pytest.raises(ValueError, match="more than once"):
        jaxlap.sensitivities(car, track, ["mass", "mass"])
    with pytest.raises(ValueError, match="cannot complete"):
        jaxlap.sensitivities(jaxlap.with_params(car, power_factor=1e-6), track, WRT)


def test_a_wrong_argument_is_named_before_anything_runs(case):
    car, track, _ = case
    with pytest.raises(TypeError, match="jaxlap.lap_time: the car and the track are swapped: the car comes first"):
        jaxlap.lap_time(track, car)
    with pytest.raises(TypeError, match="jaxlap.sensitivities: the car and the track are swapped"):
        jaxlap.sensitivities(track, car, ["mass"])
    path = str(examples.vehicle)
    read_first = r"car must be a jaxlap.Car \(jaxlap.load_vehicle reads one\), got the path .*read it with"
    for call in (
        lambda: jaxlap.simulate(path, track),
        lambda: jaxlap.with_params(path, mass=280.0),
        lambda: jaxlap.sweep(path, track, {"mass": [250.0, 300.0]}),
        lambda: jaxlap.optimise(path, track, ["mass"]),
    ):
        with pytest.raises(TypeError, match=read_first):
            call()
    with pytest.raises(TypeError, match="track must be a jaxlap.Track .* got a dict"):
        jaxlap.lap_time(car, {"mass": 280.0})
    with pytest.raises(TypeError, match=r"as a list, such as \['final_drive'\], not the string"):
        jaxlap.sensitivities(car, track, wrt="final_drive")
    with pytest.raises(TypeError, match="openlap_compat must be True or False, got 'no'"):
        jaxlap.lap_time(car, track, openlap_compat="no")
    with pytest.raises(ValueError, match=r"bounds of 'final_drive' must be a pair \(low, high\), got 3.0"):
        jaxlap.optimise(car, track, ["final_drive"], bounds={"final_drive": 3.0})


def test_parameters_that_cannot_change_the_lap_are_named_in_a_warning(case):
    car, track, _ = case  # no tyre models: the four-wheel parameters do not enter the lap
    context = lap_context(car, track, sectors=False)
    with pytest.warns(UserWarning, match=r"cg_height: only through the tyre models' steady-state mu") as caught:
        warn_without_effect(context, ["mass", "cg_height", "brake_pad_mu"])
    assert "brake_pad_mu: not in the lap model" in str(caught[0].message) and "mass" not in str(caught[0].message)
    tyre_car = jaxlap.load_vehicle(examples.vehicle)
    assert "cg_height" in default_wrt(tyre_car) and "cg_height" not in default_wrt(tyre_car, "workbook")
    assert "mu_y" not in default_wrt(tyre_car) and "mu_y" in default_wrt(tyre_car, "workbook")
    with pytest.warns(UserWarning, match=r"mu_x, mu_y: OpenLAP's friction rows, which this lap replaces"):
        warn_without_effect(lap_context(tyre_car, track, sectors=False), ["mass", "mu_x", "mu_y"])


def test_a_typical_step_up_out_of_range_is_named():
    """An efficiency of 1 cannot rise by its typical step, so its effect is named as a change the car cannot make;
    the torque curve's first point at 0 rad/s can rise, so it is not named."""
    theta = {"primary_efficiency": np.asarray(1.0), "engine_speed": np.asarray([0.0, 500.0]), "mass": np.asarray(280.0)}
    steps = {k: np.broadcast_to(jaxlap.parameter_info(k).typical_step, np.shape(v)) for k, v in theta.items()}
    with pytest.warns(
        UserWarning,
        match=r"step up leaves the allowed range of primary_efficiency \(\+0.01 from 1; "
        r"within \(0, 1\]\): the effect shown is for a change the car cannot make",
    ) as caught:
        _sensitivity._warn_of_steps_out_of_range(theta, steps)
    assert len(caught) == 1 and "engine_speed" not in str(caught[0].message) and "mass" not in str(caught[0].message)
    theta["cl"] = np.asarray(0.0)  # no range: never named
    steps["cl"] = np.asarray(0.1)
    with pytest.warns(UserWarning) as caught:
        _sensitivity._warn_of_steps_out_of_range(theta, steps)
    assert "cl" not in str(caught[0].message)


@pytest.mark.parametrize(
    "vehicle, track, mesh",
    [
        ("caltech-fsae/FSAE Car.xlsx", "caltech-fsae/2019_Endurance.xlsx", 2.0),
        ("Formula 1.xlsx", "Spa-Francorchamps.xlsx", 5.0),
    ],
)
def test_reference_cases_equal_central_differences(shared, vehicle, track, mesh):
    folder = shared / "data" / "openlap"
    car = jaxlap.load_vehicle(folder / vehicle)
    mesh_track = jaxlap.load_track(folder / track, mesh_size=mesh)
    names = ["mass", "cl", "cd", "mu_y", "final_drive"]
    assert_matches_fd(jaxlap.sensitivities(car, mesh_track, names), finite_difference_check(car, mesh_track, names))


def test_sensitivity_command_json_table_and_report(tmp_path, capsys, case):
    *_, sens = case
    base = ["sensitivity", "--mesh-size", str(MESH), "--wrt", ",".join(WRT), "--friction", "workbook"]
    assert main([*base, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"lap_time_s", "gradients", "units", "elasticities", "warnings"}
    assert printed["warnings"] == []
    assert printed["gradients"]["mass"] == pytest.approx(float(sens["mass"]), rel=1e-12)
    assert len(printed["gradients"]["gear_ratios"]) == 6 and printed["units"]["mass"] == "kg"
    # With --fd-check the JSON carries the finite differences, and --out still writes the report.
    assert main([*base, "--json", "--fd-check", "--out", str(tmp_path / "quiet"), "--set", "cg_height=280"]) == 0
    out = capsys.readouterr()
    printed = json.loads(out.out)
    note = "parameter 'cg_height': 280 m is outside 0.05..1.5 m"  # kept in the JSON, and on stderr
    assert any(note in w for w in printed["warnings"]) and note in out.err
    assert printed["finite_differences"]["mass"] == pytest.approx(printed["gradients"]["mass"], rel=1e-5)
    assert (tmp_path / "quiet" / "sensitivity_report.md").is_file()
    assert main([*base, "--fd-check", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "elasticity" in out and "FD dT/dp" in out and "gear_ratios[5]" in out
    report = (tmp_path / "sensitivity_report.md").read_text()
    assert "What is worth most lap time" in report and "sector 3 [ms]" in report
    for name in ("sensitivity_ranked.png", "sensitivity_sectors.png"):
        assert (tmp_path / name).stat().st_size > 0
