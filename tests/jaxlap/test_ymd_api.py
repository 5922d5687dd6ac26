"""jaxlap's yaw moment diagram and steady mu on the bundled car: wiring, errors, gradients, CLI."""

import csv
import dataclasses
import json
import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxlap
import tyre
import ymd
from jaxlap import _ymd
from jaxlap.cli import main

RESOLUTION = 5  # the CLI test below uses the same grid, so both share one compiled diagram
COARSE_STEADY = dict(speeds=(12.0, 20.0), steer_max_deg=15.0, slip_max_deg=6.0, step_deg=3.0)  # a small steady mu


@pytest.fixture(scope="module")
def car():
    return jaxlap.load_vehicle(jaxlap.examples.vehicle)


@pytest.fixture(scope="module")
def diagram(car):
    return jaxlap.yaw_moment_diagram(car, 16.0, resolution=RESOLUTION)


def test_four_wheel_reads_the_car(car):
    chassis = _ymd.four_wheel(car)
    assert float(chassis.cl) == pytest.approx(float(car.cl * car.cl_scale))
    for name in ("mass", "cg_height", "track_rear", "roll_stiffness_front", "camber_gain_rear", "tyre_grip_factor"):
        assert float(getattr(chassis, name)) == float(getattr(car, name)), name
    assert chassis.grip_scaling == car.grip_scaling
    assert chassis.tyre_front.name == ""  # labels stripped


def test_diagram_shapes_limit_and_derivatives(diagram):
    shape = (RESOLUTION, RESOLUTION)
    for field in ("lat_acc", "yaw_moment", "mu", "converged"):
        assert getattr(diagram, field).shape == shape, field
    np.testing.assert_allclose(diagram.steer, np.deg2rad(np.linspace(-15, 15, RESOLUTION)))  # the default ±15°
    assert bool(jnp.all(diagram.converged))
    assert float(diagram.max_lat_acc) == pytest.approx(float(jnp.max(diagram.lat_acc)))
    assert 10.0 < float(diagram.max_lat_acc) < 30.0 and 1.0 < float(diagram.max_lat_acc_mu) < 3.0
    trim = diagram.derivatives["trim"]
    assert set(trim) == set(ymd.DERIVATIVE_NAMES) and set(diagram.derivatives) == {"trim", "limit"}
    assert trim["dN_dbeta"] > 0 and trim["dAy_ddelta"] > 0 and trim["dAy_dbeta"] < 0
    assert trim["dN_ddelta"] < 0  # total along the steady states: the yaw damping of the added Ay wins (README)
    # Without a steady mu (no grip) the summary keeps its keys: a script reads null, not a missing key.
    without = _ymd.diagram_summary(diagram, None)
    assert without["steady_mu"] is None and "steady mu: none" in _ymd.format_summary(without)


def test_explicit_asymmetric_angles(car):
    # RESOLUTION angles each, so the compiled diagram of the fixture is reused
    steer, slip = [0.0, 1.0, 2.0, 5.0, 9.0], [-4.0, -2.0, 0.0, 1.0, 3.0]
    d = jaxlap.yaw_moment_diagram(car, 20.0, steer_deg=steer, slip_deg=slip)
    assert d.lat_acc.shape == (5, 5) and bool(jnp.all(d.converged))
    np.testing.assert_allclose(d.steer, np.deg2rad(steer))
    np.testing.assert_allclose(d.slip, np.deg2rad(slip))
    assert float(d.lat_acc[-1, 2]) > float(d.lat_acc[0, 2])  # more steer, more Ay


def test_errors(car):
    with pytest.raises(ValueError, match="below 5 m/s"):
        jaxlap.yaw_moment_diagram(car, 4.0)
    with pytest.raises(ValueError, match="below 5 m/s"):
        jaxlap.steady_mu(car, speeds=[3.0, 10.0])
    with pytest.raises(ValueError, match="resolution"):
        jaxlap.yaw_moment_diagram(car, 16.0, resolution=1)
    with pytest.raises(ValueError, match=r"resolution must be an integer within 2\.\.401, got 100000"):
        jaxlap.yaw_moment_diagram(car, resolution=100000)
    with pytest.raises(ValueError, match="speed nan m/s is not a finite speed"):
        jaxlap.yaw_moment_diagram(car, float("nan"))
    with pytest.raises(ValueError, match="speeds is empty"):
        jaxlap.steady_mu(car, speeds=[])
    with pytest.raises(ValueError, match="steer_deg"):
        jaxlap.yaw_moment_diagram(car, 16.0, steer_deg=[1.0])
    with pytest.raises(ValueError, match=r"steer_max_deg must be a positive angle below 90 deg .* got 720"):
        jaxlap.yaw_moment_diagram(car, steer_max_deg=720.0)
    with pytest.raises(ValueError, match=r"slip_deg must be .* within \+-90 \(exclusive\)"):
        jaxlap.yaw_moment_diagram(car, slip_deg=[-90.0, 0.0])
    with pytest.raises(ValueError, match="slip_max_deg must be a positive angle below 90 deg"):
        jaxlap.steady_mu(car, slip_max_deg=180.0)
    plain = dataclasses.replace(car, tyre_front=None, tyre_rear=None)
    with pytest.raises(ValueError, match="no tyre models"):
        jaxlap.yaw_moment_diagram(plain, 16.0)


def test_a_car_without_steady_grip_is_named_not_averaged(car):
    settings = dict(speeds=(12.0, 20.0), steer_max_deg=15.0, slip_max_deg=6.0, step_deg=3.0)
    with pytest.warns(UserWarning, match="usual span of race cars"):
        narrow = jaxlap.with_params(car, track_front=0.01, track_rear=0.01)  # every zero-yaw state has mu < 0
    assert float(_ymd.steady_mu_state(narrow, **settings).mu) == 0.0
    with pytest.raises(ValueError, match=r"no zero-yaw-moment state with grip \(mu > 0\) .* check the tyre data"):
        jaxlap.steady_mu(narrow, **settings)  # the lap's message: test_car.py::test_tyre_based_lap


def test_steady_mu_state_is_differentiable_through_the_car(car):
    # A coarse grid keeps the test small: gradients w.r.t. car leaves, through four_wheel, vs central differences.
    settings = dict(speeds=(12.0, 20.0), steer_max_deg=15.0, slip_max_deg=6.0, step_deg=3.0)

    def mu(values):
        changed = eqx.tree_at(lambda c: (c.cg_height, c.cl_scale, c.tyre_pressure_front), car, tuple(values))
        return _ymd.steady_mu_state(changed, **settings).mu

    p0 = jnp.stack([car.cg_height, car.cl_scale, car.tyre_pressure_front])
    value, grad = jax.jit(jax.value_and_grad(mu))(p0)
    f = jax.jit(mu)
    for i in range(3):
        h = 1e-6 * float(p0[i])
        e = jnp.zeros_like(p0).at[i].set(h)
        np.testing.assert_allclose(grad[i], (f(p0 + e) - f(p0 - e)) / (2 * h), rtol=1e-5, err_msg=str(i))
    assert 1.0 < float(value) < 3.0


def test_cli_ymd_json_and_out(tmp_path, capsys):
    assert main(["ymd", "--resolution", str(RESOLUTION), "--json", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["limit"]["lat_acc_m_s2"] > 10 and 1.0 < summary["steady_mu"]["mu"] < 3.0
    assert summary["steady_mu"]["speeds_m_s"] == list(_ymd.DEFAULT_SPEEDS) and all(summary["steady_mu"]["found"])
    for name in ("ymd.png", "steady_mu.png", "ymd.json", "ymd_yaw_moment.csv", "ymd_lat_acc.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    with open(tmp_path / "ymd_lat_acc.csv", newline="") as fh:  # the header cell holds no comma: columns line up
        rows = list(csv.reader(fh))
    assert rows[0][0] == "steer_deg \\ slip_deg (lat_acc [m/s^2])"
    assert {len(row) for row in rows} == {RESOLUTION + 1} and len(rows) == RESOLUTION + 1
    assert main(["ymd", "--speed", "3"]) == 2
    assert "below 5 m/s" in capsys.readouterr().err
    narrow = ["--set", "track_front=0.01", "--set", "track_rear=0.01"]  # no steady mu: the diagram still shows
    assert main(["ymd", *narrow, "--resolution", str(RESOLUTION), "--json"]) == 0
    out = capsys.readouterr()
    assert "jaxlap: warning: no steady-state mu: no zero-yaw-moment state with grip" in out.err
    assert json.loads(out.out)["steady_mu"] is None  # the key stays: a script reads null
    assert any("no steady-state mu" in note for note in json.loads(out.out)["warnings"])


def test_corner_loads_above_the_tested_loads_are_named(car, tmp_path):
    text = jaxlap.examples.tyre.read_text()
    lines = [("FZMAX = 300" if line.split("=")[0].strip() == "FZMAX" else line) for line in text.splitlines()]
    (tmp_path / "light.tir").write_text("\n".join(lines))
    light = tyre.load_tir(tmp_path / "light.tir")
    assert _ymd.tested_range_warnings(car) == []
    notes = _ymd.tested_range_warnings(dataclasses.replace(car, tyre_rear=light))
    assert len(notes) == 1 and "the rear tyre model ('light.tir') was tested up to 300 N" in notes[0]
    grid = tyre.grid_from_model(car.tyre_front, gamma=[0.0, 0.02], fz=[200.0, 400.0])
    assert (
        "front tyre model (coefficient grid) was tested up to 400 N"
        in _ymd.tested_range_warnings(dataclasses.replace(car, tyre_front=grid))[0]
    )


def _with_fz_max(path, fz_max: float):
    """The bundled tyre as a file rated up to `fz_max` N."""
    text = jaxlap.examples.tyre.read_text()
    lines = [(f"FZMAX = {fz_max:g}" if line.split("=")[0].strip() == "FZMAX" else line) for line in text.splitlines()]
    path.write_text("\n".join(lines))
    return tyre.load_tir(path)


def test_the_steady_states_corner_loads_balance_the_car(car):
    # Independent of the load-transfer rule: the four loads carry weight and downforce, and their left-right
    # differences the roll moment m*Ay*h (no wheel lifts on the bundled car).
    steady = jaxlap.steady_mu(car, **COARSE_STEADY)
    chassis = _ymd.four_wheel(car)
    tracks = np.array([float(car.track_front), float(car.track_rear)])
    for speed, lat_acc, loads in zip(steady.speeds, steady.lat_acc, np.asarray(steady.wheel_loads)):
        np.testing.assert_allclose(loads.sum(axis=-1), ymd.static_loads(chassis, speed), rtol=1e-12)
        moment = np.sum((loads[:, 1] - loads[:, 0]) / 2 * tracks)
        assert moment == pytest.approx(float(car.mass * lat_acc * car.cg_height), rel=1e-12)
    summary = _ymd.diagram_summary(jaxlap.yaw_moment_diagram(car, 16.0, resolution=RESOLUTION), steady)
    assert summary["steady_mu"]["outer_corner_load_N"] == np.max(steady.wheel_loads, axis=-1).tolist()
    assert "outer corner loads there, front/rear N" in _ymd.format_summary(summary)


def test_cornering_loads_above_the_tested_loads_are_named(car, tmp_path):
    # Static loads of 700-900 N pass a 1100 N grid, but the outer wheels at the limit carry about 1300-1500 N:
    # the grid holds its 1100 N values there, and every speed weight rests on them.
    grid = tyre.grid_from_model(car.tyre_front, gamma=[-0.03, 0.02], fz=[200.0, 600.0, 1100.0])
    on_grid = dataclasses.replace(car, tyre_front=grid, tyre_rear=grid)
    assert _ymd.tested_range_warnings(on_grid) == []
    with pytest.warns(UserWarning) as record:
        jaxlap.steady_mu(on_grid, **COARSE_STEADY)
    notes = [str(w.message) for w in record]
    assert len(notes) == 2
    assert notes[1].startswith("the rear tyre model (coefficient grid) was tested up to 1100 N, but at the cornering")
    assert "(at 12, 20 m/s, 100% of the speed weights): the grid holds its edge values" in notes[1]
    # A .tir rated to 1450 N: only the faster speed's outer wheels go beyond it, with that speed's share.
    rated = dataclasses.replace(
        car, tyre_front=_with_fz_max(tmp_path / "a.tir", 1450), tyre_rear=_with_fz_max(tmp_path / "b.tir", 1450)
    )
    steady = _ymd.steady_mu_state(rated, **COARSE_STEADY)
    share = float(steady.weights[1] / steady.weights.sum())
    rear = np.asarray(steady.wheel_loads)[:, 1].max(axis=-1)
    assert rear[0] < 1450 < rear[1]
    notes = _ymd.cornering_load_warnings(rated, steady)
    assert len(notes) == 2 and f"outer rear corner carries up to {rear[1]:.0f} N (at 20 m/s, {share:.0%} of" in notes[1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jaxlap.steady_mu(car, **COARSE_STEADY)  # the bundled car's loads are within its tyre's 2000 N


def test_what_limits_a_steady_mu_is_named(car):
    # km/h typed for m/s: 90 m/s finds no state; the speed gets weight 0 and the warning says so.
    with pytest.warns(UserWarning, match=r"no zero-yaw-moment state with grip at 90 m/s: those speeds get weight 0"):
        steady = jaxlap.steady_mu(car, **{**COARSE_STEADY, "speeds": (12.0, 90.0)})
    assert steady.found.tolist() == [True, False]
    # A best state at the largest steer searched: the limit may lie beyond it.
    at_edge = steady._replace(steer=jnp.deg2rad(jnp.array([15.0, 0.0])), found=jnp.array([True, True]))
    notes = _ymd.steady_state_warnings(car, at_edge, steer_max_deg=15.0)
    assert notes == [
        "the best zero-yaw-moment state at 12 m/s lies at the largest steer searched, 15 deg: the cornering limit "
        "may need more steer, so the steady-state mu there is a lower bound (jaxlap.steady_mu(car, "
        "steer_max_deg=...) searches further)"
    ]


def test_set_on_the_command_line_checks_the_tested_ranges_again():
    # The reader warns of what the workbook's car is; a --set change that leaves the tested loads is named too.
    import argparse

    from jaxlap import cli

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        cli._load_car(argparse.Namespace(vehicle=str(jaxlap.examples.vehicle), set=["mass=1200"]))
    notes = [str(w.message) for w in record]
    assert len(notes) == 2 and all("fsae_car.xlsx with --set: " in note for note in notes)
    assert "the front tyre model ('FSAE_Defaults.tir') was tested up to 2000 N" in notes[0]


def test_a_tyre_pressure_outside_the_tested_pressures_is_named(car):
    # The bundled tyre's PRESMIN..PRESMAX is 50..150 kPa; a grid's range is its pressure axis.
    def pressures(car, front, rear=None):
        return dataclasses.replace(car, tyre_pressure_front=front, tyre_pressure_rear=front if rear is None else rear)

    assert _ymd.tested_range_warnings(pressures(car, 149e3)) == []
    for pressure in (830e3, 30e3):  # a value in psi x 10, a bicycle-like pressure
        notes = _ymd.tested_range_warnings(pressures(car, pressure))
        assert len(notes) == 2 and f"rear tyre pressure is {pressure / 1e3:g} kPa" in notes[1]
        assert "the rear tyre model ('FSAE_Defaults.tir') was tested from 50 to 150 kPa" in notes[1]
    # each axle's own pressure: only the rear one is outside
    notes = _ymd.tested_range_warnings(pressures(car, 100e3, 160e3))
    assert len(notes) == 1 and "the car's rear tyre pressure is 160 kPa" in notes[0]
    grid = tyre.grid_from_model(car.tyre_front, gamma=[-0.03, 0.02], fz=[200.0, 1500.0], pressure=[70e3, 90e3])
    at_grid = dataclasses.replace(car, tyre_front=grid, tyre_rear=grid)
    assert _ymd.tested_range_warnings(at_grid) == []
    notes = _ymd.tested_range_warnings(pressures(at_grid, 100e3))
    assert notes[0].startswith("the front tyre model (coefficient grid) was tested from 70 to 90 kPa")
    # A fit to one set pressure (12 psi) spans only the rig's scatter about it: the car's 83 kPa is tested.
    one = tyre.grid_from_model(car.tyre_front, gamma=[-0.03, 0.02], fz=[200.0, 1500.0], pressure=[82.73e3, 82.75e3])
    assert _ymd.tested_range_warnings(pressures(dataclasses.replace(car, tyre_front=one, tyre_rear=one), 83e3)) == []


def test_a_static_camber_outside_the_tested_inclinations_is_named(car):
    """A TTC-like left tyre tested at 0..4 deg: the car's -1.5 deg runs its data at +1.5 deg (the right-hand
    tyre mirrors it), inside; +1 deg of camber runs it at -1 deg, outside. A grid is right-hand data as it is."""
    tested = tyre.replace(car.tyre_front, CAMMIN=0.0, CAMMAX=math.radians(4.0))
    assert tested.tyreside == "LEFT"
    ttc_like = dataclasses.replace(car, tyre_front=tested, tyre_rear=tested)
    assert _ymd.tested_range_warnings(jaxlap.with_params(ttc_like, camber_front=math.radians(-1.5))) == []
    (note,) = _ymd.tested_range_warnings(jaxlap.with_params(ttc_like, camber_front=math.radians(1.0)))
    assert note == (
        "the front tyre model ('FSAE_Defaults.tir') was tested at inclinations 0 to 4 deg (ISO-W, as measured), but "
        "the car's static front camber of 1 deg runs it at -1 deg: the Magic Formula extrapolates beyond them, so "
        "its friction there is a guess"
    )
    grid = tyre.grid_from_model(car.tyre_front, gamma=[0.0, 0.02], fz=[200.0, 1500.0], pressure=[70e3, 90e3])
    notes = _ymd.tested_range_warnings(dataclasses.replace(car, tyre_front=grid, tyre_rear=grid))
    assert any("front tyre model (coefficient grid) was tested at inclinations 0 to 1.15 deg" in n for n in notes)


def test_steady_mu_searches_every_steer_column_and_converges_with_the_step(car):
    # The original tool's steer window moves at most two steps per speed, so it lags the best steer as that falls
    # with speed, and its mu depends on the step; searching every column converges.
    every = [float(_ymd.steady_mu_state(car, step_deg=step).mu) for step in (1.0, 2.0)]
    window = [float(_ymd.steady_mu_state(car, step_deg=step, narrow_steer=True).mu) for step in (1.0, 2.0)]
    assert every[0] == pytest.approx(every[1], rel=2e-3)
    assert abs(window[1] - window[0]) > 0.01 * every[0]
    assert every[0] > max(window)  # the window only ever removes columns


def test_a_limit_point_on_the_edge_of_the_grid_is_named(car, diagram):
    assert _ymd.limit_edge_warnings(diagram) == []  # the defaults keep the bundled car's limit inside
    # Radians typed for degrees: 0.2 deg of steer at most, so the largest Ay sits on the steer edge.
    with pytest.warns(
        UserWarning, match=r"limit point \(largest Ay.*\) lies on the edge of its grid, at steer 0\.20 deg"
    ):
        edge = jaxlap.yaw_moment_diagram(car, 16.0, steer_max_deg=0.2, resolution=RESOLUTION)
    assert int(edge.limit_index[0]) == RESOLUTION - 1


def test_a_diagram_mostly_unconverged_is_named_and_the_summary_has_units(diagram):
    assert _ymd.converged_share_warnings(diagram) == []
    few = np.zeros(diagram.converged.shape, bool)
    few[: max(1, few.shape[0] // 10)] = True  # a tenth of the rows converged, as with a CG height of 5 m
    failing = eqx.tree_at(lambda d: d.converged, diagram, jnp.asarray(few))
    (note,) = _ymd.converged_share_warnings(failing)
    assert note.startswith(f"only {100 * few.mean():.1f} % of the yaw moment diagram's points reached a steady state")
    summary = _ymd.diagram_summary(diagram)
    assert summary["derivative_units"] == {"dN_dbeta": "N*m/rad", "dN_ddelta": "N*m/rad", "dAy_dbeta": "m/s^2/rad",
                                           "dAy_ddelta": "m/s^2/rad"}  # fmt: skip
    assert "dN_dbeta" in _ymd.format_summary(summary) and "N*m/rad" in _ymd.format_summary(summary)


def test_angles_beyond_the_tyres_tested_slip_angles_are_named(car, diagram):
    assert _ymd.tested_slip_warnings(car, diagram) == []  # the bundled tyre: ALPMIN..ALPMAX of +-1.5 rad
    steer, slip = (np.degrees(float(np.max(np.abs(a)))) for a in (diagram.steer, diagram.slip))
    tested = np.radians((slip + steer + slip) / 2)  # between the rear tyres' reach and the front ones'
    narrow = tyre.replace(car.tyre_front, ALPMIN=-tested, ALPMAX=tested)
    (note,) = _ymd.tested_slip_warnings(dataclasses.replace(car, tyre_front=narrow, tyre_rear=narrow), diagram)
    assert note.startswith(f"the yaw moment diagram's angles (body slip up to {slip:.3g} deg, steer up to {steer:.3g}")
    assert "reach front slip angles beyond the front tyre model's tested ones ('FSAE_Defaults.tir': up to" in note


def test_km_h_typed_for_m_s_is_named(car):
    # The bundled car's rev-limited top speed is 40.5 m/s: a diagram at 57.6 (16 m/s in km/h) is not a state it
    # reaches, and a weighting speed outside the speeds solved does not peak the weights.
    assert _ymd.top_speed_warnings(car, 40.0) == []
    (note,) = _ymd.top_speed_warnings(car, 57.6)
    assert note.startswith("speed 57.6 m/s is above the car's rev-limited top speed, 40.5 m/s")
    assert "(57.6 km/h is 16 m/s)" in note
    with pytest.warns(UserWarning, match=r"weighting_speed 57\.6 m/s lies outside the speeds solved \(12\.\.20 m/s\)"):
        jaxlap.steady_mu(car, **COARSE_STEADY, weighting_speed=57.6)
