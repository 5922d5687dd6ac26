"""The car and its parameter table: one range check everywhere, tyre coefficients by name, compiled API."""

import argparse
import dataclasses
import math
import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import openpyxl
import pytest

import jaxlap
import solver
import tyre
from jaxlap import cli, examples
from jaxlap._parameters import ANY, PARAMETERS
from jaxlap._params import param_value
from jaxlap.io.templates import write_vehicle_workbook


@pytest.fixture(scope="module")
def tyre_car():
    """The bundled car: the FSAE tyre on both axles."""
    return jaxlap.load_vehicle(examples.vehicle)


@pytest.fixture(scope="module")
def car(tyre_car):
    """The bundled car without tyre models (a plain OpenLAP car: the lap uses the workbook's friction)."""
    return dataclasses.replace(tyre_car, tyre_front=None, tyre_rear=None)


@pytest.fixture(scope="module")
def track():
    return jaxlap.load_track(examples.track, mesh_size=2.0)


def outside(param):
    """A value just outside the parameter's range, or None for an unbounded one."""
    r = param.range
    if r.low is not None:
        return r.low if r.open_low else r.low - 1.0
    if r.high is not None:
        return r.high if r.open_high else r.high + 1.0
    return None


BOUNDED = [p for p in PARAMETERS if p.range != ANY]


def test_the_table_covers_the_car():
    numbers = {f.name for f in dataclasses.fields(jaxlap.Car) if not f.metadata.get("static", False)}
    assert set(jaxlap.PARAMETER_NAMES) == numbers - {"tyre_front", "tyre_rear"}
    assert set(solver.VEHICLE_NUMBERS) <= set(jaxlap.PARAMETER_NAMES)


@pytest.mark.parametrize("param", BOUNDED, ids=lambda p: p.name)
def test_range_check_is_the_same_in_with_params_and_set(car, param):
    good = np.asarray(getattr(car, param.name))
    value = outside(param)
    expected = f"parameter '{param.name}' must be {param.expected()}"
    jaxlap.with_params(car, **{param.name: good})  # inside: accepted
    bad = np.full(good.shape, value) if param.vector else value
    with pytest.raises(ValueError) as from_api:
        jaxlap.with_params(car, **{param.name: bad})
    assert expected in str(from_api.value)
    text = ",".join(str(x) for x in np.atleast_1d(bad))
    args = argparse.Namespace(vehicle=str(examples.vehicle), set=[f"{param.name}={text}"])  # the same car
    with pytest.raises(ValueError) as from_cli:
        cli._load_car(args)
    assert str(from_cli.value) == str(from_api.value)


@pytest.fixture(scope="module")
def tyre_workbook(tyre_car, tmp_path_factory):
    return write_vehicle_workbook(tmp_path_factory.mktemp("car") / "car.xlsx", tyre_car)


def _edit_row(path, out, row_name, value):
    workbook = openpyxl.load_workbook(path)
    for row in workbook["Info"].iter_rows(min_row=2):
        if row[1].value == row_name:
            row[2].value = value
    workbook.save(out)
    return out


@pytest.mark.parametrize("param", [p for p in BOUNDED if p.row], ids=lambda p: p.name)
def test_range_check_is_the_same_in_the_reader(tyre_car, tyre_workbook, tmp_path, param):
    good = jaxlap.load_vehicle(tyre_workbook)
    np.testing.assert_allclose(getattr(good, param.name), getattr(tyre_car, param.name), rtol=1e-12)
    bad = _edit_row(tyre_workbook, tyre_workbook.parent / f"bad_{param.name}.xlsx", param.row,
                    outside(param) * param.sheet_factor)  # fmt: skip
    with pytest.raises(ValueError) as info:
        jaxlap.load_vehicle(bad)
    message = str(info.value)
    assert f"'{param.row}': parameter '{param.name}' must be {param.expected()}" in message
    assert str(bad) in message and "sheet 'Info', row" in message


def test_gear_ratio_rows_use_the_same_rule(tmp_path, tyre_workbook):
    bad = _edit_row(tyre_workbook, tmp_path / "gear.xlsx", "2nd Gear Ratio", -2.0)
    with pytest.raises(ValueError, match=r"'2nd Gear Ratio': parameter 'gear_ratios' must be > 0"):
        jaxlap.load_vehicle(bad)


def test_old_openlap_workbook_gets_plain_car(shared):
    car = jaxlap.load_vehicle(shared / "data/openlap/caltech-fsae/FSAE Car.xlsx")
    assert not car.has_tyre_models and car.tyre_front is None
    assert float(car.cg_height) == jaxlap.parameter_info("cg_height").default
    assert jaxlap._api.friction_model(car) == "workbook"
    with pytest.raises(ValueError, match="friction='tyre'.*has no tyre models"):
        jaxlap._api.friction_model(car, "tyre")


def test_tyre_workbook_round_trip(tyre_car, tyre_workbook):
    loaded = jaxlap.load_vehicle(tyre_workbook)
    assert loaded.has_tyre_models and loaded.grip_scaling == tyre_car.grip_scaling
    for key, value in tyre_car.tyre_front.params.items():
        np.testing.assert_allclose(loaded.tyre_front[key], value, rtol=1e-12, err_msg=key)


def test_centre_of_pressure_becomes_the_aero_balance(tyre_workbook):
    workbook = openpyxl.load_workbook(tyre_workbook)
    info = workbook["Info"]
    for row in info.iter_rows(min_row=2):
        if row[1].value == "Front Aero Distribution":
            row[1].value, row[2].value, row[3].value = "Centre of Pressure", 930.0, "mm"
    workbook.save(tyre_workbook.parent / "cp.xlsx")  # beside the tyre files
    car = jaxlap.load_vehicle(tyre_workbook.parent / "cp.xlsx")
    assert float(car.front_aero_fraction) == pytest.approx(1 - 0.93 / float(car.wheelbase), rel=1e-12)


def _pressure_rows(tyre_workbook, out, rows):
    """The workbook with its two tyre pressure rows replaced by `rows` ((description, kPa) pairs)."""
    workbook = openpyxl.load_workbook(tyre_workbook)
    info = workbook["Info"]
    for row in [r for r in info.iter_rows(min_row=2) if r[1].value in ("Front Tyre Pressure", "Rear Tyre Pressure")]:
        info.delete_rows(row[0].row)
    for description, kpa in rows:
        info.append([None, description, kpa, "kPa"])
    workbook.save(out)
    return out


def test_tyre_pressures_per_axle_or_one_for_all_four(tyre_workbook):
    folder = tyre_workbook.parent  # beside the tyre files
    per_axle = jaxlap.load_vehicle(
        _pressure_rows(tyre_workbook, folder / "axles.xlsx", [("Front Tyre Pressure", 80), ("Rear Tire Pressure", 95)])
    )
    assert (float(per_axle.tyre_pressure_front), float(per_axle.tyre_pressure_rear)) == (80e3, 95e3)
    one = jaxlap.load_vehicle(_pressure_rows(tyre_workbook, folder / "one.xlsx", [("Tyre Pressure", 90)]))
    assert float(one.tyre_pressure_front) == float(one.tyre_pressure_rear) == 90e3
    both = _pressure_rows(tyre_workbook, folder / "both.xlsx", [("Tyre Pressure", 90), ("Rear Tyre Pressure", 95)])
    expected = "give either 'Tyre Pressure' (both axles) or 'Front Tyre Pressure' and 'Rear Tyre Pressure', not both"
    with pytest.raises(ValueError, match=re.escape(f"both.xlsx: sheet 'Info': {expected}")):
        jaxlap.load_vehicle(both)


def test_tyre_pressure_names_both_axles(tyre_car):
    car = jaxlap.with_params(tyre_car, tyre_pressure=90e3)
    assert float(car.tyre_pressure_front) == float(car.tyre_pressure_rear) == 90e3
    assert float(param_value(car, "tyre_pressure")) == 90e3
    split = jaxlap.with_params(car, tyre_pressure_rear=95e3)
    with pytest.raises(ValueError, match=r"'tyre_pressure': the axles' values differ \(front 90000, rear 95000\); use"):
        param_value(split, "tyre_pressure")
    with pytest.raises(
        ValueError, match="parameters 'tyre_pressure' and 'tyre_pressure_rear' both set tyre_pressure_r"
    ):
        jaxlap.with_params(car, tyre_pressure=90e3, tyre_pressure_rear=95e3)
    # a tyre coefficient of both axles beside one axle's: in with_params, sensitivities, sweeps and optimisations
    clash = r"'tyre_front.LMUY' and 'tyre.LMUY' both set tyre_front.LMUY"
    with pytest.raises(ValueError, match="parameters " + clash):
        jaxlap.with_params(car, **{"tyre_front.LMUY": 1.1, "tyre.LMUY": 0.99})
    with pytest.raises(ValueError, match="parameters " + clash):
        jaxlap.sensitivities(car, jaxlap.load_track(examples.track), wrt=["tyre_front.LMUY", "tyre.LMUY"])
    with pytest.raises(ValueError, match="sweep axes " + clash):
        jaxlap.sweep(car, jaxlap.load_track(examples.track), {"tyre_front.LMUY": [1.0], "tyre.LMUY": [0.9, 1.0]})
    with pytest.raises(ValueError, match=r"parameter 'tyre_pressure' must be within 10000..1e\+06 Pa"):
        jaxlap.with_params(car, tyre_pressure=12.0)  # psi
    assert jaxlap.parameter_info("tyre_pressure").effect == "tyre model"


def test_an_axle_without_a_pressure_row_takes_its_tyre_files_pressure(tyre_workbook, tmp_path):
    rear_tir = (tyre_workbook.parent / "car_tyre_rear.tir").read_text()
    assert "INFLPRES" in rear_tir
    for side, text in (("front", (tyre_workbook.parent / "car_tyre_front.tir").read_text()), ("rear", rear_tir)):
        lines = [f"INFLPRES = {95000 if side == 'rear' else 85000}" if ln.split("=")[0].strip() == "INFLPRES" else ln
                 for ln in text.splitlines()]  # fmt: skip
        (tmp_path / f"car_tyre_{side}.tir").write_text("\n".join(lines) + "\n")
    car = jaxlap.load_vehicle(_pressure_rows(tyre_workbook, tmp_path / "car.xlsx", []))
    assert (float(car.tyre_pressure_front), float(car.tyre_pressure_rear)) == (85e3, 95e3)


def test_single_gear_from_a_scalar(car):
    one = jaxlap.with_params(car, gear_ratios=3.0)
    assert one.gear_ratios.shape == (1,) and one.n_gears == 1
    args = argparse.Namespace(vehicle=str(examples.vehicle), set=["gear_ratios=3"])
    assert cli._load_car(args).gear_ratios.shape == (1,)


def test_tyre_coefficients_by_name(tyre_car):
    both = jaxlap.with_params(tyre_car, **{"tyre.LMUY": 0.8})
    assert float(both.tyre_front["LMUY"]) == float(both.tyre_rear["LMUY"]) == 0.8
    rear = jaxlap.with_params(tyre_car, **{"tyre_rear.PKY1": -40.0})
    assert float(rear.tyre_rear["PKY1"]) == -40.0
    assert float(rear.tyre_front["PKY1"]) == float(tyre_car.tyre_front["PKY1"])
    listed = jaxlap.params(tyre_car)
    assert "tyre_front.LMUY" in listed and "tyre_rear.PKY1" in listed
    assert jaxlap.parameter_info("tyre.LMUY").effect == "tyre model"
    with pytest.raises(ValueError, match="no tyre models"):
        jaxlap.with_params(dataclasses.replace(tyre_car, tyre_front=None, tyre_rear=None), **{"tyre.LMUY": 1.0})
    with pytest.raises(ValueError, match="no coefficient 'NOPE'"):
        jaxlap.with_params(tyre_car, **{"tyre_front.NOPE": 1.0})
    with pytest.raises(ValueError, match=r"parameter 'tyre_front.FNOMIN' must be > 0 N, got -5.0"):
        jaxlap.with_params(tyre_car, **{"tyre_front.FNOMIN": -5.0})  # as the .tir reader requires


def test_a_tyre_coefficient_of_both_axles_has_the_value_they_share(tyre_car):
    """`tyre.NAME` is one parameter of sensitivities, sweeps and optimisations only while both axles agree."""
    both = jaxlap.with_params(tyre_car, **{"tyre.LMUY": 0.8})
    assert float(param_value(both, "tyre.LMUY")) == 0.8
    assert float(param_value(both, "tyre_rear.LMUY")) == 0.8
    split = jaxlap.with_params(both, **{"tyre_rear.LMUY": 0.9})
    with pytest.raises(ValueError, match=r"'tyre.LMUY': the axles' values differ \(front 0.8, rear 0.9\); use"):
        param_value(split, "tyre.LMUY")
    with pytest.raises(ValueError, match="no tyre models"):
        param_value(dataclasses.replace(tyre_car, tyre_front=None, tyre_rear=None), "tyre.LMUY")
    assert jaxlap._sweep._axis("tyre.LMUY", [0.7, 0.8], both)[2] == 0.8  # the sweep's baseline


def test_drag_and_rolling_resistance_keep_openlaps_negative_sign(car):
    for name in ("cd", "rolling_resistance"):
        with pytest.raises(ValueError, match=rf"'{name}' must be <= 0 \(OpenLAP's signs: a resistance is negative"):
            jaxlap.with_params(car, **{name: 0.5})
    assert float(jaxlap.with_params(car, cd=0.0).cd) == 0.0


def test_unknown_name_lists_the_valid_ones(car):
    with pytest.raises(ValueError, match=r"unknown parameter 'mas' \(did you mean 'mass'"):
        jaxlap.parameter_info("mas")
    with pytest.raises(ValueError, match="unknown parameter 'weight'.*mass, front_mass_fraction"):
        jaxlap.with_params(car, weight=300.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        jaxlap.parameter_info("weight")
    with pytest.raises(ValueError, match=r"unknown parameter 'CL' \(did you mean 'cl'"):
        jaxlap.with_params(car, CL=-3.0)


def test_a_value_in_the_wrong_unit_is_named(tyre_car):
    # Outside the usual span of race cars, as the workbook reader warns: millimetres given for metres.
    with pytest.warns(UserWarning, match=r"parameter 'cg_height': 280 m is outside 0\.05\.\.1\.5 m, the usual span"):
        jaxlap.with_params(tyre_car, cg_height=280.0)
    with pytest.warns(UserWarning, match=r"'front_mass_fraction': 0\.0047 is outside 0\.2\.\.0\.8, the usual"):
        jaxlap.with_params(tyre_car, front_mass_fraction=0.0047)  # 0.47 typed into a % row
    # Downforce typed as a positive number: OpenLAP's CL is negative for downforce.
    with pytest.warns(
        UserWarning, match=r"'cl': 3\.2 is outside -8\.\.0\.5, .*check the sign: negative CL is downforce"
    ):
        jaxlap.with_params(tyre_car, cl=3.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jaxlap.with_params(tyre_car, cg_height=0.28, mass=280.0, front_mass_fraction=0.47, cl=-3.2)
    # A grip factor is a multiplier: 75 typed for 75 % is an error, like tyre.scale_grip's.
    with pytest.raises(
        ValueError, match=r"'tyre_grip_factor' must be within \(0, 5\] \(a multiplier: 0\.75 for 75 %\)"
    ):
        jaxlap.with_params(tyre_car, tyre_grip_factor=75.0)
    # A tyre file's pressures take the car's pressure range: 83 is kPa, not Pa.
    with pytest.raises(ValueError, match=r"'tyre.NOMPRES' must be within 10000\.\.1e\+06 Pa \(10 to 1000 kPa"):
        jaxlap.with_params(tyre_car, **{"tyre.NOMPRES": 83.0})
    assert float(jaxlap.with_params(tyre_car, **{"tyre.NOMPRES": 83e3}).tyre_front["NOMPRES"]) == 83e3
    with pytest.raises(ValueError, match=r"parameter 'mass' must be a number in kg, got '280'"):
        jaxlap.with_params(tyre_car, mass="280")
    # A tyre's friction scale factor is a multiplier too, and a roll stiffness in N*m/deg for N*m/rad is named.
    with pytest.raises(ValueError, match=r"'tyre.LMUY' must be within \(0, 5\] \(a multiplier: 0\.75 for 75 %\)"):
        jaxlap.with_params(tyre_car, **{"tyre.LMUY": 75.0})
    with pytest.raises(ValueError, match=r"coefficient LMUY = 75 is not a friction multiplier \(expected within"):
        tyre.replace(tyre_car.tyre_front, LMUY=75.0)
    with pytest.warns(UserWarning, match=r"'roll_stiffness_front': 350 N\*m/rad is outside 1000\.\.1e\+06 N\*m/rad"):
        jaxlap.with_params(tyre_car, roll_stiffness_front=350.0)


def test_parameters_that_do_not_enter_the_lap(car, track):
    """The table's "none" effect is true: those parameters have an exactly zero lap-time gradient."""
    names = [p.name for p in PARAMETERS if p.effect == "none"]
    assert {"brake_pad_mu", "steering_rack_ratio", "fuel_lhv", "shift_time"} <= set(names)
    grads = jax.grad(lambda c: jaxlap.lap_time(c, track))(car)
    for name in names:
        assert float(getattr(grads, name)) == 0.0, name
    assert float(grads.mass) > 0 and float(grads.cl) > 0  # and the others do


def test_status_codes(car, track):
    lap = jaxlap.solve(jaxlap.with_params(car, power_factor=1e-6), track)
    assert lap.solution.status == solver.LapStatus.cannot_complete and int(lap.solution.failed_at) >= 0
    bad = jax.jit(lambda w: jaxlap.solve(jaxlap.with_params(car, wheelbase=w), track))(-1.0)
    assert bad.solution.status == solver.LapStatus.parameter_out_of_range
    assert jaxlap.PARAMETER_NAMES[int(bad.bad_parameter)] == "wheelbase"
    assert math.isinf(float(bad.solution.lap_time))
    batch = jax.vmap(lambda m: jaxlap.lap_time(jaxlap.with_params(car, thermal_efficiency=m), track))
    times = np.asarray(batch(jnp.asarray([0.3, 5.0])))
    assert np.isfinite(times[0]) and np.isinf(times[1])


def test_simulate_raises_from_the_status(car, track):
    with pytest.raises(ValueError, match=r"cannot complete the lap, its speed drops to zero at .* m \(mesh point"):
        jaxlap.simulate(jaxlap.with_params(car, power_factor=1e-6), track)
    tampered = dataclasses.replace(car, wheelbase=jnp.asarray(-1.0))  # bypasses with_params' eager check
    with pytest.raises(ValueError, match=r"parameter 'wheelbase' must be > 0 m, got -1.0"):
        jaxlap.simulate(tampered, track)


def test_renaming_does_not_recompile(car, track, monkeypatch):
    traces = []
    real = solver.solve_lap
    monkeypatch.setattr(solver, "solve_lap", lambda *a, **k: traces.append(1) or real(*a, **k))
    first = jaxlap.lap_time(car, track)
    traces.clear()
    renamed = dataclasses.replace(car, name="other", source="elsewhere.xlsx", extra_rows=(("x", "1", "-"),))
    assert float(jaxlap.lap_time(renamed, track)) == float(first)
    assert float(jaxlap.lap_time(jaxlap.with_params(renamed, mass=290.0), track)) < float(first)
    assert traces == []
    jaxlap.lap_time(jaxlap.with_params(car, gear_ratios=[2.7, 2.0, 1.6]), track)  # a new shape does trace
    assert traces == [1]


def test_saved_car_gives_identical_laps_and_gradients(car, track, tmp_path):
    changed = jaxlap.with_params(car, cl=-3.5, final_drive=3.2)
    loaded = jaxlap.load_vehicle(jaxlap.save(changed, tmp_path / "car.npz"))
    assert float(jaxlap.lap_time(loaded, track)) == float(jaxlap.lap_time(changed, track))
    grad = jax.grad(lambda c: jaxlap.lap_time(c, track))
    for a, b in zip(jax.tree.leaves(grad(loaded)), jax.tree.leaves(grad(changed)), strict=True):
        np.testing.assert_array_equal(a, b)


def test_tyre_based_lap(tyre_car, tmp_path):
    """A car with tyre models laps on the four-wheel model's steady-state mu; the workbook mode is still there."""
    track = jaxlap.load_track(examples.track)
    tyre_based = jaxlap.simulate(tyre_car, track)
    assert tyre_based.settings["friction_model"].startswith("steady-state mu")
    assert 1.0 < tyre_based.settings["mu_y"] < 2.0  # the FSAE tyre's rig-belt mu 3 x tyre grip factor 0.55
    assert 0 < tyre_based.settings["mu_x"] < tyre_based.settings["mu_y"]  # the FSAE tyre's PDX1 < PDY1
    workbook = jaxlap.simulate(tyre_car, track, friction="workbook")
    assert workbook.settings["mu_y"] == float(tyre_car.mu_y)
    assert np.isfinite(tyre_based.lap_time) and tyre_based.lap_time != workbook.lap_time
    assert float(jaxlap.lap_time(tyre_car, track)) == pytest.approx(tyre_based.lap_time, rel=1e-12)
    # The solver's vehicle of the lap (the GG plot's envelope) carries the friction the lap used: it laps the same.
    vehicle = jaxlap._api.lap_vehicle(tyre_car, tyre_based)
    assert (float(vehicle.mu_y), float(vehicle.mu_x_sensitivity)) == (tyre_based.settings["mu_y"], 0.0)
    again = jax.jit(solver.solve_lap, static_argnames=("n_sectors",))(vehicle, track.mesh, n_sectors=track.n_sectors)
    assert float(again.lap_time) == pytest.approx(tyre_based.lap_time, rel=1e-12)
    assert float(jaxlap._api.lap_vehicle(tyre_car, workbook).mu_y) == float(tyre_car.mu_y)
    assert tyre_based.warnings == ()  # its outer rear wheel passes the tyre's 2000 N at 7 % of the speed weights
    steady = jaxlap.solve(tyre_car, track).steady
    beyond = np.max(np.asarray(steady.wheel_loads)[:, 1], axis=-1) > 2000
    assert float(np.sum(steady.weights[beyond]) / np.sum(steady.weights)) == pytest.approx(0.07, abs=0.005)
    # A tyre rated to 1200 N: the lap names the corner loads its steady mu rests on (test_ymd_api.py tests the
    # check itself).
    text = examples.tyre.read_text().replace("FZMAX                    =    2000", "FZMAX                    =    1200")
    (tmp_path / "rated.tir").write_text(text)
    rated = tyre.load_tir(tmp_path / "rated.tir")
    notes = jaxlap.simulate(dataclasses.replace(tyre_car, tyre_front=rated, tyre_rear=rated), track).warnings
    assert (
        len(notes) == 2
        and "the rear tyre model ('rated.tir') was tested up to 1200 N, but at the cornering" in notes[1]
    )
    # D and B signed negative (PDY1, PDY2 negated): the same forces, so the same lap (mu_x from |mu_x / mu_y|).
    negative = jaxlap.simulate(jaxlap.with_params(tyre_car, **{"tyre.PDY1": -3.0, "tyre.PDY2": 0.5}), track)
    assert negative.lap_time == pytest.approx(tyre_based.lap_time, rel=1e-12)
    assert negative.settings["mu_x"] == pytest.approx(tyre_based.settings["mu_x"], rel=1e-12)
    with pytest.warns(UserWarning, match="usual span of race cars"):
        narrow = jaxlap.with_params(tyre_car, track_front=0.01, track_rear=0.01)  # every zero-yaw state has mu < 0
    with pytest.raises(ValueError, match="tyre model.s. 'FSAE_Defaults.tir' found no steady-state friction"):
        jaxlap.simulate(narrow, track)


def test_a_tyre_file_row_naming_a_folder_says_so(tyre_workbook, tmp_path):
    (tmp_path / "tyres").mkdir()
    bad = _edit_row(tyre_workbook, tmp_path / "folder.xlsx", "Front Tyre File", "tyres")
    with pytest.raises(ValueError, match=r"tyre file 'tyres': tyre file \S*tyres: is a folder"):
        jaxlap.load_vehicle(bad)


def test_a_static_camber_beyond_race_cars_warns(tyre_car):
    with pytest.warns(UserWarning, match=r"'camber_front': -0\.15 rad is outside -0\.1\.\.0\.1 rad, the usual span"):
        jaxlap.with_params(tyre_car, camber_front=-0.15)  # 8.6 deg
    with pytest.raises(ValueError, match=r"must be within -0\.2\.\.0\.2 rad \(SI radians: -2 deg is -0\.0349 rad\)"):
        jaxlap.with_params(tyre_car, camber_front=-2.0)  # degrees typed for radians
