"""End-to-end API: load a car and a track, simulate a lap, get a compiled, differentiable lap time."""

import dataclasses
import warnings
from pathlib import Path
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import sensitivity
import solver
import tyre
import ymd

from . import _traced
from ._car import Car, expect_input
from ._parameters import PARAMETER_NAMES
from ._params import parameter_violation, range_message, with_params
from ._result import LapResult, from_solution
from ._track import Track
from ._ymd import steady_mu_state, steady_state_warnings
from .io._cells import input_file

SAVED_SUFFIXES = (".npz", ".json")
WORKBOOK_SUFFIXES = (".xlsx",)


def _load_saved(path: Path, cls):
    """A saved object of class `cls` from a .npz/.json file, or a ValueError saying what the file holds instead."""
    from .io.saved import load

    obj = load(path)
    if not isinstance(obj, cls):
        raise ValueError(f"{path}: holds a {type(obj).__name__}, not a saved {cls.__name__}")
    return _checked_saved_car(obj, path) if isinstance(obj, Car) else obj


def _checked_saved_car(car: Car, path: Path) -> Car:
    """A saved car (perhaps edited by hand) checked as a workbook is, each message naming the file: every
    parameter through `with_params` (range, shape, an increasing torque curve as long as its torques; the
    usual-span and gear-order warnings), its drive and speed grid through the solver's vehicle (on the host:
    nothing compiles)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with_params(car, **{name: np.asarray(getattr(car, name)) for name in PARAMETER_NAMES})
            car.vehicle  # the solver's checks of the drive and the speed grid
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None
    for note in caught:
        warnings.warn(f"{path}: {note.message}", stacklevel=4)
    return car


def load_vehicle(path) -> Car:
    """Read a car from a vehicle workbook (.xlsx, OpenLAP layout) or a saved car (.npz or .json).

    Args:
      path: The file (str or Path); a workbook's tyre files are found relative to it.

    Returns:
      The `jaxlap.Car` (SI units; its tyre models where the workbook names tyre files).

    Raises:
      ValueError: naming the file, sheet, row and parameter of any bad input.
    """
    path = input_file(path, "vehicle")
    suffix = path.suffix.lower()
    if suffix in SAVED_SUFFIXES:
        return _load_saved(path, Car)
    if suffix not in WORKBOOK_SUFFIXES:
        hint = {".tir": " (a tyre file: name it in the workbook's 'Front Tyre File' and 'Rear Tyre File' rows)"}
        hint[".csv"] = " (a logged-data track: give the vehicle first, then the track)"
        raise ValueError(
            f"{path}: unsupported vehicle file suffix {path.suffix!r}{hint.get(suffix, '')}; expected .xlsx (an "
            "OpenLAP vehicle workbook), .npz or .json (a saved car)"
        )
    from .io.vehicle_workbook import load_vehicle as read_workbook

    return read_workbook(path)


def load_track(
    path, mesh_size: float | None = None, log_mode: str | None = None, filter_dt: float | None = None
) -> Track:
    """Read and mesh a track: OpenTRACK shape-data workbook (.xlsx), logged-data CSV (.csv) or saved (.npz/.json).

    Args:
      path: The file.
      mesh_size: Mesh spacing, m (None: 0.5 m; OpenLAP used 1 m). An error for a saved track, which keeps the mesh
        it was saved with.
      log_mode: Curvature source of a logged CSV: "latacc" (r = ay / v^2, the default) or "yaw" (r = yaw / v);
        OpenLAP's spellings "speed & latacc" and "speed & yaw" work too. An error for other tracks.
      filter_dt: Moving-average window of a logged CSV, s (None: 0.1 s). An error for other tracks.

    Returns:
      The meshed `jaxlap.Track` (SI units: curvature in 1/m, left positive; banking and inclination in rad).

    Raises:
      ValueError: naming the file, sheet or line, row and parameter of any bad input, or an option that does not
        apply to the file.
    """
    path = input_file(path, "track")
    if path.suffix.lower() in SAVED_SUFFIXES:
        meshing = {"mesh_size": mesh_size, "log_mode": log_mode, "filter_dt": filter_dt}
        given = [f"{name} (--{name.replace('_', '-')})" for name, value in meshing.items() if value is not None]
        if given:
            raise ValueError(
                f"{path}: a saved track keeps the mesh it was saved with; {' and '.join(given)} applies only when a "
                "workbook or CSV track is read and meshed"
            )
        return _load_saved(path, Track)
    from .io.track import load_track as read_track

    return read_track(path, mesh_size=mesh_size, log_mode=log_mode, filter_dt=filter_dt)


def _checked_lap_options(function: str, car, track, openlap_compat, friction, smoothing) -> float:
    """The checks of a lap's inputs before tracing (`check_car_and_track`, the flag, the friction mode), and the
    checked `smoothing` (m/s)."""
    check_car_and_track(function, car, track)
    if not isinstance(openlap_compat, (bool, np.bool_)):
        raise TypeError(f"openlap_compat must be True or False, got {openlap_compat!r}")
    friction_model(car, friction)
    return solver.check_smoothing(smoothing)


def check_car_and_track(function: str, car, track) -> None:
    """A `TypeError` naming `function` unless `car` is a `Car` and `track` a `Track` (in that order)."""
    if isinstance(car, Track) and isinstance(track, Car):
        raise TypeError(f"{function}: the car and the track are swapped: the car comes first, then the track")
    expect_input(function, "car", car, Car, "jaxlap.load_vehicle")
    expect_input(function, "track", track, Track, "jaxlap.load_track")


def _numbers(car: Car) -> Car:
    """The car without names and sources, so that compiled functions do not retrace when only they differ."""
    return dataclasses.replace(
        car,
        name="",
        type="",
        source="",
        extra_rows=(),
        tyre_front=tyre.without_labels(car.tyre_front),
        tyre_rear=tyre.without_labels(car.tyre_rear),
    )


class Lap(eqx.Module):
    """The compiled lap's raw result: the solver's solution and the first out-of-range parameter.

    Attributes:
      solution: The `solver.LapSolution`; its status is `parameter_out_of_range` (and its lap time inf) when a
        parameter of the car is outside the table's range.
      bad_parameter: Index into `PARAMETER_NAMES` of that parameter, or -1.
      mu_x, mu_y: The friction coefficients the lap used at the rated load (the steady-state ones with
        friction "tyre"), before grip factors, -.
      steady: The four-wheel model's steady state behind mu_y with friction "tyre" (`ymd.SteadyMu`), else None.
    """

    solution: solver.LapSolution
    bad_parameter: jax.Array
    mu_x: jax.Array
    mu_y: jax.Array
    steady: ymd.SteadyMu | None


Friction = Literal["auto", "workbook", "tyre"]
FRICTION_MODELS = {
    "workbook": "workbook friction coefficients (OpenLAP)",
    "tyre": "steady-state mu of the four-wheel model with the car's tyre models",
}


def friction_model(car: Car, friction: Friction = "auto") -> str:
    """The friction model a lap of `car` uses: "tyre" (the steady-state mu of the four-wheel model) for a car
    with tyre models, "workbook" (OpenLAP's friction rows) otherwise or when asked.

    Raises:
      ValueError: an unknown mode, or "tyre" for a car without tyre models.
    """
    if friction not in ("auto", *FRICTION_MODELS):
        raise ValueError(f"friction must be 'auto', 'workbook' or 'tyre', got {friction!r}")
    if friction == "tyre" and not car.has_tyre_models:
        raise ValueError(f"friction='tyre': car {car.name!r} has no tyre models (workbook rows 'Front/Rear Tyre File')")
    if friction == "auto":
        return "tyre" if car.has_tyre_models else "workbook"
    return friction


def _longitudinal_ratio(car: Car) -> jax.Array:
    """|mu_x / mu_y| of the tyre models at each axle's static corner load (mean of the axles), -: a Magic Formula
    file may sign its peak factors D (and B) negative for the same forces.

    So the tyre-based lap brakes and accelerates with the tyre data's own longitudinal friction; 1 for a
    coefficient grid without longitudinal data.
    """
    ratios = []
    axles = (
        (car.tyre_front, car.front_mass_fraction, car.tyre_pressure_front),
        (car.tyre_rear, 1 - car.front_mass_fraction, car.tyre_pressure_rear),
    )
    for model, share, pressure in axles:
        fz = car.mass * solver.G * share / 2
        if isinstance(model, tyre.MagicFormula):
            out = tyre.forces(model, fz, 0.0, 0.0, 0.0, pressure)
            ratios.append(jnp.abs(out.mux / out.muy))
        elif model.has_longitudinal:
            values = tyre.interpolate(model, 0.0, fz, pressure)
            ratios.append(jnp.abs(values["mux"] / values["muy"]))
        else:
            ratios.append(jnp.ones_like(fz))
    return (ratios[0] + ratios[1]) / 2


def point_mass(car: Car, friction: str) -> tuple[solver.Vehicle, ymd.SteadyMu | None]:
    """The lap solver's input and, with friction "tyre", the steady state behind it: mu_y is then the steady-state
    mu of the four-wheel model (load transfer included, so no load sensitivity) and mu_x that times the tyres'
    own mu_x / mu_y (pure jnp)."""
    if friction == "workbook":
        return car.vehicle, None
    steady = steady_mu_state(car)
    return with_friction(car.vehicle, steady.mu * _longitudinal_ratio(car), steady.mu), steady


def _tyre_friction(car: Car) -> tuple[jax.Array, jax.Array]:
    """mu_x and mu_y (-) of a tyre-based lap of `car` (`point_mass`)."""
    vehicle = point_mass(car, "tyre")[0]
    return vehicle.mu_x, vehicle.mu_y


_compiled_tyre_friction = sensitivity.OnePointJit(_tyre_friction)


def friction_vehicle(car: Car, friction: Friction = "workbook") -> tuple[solver.Vehicle, str]:
    """The solver's vehicle with the friction of `friction`, and its model (`friction_model`): the workbook's rows,
    or the tyre models' steady-state mu as a lap uses it (one compiled call, from a saved trace in the CLI), for
    the straight-line test and the figures; a ValueError, as the lap's, where that mu is 0."""
    model = friction_model(car, friction)
    if model == "workbook":
        return car.vehicle, model
    mu = _traced.call(
        "tyre_friction",
        _tyre_friction,
        (_numbers(car),),
        (),
        _compiled_tyre_friction,
        sensitivity.one_point_compiler_options(),
    )
    if not float(mu[1]) > 0:
        raise ValueError(f"car {car.name!r}: {_no_steady_mu(car)}")
    return with_friction(car.vehicle, *mu), model


def with_friction(vehicle: solver.Vehicle, mu_x, mu_y) -> solver.Vehicle:
    """The solver's vehicle with load-independent friction coefficients `mu_x`, `mu_y` (-): a tyre-based lap's."""
    zero = jnp.zeros_like(mu_y)
    return eqx.tree_at(
        lambda v: (v.mu_x, v.mu_y, v.mu_x_sensitivity, v.mu_y_sensitivity), vehicle, (mu_x, mu_y, zero, zero)
    )


def lap_vehicle(car: Car, result: LapResult) -> solver.Vehicle:
    """The solver's vehicle of a simulated lap: the car's, with the friction the lap used (`result.settings`)."""
    if result.settings["friction_model"] != FRICTION_MODELS["tyre"]:
        return car.vehicle
    return with_friction(car.vehicle, jnp.asarray(result.settings["mu_x"]), jnp.asarray(result.settings["mu_y"]))


def _shortest(x) -> float:
    """A scalar as the shortest Python float that reads back to its value in its own dtype: float32's 1.6 is 1.6,
    not 1.600000023841858 (exact for float64)."""
    return float(np.format_float_positional(np.asarray(x)[()], unique=True))


def _lap(
    car: Car,
    mesh: solver.Mesh,
    n_sectors: int,
    openlap_compat: bool,
    friction: Friction = "auto",
    smoothing: float = 0.0,
    channels: bool = True,
) -> Lap:
    """The lap of a (label-free) car: range checks from the parameter table, then the point-mass solver."""
    bad = parameter_violation(car)
    vehicle, steady = point_mass(car, friction_model(car, friction))
    sol = solver.solve_lap(
        vehicle, mesh, n_sectors=n_sectors, openlap_compat=openlap_compat, smoothing=smoothing, channels=channels
    )
    out_of_range = bad >= 0
    status = solver.LapStatus.where(out_of_range, solver.LapStatus.parameter_out_of_range, sol.status)
    lap_time = jnp.where(out_of_range, jnp.inf, sol.lap_time)
    return Lap(sol._replace(status=status, lap_time=lap_time), bad, vehicle.mu_x, vehicle.mu_y, steady)


_compiled_lap = sensitivity.OnePointJit(_lap)


def _lap_time(car: Car, mesh: solver.Mesh, openlap_compat: bool, friction: Friction, smoothing: float) -> jax.Array:
    """Only the lap time (no channels: cheaper to trace and differentiate)."""
    return _lap(car, mesh, 1, openlap_compat, friction, smoothing, channels=False).solution.lap_time


_compiled_lap_time = sensitivity.OnePointGradient(_lap_time, 2, name="jaxlap.lap_time")


def solve(
    car: Car,
    track: Track,
    *,
    openlap_compat: bool = False,
    friction: Friction = "auto",
    smoothing: float = 0.0,
    channels: bool = True,
) -> Lap:
    """The compiled lap (one compilation per array shape, drive type and mode; names do not retrace).

    Pure and traceable: works under `jax.jit`, `jax.vmap` and `jax.grad` with respect to the car's leaves.
    `openlap_compat`, `friction` and `smoothing` as in `simulate`; `channels=False` leaves the solution's channels
    empty (the lap and sector times trace, differentiate and compile faster).

    Returns:
      A `jaxlap.Lap`: `solution` (the solver's `LapSolution`: status, lap and sector times in s, the
      channels), `bad_parameter` (index into `PARAMETER_NAMES` of a parameter out of its range, else -1), `mu_x`
      and `mu_y` (the friction the lap used) and `steady` (the steady state behind a tyre-based mu_y, else None).
      Nothing raises inside a trace: a failed lap has a status other than `LapStatus.ok` and an infinite lap time.
    """
    smoothing = _checked_lap_options("jaxlap.solve", car, track, openlap_compat, friction, smoothing)
    options = (track.n_sectors, openlap_compat, friction, smoothing, channels)
    return _saved_or_compiled("lap", _lap, _compiled_lap, car, track, options)


def _saved_or_compiled(name: str, fn, compiled, car: Car, track: Track, options: tuple):
    """`fn(car, mesh, *options)` of the label-free car: from a saved trace in the CLI, else `compiled`."""
    args = (_numbers(car), track.mesh)
    return _traced.call(
        name,
        lambda c, m: fn(c, m, *options),
        args,
        options,
        lambda c, m: compiled(c, m, *options),
        sensitivity.one_point_compiler_options(),
    )


def _no_steady_mu(car: Car) -> str:
    """Why a tyre-based lap (or straight-line test) of `car` has no grip: its steady-state mu is 0."""
    tyres = " and ".join(sorted({repr(t.name) for t in (car.tyre_front, car.tyre_rear)}))
    return (
        f"the four-wheel model with the tyre model(s) {tyres} found no steady-state friction coefficient (no speed "
        "reached a zero-yaw-moment state with grip); check the tyre data (signs, scalings such as LMUY) and the "
        "chassis (track widths, mass, CG height, roll centres) with `jaxlap ymd`"
    )


def failure_message(lap: Lap, car: Car, track: Track) -> str:
    """What went wrong, from the status code and its index (no recomputation)."""
    sol = lap.solution
    status = sol.status
    where = f"car {car.name!r} on track {track.name!r}"
    if status == solver.LapStatus.parameter_out_of_range:
        name = PARAMETER_NAMES[int(lap.bad_parameter)]
        return range_message(name, getattr(car, name))
    i = int(sol.failed_at)
    at = f"{float(track.distance[i]):.1f} m (mesh point {i})" if i >= 0 else "an unknown point"
    if car.tyre_front is not None and not float(lap.mu_y) > 0:  # the workbook's mu is range-checked, > 0
        return f"{where}: {_no_steady_mu(car)}"
    if status == solver.LapStatus.cannot_complete:
        return f"{where}: cannot complete the lap, its speed drops to zero at {at}; check power, grip and gearing"
    if status == solver.LapStatus.drag_not_converged:
        return f"{where}: the cornering envelope's drag compensation did not converge at {at}"
    return f"{where}: {solver.LapStatus[status]}"


def logged_settings(info) -> dict:
    """A logged-data track's curvature source and smoothing window as settings ({} for shape data): they move
    the lap, so a saved result names them."""
    if info.mode != "logged data":
        return {}
    return {"log_mode": info.log_mode, "filter_dt_s": info.filter_dt}


def simulate(
    car: Car, track: Track, *, openlap_compat: bool = False, friction: Friction = "auto", smoothing: float = 0.0
) -> LapResult:
    """Simulate one lap of `car` on `track` and return every channel, the lap and sector times and the KPIs.

    Args:
      car: The car (`load_vehicle`, `with_params`).
      track: The meshed track (`load_track`).
      openlap_compat: Reproduce OpenLAP exactly, including its corner speeds that ignore power (quirk 10 of
        OpenLAP); default False, where a corner is never faster than the car can sustain against drag.
      friction: "auto" (default): the tyre-based friction for a car with tyre models, else the workbook's;
        "workbook": OpenLAP's friction rows (mu, load rating and sensitivity); "tyre": the steady-state mu of
        the four-wheel model with the car's tyre models (`jaxlap.steady_mu`) as mu_y, and that times the tyres'
        mu_x / mu_y as mu_x. OpenLAP's `grip_factor` and the track's grip factors multiply either.
      smoothing: Road-speed width, m/s (default 0, the exact model), over which the powertrain's corners are
        rounded for gradient-based optimisation: each torque-curve point in each gear, each gear's rev limiter
        where the car shifts (a taper over the last `smoothing` m/s), the gear choice (a smooth maximum of the
        two best gears' forces, blended where they differ by less than smoothing x peak tractive force / top
        speed, N) and the tractive table's own linear pieces. 1.0 blends each of them over about 1 m/s
        (3.6 km/h) of road speed; the lap time converges to the exact one as smoothing -> 0. The top speed
        (the top gear's rev limit) stays a hard cap.

    Raises:
      ValueError: a parameter out of range, or a car that cannot complete the track (the message says where).
    """
    check_car_and_track("jaxlap.simulate", car, track)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lap = solve(car, track, openlap_compat=openlap_compat, friction=friction, smoothing=smoothing)
        if lap.solution.status != solver.LapStatus.ok:
            raise ValueError(failure_message(lap, car, track))
    settings = {
        "vehicle": car.name,
        "vehicle_source": car.source,
        "track": track.name,
        "track_source": track.info.source,
        "mesh_size_m": float(track.mesh_size),
        **logged_settings(track.info),
        "n_points": track.n_points,
        "closed": track.closed,
        "openlap_compat": openlap_compat,
        "smoothing_mps": float(smoothing),
        "friction_model": FRICTION_MODELS[friction_model(car, friction)],
        "mu_x": _shortest(lap.mu_x),
        "mu_y": _shortest(lap.mu_y),
        "solver": "jaxlap two-scan point-mass solver (OpenLAP model)",
    }
    top_speed = float(lap.solution.top_speed)  # from the compiled lap: computed eagerly, each operation would compile
    sector, n_gears = np.asarray(track.mesh.sector), int(np.size(car.gear_ratios))
    result = from_solution(lap.solution, sector, top_speed, car.name, track.name, settings, n_gears)
    notes = [str(w.message) for w in caught]
    if lap.steady is not None:
        notes += steady_state_warnings(car, lap.steady)
    ch = result.channels
    binding = (ch["power_limited_corner"] == 1) & (ch["speed"] >= ch["speed_envelope"] * (1 - 1e-12))
    capped = int(np.count_nonzero(binding))
    if capped:
        notes.append(
            f"the lap reaches the power limit of the corner speed (the highest speed the car can reach) at "
            f"{capped} mesh points, where OpenLAP would corner faster (its quirk 10; openlap_compat=True keeps it)"
        )
    result.settings["power_limited_corner_points"] = capped
    return dataclasses.replace(result, warnings=tuple(notes))


def lap_time(
    car: Car, track: Track, *, openlap_compat: bool = False, friction: Friction = "auto", smoothing: float = 0.0
):
    """Lap time (s), compiled and cached; a pure JAX function of the car (jit-, vmap- and grad-friendly).

    A car that cannot complete the lap, or has an out-of-range parameter, gets `inf` (so a batched sweep
    flags it instead of failing); `simulate` says why, `solve` gives the status code. `openlap_compat`,
    `friction` and `smoothing` (m/s, a static number) as in `simulate`. Its derivative in either mode is one
    compiled reverse-mode gradient with respect to the leaves differentiated (`sensitivity.OnePointGradient`).
    """
    smoothing = _checked_lap_options("jaxlap.lap_time", car, track, openlap_compat, friction, smoothing)
    return _saved_or_compiled(
        "lap_time", _lap_time, _compiled_lap_time, car, track, (openlap_compat, friction, smoothing)
    )
