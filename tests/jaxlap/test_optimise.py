"""`jaxlap.optimise` against answers computed independently (dense sweeps of the exact model): Adam, L-BFGS, a
smoothed run polished on the exact model; bounds, flat starts, ties; the `jaxlap optimise` command."""

import dataclasses
import json
import warnings

import numpy as np
import pytest

import jaxlap
from jaxlap import _optimise, examples
from jaxlap.cli import main

MESH = 5.0  # m
FD_BOUNDS = (2.5, 4.5)
STEPS = 100
SMOOTHING = 1.0  # m/s


@pytest.fixture(scope="module")
def car_track():
    return dataclasses.replace(
        jaxlap.load_vehicle(examples.vehicle), tyre_front=None, tyre_rear=None
    ), jaxlap.load_track(examples.track, mesh_size=MESH)


def resolution(lap: np.ndarray) -> tuple[float, float]:
    """The best lap of a sweep and how much a step of the sweep can hide there (largest change to a neighbour)."""
    k = np.unravel_index(np.argmin(lap), lap.shape)
    neighbours = []
    for axis in range(lap.ndim):
        for d in (-1, 1):
            j = list(k)
            j[axis] += d
            if 0 <= j[axis] < lap.shape[axis]:
                neighbours.append(abs(lap[tuple(j)] - lap[k]))
    return float(lap[k]), max(neighbours)


def assert_inside(history_params: dict, bounds: dict):
    for name, (low, high) in bounds.items():
        values = history_params[name]
        assert np.all(values >= low) and np.all(values <= high), name


@pytest.fixture(scope="module")
def final_drive(car_track):
    car, track = car_track
    dense = jaxlap.sweep(car, track, {"final_drive": np.linspace(*FD_BOUNDS, 64)})
    found = jaxlap.optimise(car, track, ["final_drive"], bounds={"final_drive": FD_BOUNDS}, starts=4, steps=STEPS)
    return dense, found


def test_best_final_drive_within_the_dense_sweeps_resolution(car_track, final_drive):
    """The exact lap is rough in the final drive (gear and torque-table kinks); several starts find the basin."""
    car, track = car_track
    dense, found = final_drive
    best, hidden = resolution(dense.lap_time)
    assert dense.ok.all()
    assert found.lap_time <= best + hidden
    assert found.lap_time <= found.start_lap_time
    assert found.lap_time == pytest.approx(float(jaxlap.lap_time(found.car, track)), rel=1e-15)
    assert float(found.car.final_drive) == pytest.approx(float(found.params["final_drive"]), rel=1e-15)
    assert found.history.value.shape[1] == 4 and not np.any(np.isnan(found.history.value))
    assert_inside(found.history.params, {"final_drive": FD_BOUNDS})


def starts_of(found) -> list[dict]:
    """The starting points of a run (its history's first row)."""
    return [{"final_drive": fd} for fd in found.history.params["final_drive"][0]]


def test_smoothed_optimum_polished_on_the_exact_model(car_track, final_drive):
    """Optimising the smoothed lap (1 m/s) from the exact run's starts ends a few ms of exact lap time from the best
    (the smoothed optimum sits at a taller final drive); the exact-model polish closes the gap to the dense sweep's
    resolution and is never worse than the unpolished optimum (`polish_steps=0`). (`polish_steps=STEPS` with four
    starts reuses the compiled exact-model step of the fixture's run.)"""
    car, track = car_track
    dense, exact_run = final_drive
    best, hidden = resolution(dense.lap_time)
    options = dict(bounds={"final_drive": FD_BOUNDS}, starts=starts_of(exact_run), steps=STEPS, smoothing=SMOOTHING)
    unpolished = jaxlap.optimise(car, track, ["final_drive"], polish_steps=0, **options)
    found = jaxlap.optimise(car, track, ["final_drive"], polish_steps=STEPS, **options)
    assert unpolished.polish is None and unpolished.smoothing == found.smoothing == SMOOTHING
    assert unpolished.lap_time == float(jaxlap.lap_time(unpolished.car, track))  # the exact model
    assert unpolished.lap_time != float(jaxlap.lap_time(unpolished.car, track, smoothing=SMOOTHING))
    assert unpolished.start_lap_time == found.start_lap_time == float(jaxlap.lap_time(car, track))
    h, polish = found.history, found.polish
    assert polish.smoothed_lap_time == unpolished.lap_time > best + hidden  # what the polish is for
    assert found.lap_time <= unpolished.lap_time and polish.kept
    assert found.lap_time <= best + hidden
    assert found.lap_time == pytest.approx(float(jaxlap.lap_time(found.car, track)), rel=1e-15)
    assert 0 < polish.steps <= STEPS
    assert polish.history.value.shape == (polish.steps + 1, 4) and np.all(np.isfinite(polish.history.value))
    each_best = h.params["final_drive"][np.argmin(h.value, axis=0), np.arange(4)]  # each start's smoothed best
    np.testing.assert_allclose(polish.history.params["final_drive"][0], each_best, rtol=1e-15)
    assert_inside(polish.history.params, {"final_drive": FD_BOUNDS})


def test_lbfgs_finds_the_best_final_drive(car_track, final_drive):
    """optax's L-BFGS (zoom line search, box by a sigmoid) on the exact, piecewise-smooth lap from the Adam run's
    starts: within the dense sweep's resolution of the best, bounds never violated."""
    car, track = car_track
    dense, adam = final_drive
    best, hidden = resolution(dense.lap_time)
    found = jaxlap.optimise(
        car,
        track,
        ["final_drive"],
        bounds={"final_drive": FD_BOUNDS},
        starts=starts_of(adam),
        steps=STEPS,
        method="lbfgs",
    )
    assert found.method == "lbfgs" and found.polish is None
    assert found.lap_time <= best + hidden
    assert found.lap_time == pytest.approx(float(jaxlap.lap_time(found.car, track)), rel=1e-15)
    assert not np.any(np.isnan(found.history.value))
    assert_inside(found.history.params, {"final_drive": FD_BOUNDS})


def test_cl_and_mass_at_fixed_aero_efficiency(car_track):
    """CD follows CL (|CL/CD| = 1 fixed), so downforce costs drag and the best CL is inside the box; mass goes to
    its lower bound. The answer: a dense grid of the exact model."""
    car, track = car_track
    car = jaxlap.with_params(car, cd=float(car.cl))  # |CL/CD| = 1
    bounds = {"cl": (-8.0, -1.0), "mass": (250.0, 320.0)}
    axes = {"cl": np.linspace(*bounds["cl"], 29), "mass": np.linspace(*bounds["mass"], 4), "aero_efficiency": [1.0]}
    dense = jaxlap.sweep(car, track, axes).lap_time[..., 0]
    best, hidden = resolution(dense)
    best_cl = axes["cl"][np.unravel_index(np.argmin(dense), dense.shape)[0]]
    assert -7.5 < best_cl < -1.5  # an interior optimum
    starts = [{"cl": -2.0, "mass": 300.0}, {"cl": -7.0, "mass": 260.0}]
    found = jaxlap.optimise(
        car, track, ["cl", "mass"], bounds=bounds, fixed_ratio={"cd": "cl"}, starts=starts, steps=STEPS
    )
    assert found.lap_time <= best + hidden
    assert float(found.params["mass"]) == pytest.approx(250.0, abs=0.5)
    assert found.at_bound == {"cl": 0, "mass": -1}  # flagged: the lap gains beyond the box
    assert float(found.params["cl"]) == pytest.approx(best_cl, abs=2 * np.diff(axes["cl"])[0])
    assert float(found.car.cd) == pytest.approx(float(found.car.cl), rel=1e-12)
    assert_inside(found.history.params, bounds)


def test_the_optimised_car_gets_the_laps_tyre_checks():
    # More downforce loads the tyres beyond their data: the optimum says so, as a lap of it would.
    car = jaxlap.load_vehicle(examples.vehicle)
    with pytest.warns(UserWarning, match=r"the optimised car: the rear tyre model .* tested up to 2000 N, but at the"):
        _optimise._warn_of_its_tyres(jaxlap.with_params(car, cl=-6.0), {"smoothing": 0.0})


def test_flat_start_gives_no_nan(car_track):
    """The steering rack ratio does not change the lap (a flat objective): no step, no NaN."""
    car, track = car_track
    with pytest.warns(UserWarning, match="cannot change this lap time.*steering_rack_ratio: not in the lap model"):
        found = jaxlap.optimise(car, track, ["steering_rack_ratio"], steps=STEPS)
    assert found.steps == 0 and found.converged.all()
    assert found.lap_time == found.start_lap_time
    assert np.all(np.isfinite(found.history.value)) and np.all(np.isfinite(found.history.grad_norm))
    low, high = found.bounds["steering_rack_ratio"]
    # default bounds: 10 typical steps (0.5) either way, the lower end kept inside the open range (> 0)
    assert 0 < low < 1e-3 and high == pytest.approx(10.0)


def test_bad_requests_are_value_errors(car_track, final_drive):
    car, track = car_track
    with pytest.raises(ValueError, match="not in wrt"):
        jaxlap.optimise(car, track, ["final_drive"], bounds={"mass": (200, 300)})
    with pytest.raises(ValueError, match="cannot be free"):
        jaxlap.optimise(car, track, ["cl", "cd"], fixed_ratio={"cd": "cl"})
    with pytest.raises(ValueError, match="outside its bounds"):
        jaxlap.optimise(car, track, ["final_drive"], bounds={"final_drive": FD_BOUNDS}, starts=[{"final_drive": 5.0}])
    with pytest.raises(ValueError, match="needs smoothing > 0"):
        jaxlap.optimise(car, track, ["final_drive"], polish_steps=10)
    with pytest.raises(ValueError, match="polish_steps must be an integer >= 0"):
        jaxlap.optimise(car, track, ["final_drive"], polish_steps=-1, smoothing=SMOOTHING)
    for name, value in (("steps", 2.5), ("starts", True), ("starts", 0)):
        with pytest.raises(ValueError, match=f"{name} must be an integer >= 1, got {value!r}"):
            jaxlap.optimise(car, track, ["final_drive"], **{name: value})
    with pytest.raises(ValueError, match=r"start 0 of starts must be a mapping .*\(\['final_drive'\]\); it lacks"):
        jaxlap.optimise(car, track, ["final_drive"], starts=[{"cl": -3.0}])
    with pytest.raises(ValueError, match=r"bounds of 'mass' \(-10, 300\) leave its allowed range: it must be > 0 kg"):
        jaxlap.optimise(car, track, ["mass"], bounds={"mass": (-10, 300)})
    with pytest.raises(ValueError, match=r"bounds of 'cd' .* must be <= 0 \(OpenLAP's signs"):
        jaxlap.optimise(car, track, ["cd"], bounds={"cd": (-2.0, 0.5)})
    with pytest.raises(ValueError, match="learning_rate must be > 0"):
        jaxlap.optimise(car, track, ["final_drive"], learning_rate=-1.0)
    with pytest.raises(ValueError, match="learning_rate 0.1 is Adam's step: L-BFGS takes none"):
        jaxlap.optimise(car, track, ["final_drive"], method="lbfgs", learning_rate=0.1)
    # A tied parameter that leaves its range inside the box: cd = ratio * cl turns positive (a thrust) for cl > 0.
    with pytest.raises(ValueError, match=r"fixed ratio cd:cl: over the bounds of cl \[-1\.0, 0\.5\], cd runs over \["):
        jaxlap.optimise(car, track, ["cl"], bounds={"cl": (-1.0, 0.5)}, fixed_ratio={"cd": "cl"})
    # The settings of the `final_drive` fixture's run but the bounds (arguments of its compiled step): no new
    # compilation.
    with pytest.warns(UserWarning, match="the car's own final_drive lies outside the bounds"):
        jaxlap.optimise(car, track, ["final_drive"], bounds={"final_drive": (5.0, 5.5)}, starts=4, steps=STEPS)
    # No point of the box completes the lap (a final drive far too tall to leave the start): an error, not a
    # "converged" car that cannot lap.
    with pytest.raises(ValueError, match=r"no start found a car that completes the lap within the bounds \(final_dr"):
        with pytest.warns(UserWarning, match="outside the bounds"):
            jaxlap.optimise(car, track, ["final_drive"], bounds={"final_drive": (0.02, 0.06)}, starts=4, steps=STEPS)


def test_default_box_keeps_downforce_downforce():
    """CL's default box stops at 0 (downforce never turns into lift); a parameter whose sign is free (camber)
    keeps +-10 typical steps across zero."""
    low, high = _optimise.default_bounds("cl", -0.4)
    assert (float(low), float(high)) == pytest.approx((-1.4, 0.0))
    low, high = _optimise.default_bounds("cl", 0.3)  # a lifting car stays a lifting car
    assert (float(low), float(high)) == pytest.approx((0.0, 1.3))
    step = jaxlap.parameter_info("camber_front").typical_step
    low, high = _optimise.default_bounds("camber_front", -step)
    assert (float(low), float(high)) == pytest.approx((-11 * step, 9 * step))


def test_a_start_the_sigmoid_box_moves_is_named():
    box = {"final_drive": (np.asarray(1.0), np.asarray(4.0))}
    with pytest.warns(UserWarning, match=r"a start of final_drive lies within 2% of the box's width of a bound"):
        _optimise._warn_of_inset_starts({"final_drive": np.array([1.0, 2.5])}, box, "lbfgs", None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _optimise._warn_of_inset_starts({"final_drive": np.array([1.0])}, box, "adam", None)  # projected: stays
        _optimise._warn_of_inset_starts({"final_drive": np.array([2.5])}, box, "lbfgs", None)


def test_optimise_command_writes_workbook_plot_and_summary(tmp_path, capsys, final_drive):
    _, found = final_drive
    args = ["optimise", "--mesh-size", str(MESH), "--friction", "workbook", "--wrt", "final_drive"]
    args += ["--bound", "final_drive=2.5:4.5", "--bound-mode", "project"]  # Adam's default, given
    assert main([*args, "--steps", str(STEPS), "--starts", "4", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "lap time" in printed
    # The bundled car has tyre models: the workbook's tyre files are written beside it and listed.
    assert f"wrote {tmp_path / 'optimised_vehicle_tyre_front.tir'}" in printed
    assert ("converged within" in printed) == (not all(found.converged))
    summary = json.loads((tmp_path / "optimise_summary.json").read_text())
    assert summary["lap_time_s"] == pytest.approx(found.lap_time, rel=1e-12)
    assert summary["at_bound"] == {"final_drive": 0}  # the best final drive is inside the box
    assert summary["polish"] is None  # the exact model: nothing to polish
    # the lap options it was optimised with, which a workbook's default (tyre friction here) would not repeat
    assert (summary["friction"], summary["mesh_size_m"], summary["units"]) == ("workbook", MESH, {"final_drive": "-"})
    again = f"{tmp_path / 'optimised_vehicle.xlsx'} {examples.track} --friction workbook --mesh-size {MESH:g}"
    assert f"its lap time again: jaxlap lap {again}\n" in printed
    written = jaxlap.load_vehicle(tmp_path / "optimised_vehicle.xlsx")
    assert float(written.final_drive) == pytest.approx(float(found.params["final_drive"]), rel=1e-9)
    assert (tmp_path / "optimise_convergence.png").stat().st_size > 0
