"""End to end: workbooks -> simulate, with_params, lap_time, exports, every shared track."""

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxlap

OPENLAP = "data/openlap"


@pytest.fixture(scope="module")
def example():
    """The bundled car without its tyre models (OpenLAP's point-mass friction) on the bundled track."""
    car = dataclasses.replace(jaxlap.load_vehicle(jaxlap.examples.vehicle), tyre_front=None, tyre_rear=None)
    return car, jaxlap.load_track(jaxlap.examples.track)


def test_fsae_reference_through_readers(shared):
    """FSAE Car @ 2019 Endurance from the workbooks at 1 m: OpenLAP MATLAB gives 101.8126 s."""
    car = jaxlap.load_vehicle(shared / OPENLAP / "caltech-fsae" / "FSAE Car.xlsx")
    track = jaxlap.load_track(shared / OPENLAP / "caltech-fsae" / "2019_Endurance.xlsx", mesh_size=1.0)
    result = jaxlap.simulate(car, track)
    assert result.lap_time == pytest.approx(101.81260171980115, abs=5e-5)
    assert sum(result.sector_times) == pytest.approx(result.lap_time, rel=1e-12)
    ref = json.loads((shared / "reference/openlap/FSAE_Car__2019_Endurance/summary.json").read_text())["results"]
    assert result.kpis["speed_min_mps"] == pytest.approx(ref["v_min_mps"], rel=1e-5)
    assert result.kpis["speed_max_mps"] == pytest.approx(ref["v_max_mps"], rel=1e-5)
    assert result.kpis["lat_acc_max_mps2"] == pytest.approx(ref["lat_acc_max_mps2"], rel=1e-4)
    assert result.kpis["percent_in_corners"] == pytest.approx(ref["percent_in_corners"])
    assert result.kpis["percent_in_accel"] == pytest.approx(ref["percent_in_accel"], abs=1.0)
    assert result.kpis["percent_in_gear"] == [pytest.approx(ref["percent_in_gear"])]  # one gear
    # OpenLAP writes an apex's throttle into every pass (quirk 6) and jaxlap keeps each point's own, so the KPIs
    # built on the throttle differ (README, "Accuracy against OpenLAP"): the fuel 1.3 % higher here, the time at
    # full throttle 79.4 % against 77.9 % of OpenLAP's final trace.
    assert result.kpis["fuel_used_kg"] / ref["fuel_cons_total_kg"] == pytest.approx(1.013, abs=1e-3)
    assert result.kpis["percent_in_full_throttle"] == pytest.approx(79.4, abs=0.05)
    assert ref["percent_in_full_tps_corrected_derived"] == pytest.approx(77.9, abs=0.05)


# Each track is a shape of its own, so a compilation of its own: three (a workbook with elevation, a closed and an
# open logged-data track) run by default, the others with the slow tests.
_SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    "name",
    [
        "Spa-Francorchamps.xlsx",
        pytest.param("Autodromo Nazionale Monza.xlsx", marks=_SLOW),
        pytest.param("Donington Park.xlsx", marks=_SLOW),
        pytest.param("Indianapolis Motor Speedway.xlsx", marks=_SLOW),
        pytest.param("FSAE Skidpad.xlsx", marks=_SLOW),
        "Paul Ricard Data.csv",
        "Portaria Data.csv",
    ],
)
def test_every_shared_track_is_sensible(shared, name):
    """Finite positive speed everywhere (the standing start of an open track aside), below top speed."""
    car = jaxlap.load_vehicle(shared / OPENLAP / "Formula 1.xlsx")
    for mode in ["speed & latacc", "speed & yaw"] if name.endswith(".csv") else [None]:
        track = jaxlap.load_track(shared / OPENLAP / name, mesh_size=1.0, log_mode=mode)
        result = jaxlap.simulate(car, track)
        v = result.channels["speed"][0 if track.closed else 1 :]
        assert np.all(np.isfinite(v)) and np.all(v > 0)
        assert v.max() <= result.kpis["vehicle_top_speed_mps"] + 1e-9
        assert 0 < result.lap_time < track.length / 10
        if mode is not None:  # a logged track's curvature settings move the lap: the result names them
            assert (result.settings["log_mode"], result.settings["filter_dt_s"]) == (mode.split()[-1], 0.1)


def test_skidpad_lap_matches_circle_speed(shared):
    """OpenLAP's skidpad (R = 9.125 m circles): in the middle of a circle the speed is the steady-state value."""
    car = jaxlap.load_vehicle(shared / OPENLAP / "caltech-fsae" / "FSAE Car.xlsx")
    track = jaxlap.load_track(shared / OPENLAP / "FSAE Skidpad.xlsx", mesh_size=0.5)
    result = jaxlap.simulate(car, track)
    middle = np.abs(np.asarray(track.curvature) - 1 / 9.125) < 1e-9
    assert middle.sum() > 50
    v = result.channels["speed"][middle]
    # mu(Fz) with load sensitivity and downforce: solve mu(Fz/4)*Fz = m v^2 / R by fixed point.
    m, g, r = 250.0, 9.81, 9.125
    d = 0.5 * 1.225 * 0.486 * 1.768
    speed = 10.0
    for _ in range(200):
        fz = m * g + d * speed**2
        mu = 2.0 + 1e-4 * (250 * g - fz / 4)
        speed = math.sqrt(mu * fz * r / m)
    assert np.all(v <= speed + 1e-6)
    assert np.median(v) == pytest.approx(speed, rel=2e-3)  # drag compensation takes a little


def test_with_params_and_params(example):
    car, track = example
    p = jaxlap.params(car)
    assert set(p) == set(jaxlap.PARAMETER_NAMES) and "final_drive" in p and "gear_ratios" in p  # no tyre models
    heavier = jaxlap.with_params(car, mass=float(p["mass"]) + 20, cl=float(p["cl"]) * 0.5)
    assert float(jaxlap.params(heavier)["mass"]) == float(p["mass"]) + 20
    assert jaxlap.simulate(heavier, track).lap_time > jaxlap.simulate(car, track).lap_time
    with pytest.raises(ValueError, match="valid names are"):
        jaxlap.with_params(car, masss=1.0)
    with pytest.raises(ValueError, match="'mass' must be > 0 kg, got -5.0"):
        jaxlap.with_params(car, mass=-5.0)
    with pytest.raises(ValueError, match="finite"):
        jaxlap.with_params(car, cl=float("nan"))
    with pytest.raises(ValueError, match=r"'gear_ratios' must be > 0, got \[2.0, -1.0\]"):
        jaxlap.with_params(car, gear_ratios=[2.0, -1.0])
    with pytest.raises(ValueError, match="scalar"):
        jaxlap.with_params(car, mass=[1.0, 2.0])


def test_lap_time_is_pure_jit_vmap(example):
    car, track = example
    expected = jaxlap.simulate(car, track).lap_time
    assert float(jax.jit(jaxlap.lap_time)(car, track)) == pytest.approx(expected, rel=1e-12)
    masses = jnp.array([280.0, 300.0, 320.0])
    batch = jax.vmap(lambda m: jaxlap.lap_time(jaxlap.with_params(car, mass=m), track))(masses)
    singles = [jaxlap.simulate(jaxlap.with_params(car, mass=float(m)), track).lap_time for m in masses]
    np.testing.assert_allclose(batch, singles, rtol=1e-12)
    # A failed setup in a batch is flagged (inf), the others are untouched.
    grips = jnp.array([1.0, 0.0])
    flagged = jax.vmap(lambda k: jaxlap.lap_time(jaxlap.with_params(car, grip_factor=k), track))(grips)
    assert np.isfinite(flagged[0]) and np.isinf(flagged[1])


def test_simulate_errors(example):
    car, track = example
    with pytest.raises(ValueError, match="cannot complete"):
        jaxlap.simulate(jaxlap.with_params(car, grip_factor=1e-3), track)
    with pytest.raises(
        ValueError, match="'grip_factor' must be within \(0, 5\] \(a multiplier: 0.75 for 75 %\), got 0.0"
    ):
        jaxlap.with_params(car, grip_factor=0.0)
    with pytest.raises(ValueError, match="friction must be 'auto', 'workbook' or 'tyre'"):
        jaxlap.simulate(car, track, friction="magic")


def test_exports(example, tmp_path):
    car, track = example
    result = jaxlap.simulate(car, track)
    paths = result.write(tmp_path)
    summary = json.loads(paths[0].read_text())
    assert summary["lap_time_s"] == pytest.approx(result.lap_time)
    assert len(summary["sector_times_s"]) == track.n_sectors
    header = paths[1].read_text().splitlines()[0]
    assert "speed [m/s]" in header and "distance [m]" in header
    assert len(paths[1].read_text().splitlines()) == track.n_points + 1
    lines = paths[2].read_text().splitlines()
    rows = lines[lines.index(next(line for line in lines if line.startswith("time,"))) + 2 :]
    assert len(rows) == pytest.approx(result.lap_time * 50, abs=2)
    with pytest.raises(ValueError, match="summary.json is a file; expected a folder"):
        result.write(paths[0])


def test_backward_direction_lap(example, tmp_path):
    """The example track driven Backward: a finite lap with positive speed everywhere, close to the forward one."""
    import openpyxl

    car, track = example
    wb = openpyxl.load_workbook(jaxlap.examples.track)
    info = wb["Info"]
    row = next(r for r in range(1, 8) if str(info.cell(r, 2).value).strip() == "Forward")
    info.cell(row, 2).value = "Backward"
    path = tmp_path / "backward.xlsx"
    wb.save(path)
    backward = jaxlap.load_track(path)
    result = jaxlap.simulate(car, backward)
    assert np.all(result.channels["speed"] > 0)
    forward = jaxlap.simulate(car, track).lap_time
    assert result.lap_time == pytest.approx(forward, rel=0.05) and result.lap_time != forward


def test_saved_json_loads_through_the_readers(example, tmp_path):
    car, track = example
    for obj, loader in ((car, jaxlap.load_vehicle), (track, jaxlap.load_track)):
        path = jaxlap.save(obj, tmp_path / f"{type(obj).__name__}.json")
        reloaded = loader(path)
        assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(obj), jax.tree.leaves(reloaded)))
    with pytest.raises(ValueError, match="not a saved Car"):
        jaxlap.load_vehicle(tmp_path / "Track.json")


def test_the_lap_time_converges_linearly_in_the_mesh_size(example):
    # OpenLAP's march is first order in the mesh size h: halving h halves the error, so the 0.5 m default reads
    # about 0.3 s (0.5 %) slow on the bundled lap against the h -> 0 extrapolation (README, "Input checks").
    car, _ = example
    times = [
        float(jaxlap.lap_time(car, jaxlap.load_track(jaxlap.examples.track, mesh_size=h))) for h in (1.0, 0.5, 0.25)
    ]
    assert times[0] > times[1] > times[2]
    assert (times[0] - times[1]) / (times[1] - times[2]) == pytest.approx(2.0, abs=0.3)
    limit = times[2] - (times[1] - times[2])  # Richardson extrapolation of a first-order error
    assert 0.2 < times[1] - limit < 0.45


def test_percent_in_gear_has_an_entry_per_gear_of_the_car(example):
    # The bundled six-speed car never reaches its top gears on the autocross: they read 0, not absent.
    car, track = example
    result = jaxlap.simulate(car, track)
    share = result.kpis["percent_in_gear"]
    gear = result.channels["gear"]
    assert len(share) == 6 and gear.max() < 6 and share[5] == 0.0
    assert share == [pytest.approx(100 * np.mean(gear == g)) for g in range(1, 7)]


def test_settings_floats_are_the_shortest_that_read_back():
    """A float32 run's mu_y of 1.6 goes into summary.json as 1.6, not 1.600000023841858; float64 stays exact."""
    from jaxlap._api import _shortest

    assert _shortest(np.float32(1.6)) == 1.6 and np.float32(_shortest(np.float32(1.6))) == np.float32(1.6)
    assert _shortest(np.float64(0.1) + np.float64(0.2)) == 0.1 + 0.2
