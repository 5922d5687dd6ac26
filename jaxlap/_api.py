"""End-to-end API: load a car and a track, simulate a lap, get a compiled, differentiable lap time."""

import dataclasses
import warnings
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import solver
import tyre

from ._car import Car
from ._parameters import PARAMETER_NAMES
from ._params import parameter_violation, range_message
from ._result import LapResult, from_solution
from ._track import Track
from .io.logged_data import FILTER_DT
from .io.track import MESH_SIZE

SAVED_SUFFIXES = (".npz", ".json")


def _load_saved(path: Path, cls):
    """A saved object of class `cls` from a .npz/.json file, or a ValueError saying what the file holds instead."""
    from .io.saved import load

    obj = load(path)
    if not isinstance(obj, cls):
        raise ValueError(f"{path}: holds a {type(obj).__name__}, not a saved {cls.__name__}")
    return obj


def load_vehicle(path) -> Car:
    """Read a car from a vehicle workbook (.xlsx, OpenLAP layout) or a saved car (.npz or .json).

    Raises:
      ValueError: naming the file, sheet, row and parameter of any bad input.
    """
    path = Path(path)
    if path.suffix.lower() in SAVED_SUFFIXES:
        return _load_saved(path, Car)
    from .io.vehicle_workbook import load_vehicle as read_workbook

    return read_workbook(path)


def load_track(path, mesh_size: float = MESH_SIZE, log_mode: str | None = None, filter_dt: float = FILTER_DT) -> Track:
    """Read and mesh a track: OpenTRACK shape-data workbook (.xlsx), logged-data CSV (.csv) or saved (.npz/.json).

    Args:
      path: The file.
      mesh_size: Mesh spacing, m (0.5 m default; OpenLAP used 1 m). Ignored for saved tracks.
      log_mode: Curvature source of a logged CSV: "latacc" (r = ay / v^2, the default) or "yaw" (r = yaw / v);
        OpenLAP's spellings "speed & latacc" and "speed & yaw" work too. An error for other tracks.
      filter_dt: Moving-average window of a logged CSV, s.
    """
    path = Path(path)
    if path.suffix.lower() in SAVED_SUFFIXES:
        if log_mode is not None:
            raise ValueError(f"{path}: log_mode applies to logged-data CSV tracks, not to a saved track")
        return _load_saved(path, Track)
    from .io.track import load_track as read_track

    return read_track(path, mesh_size=mesh_size, log_mode=log_mode, filter_dt=filter_dt)


def _strip_tyre(model):
    """A tyre model without its labels (file name, parsed source), which are not numbers."""
    if isinstance(model, tyre.MagicFormula):
        return dataclasses.replace(model, name="", source=None)
    return model


def _numbers(car: Car) -> Car:
    """The car without names and sources, so that compiled functions do not retrace when only they differ."""
    return dataclasses.replace(
        car,
        name="",
        type="",
        source="",
        extra_rows=(),
        tyre_front=_strip_tyre(car.tyre_front),
        tyre_rear=_strip_tyre(car.tyre_rear),
    )


class Lap(eqx.Module):
    """The compiled lap's raw result: the solver's solution and the first out-of-range parameter.

    Attributes:
      solution: The `solver.LapSolution`; its status is `parameter_out_of_range` (and its lap time inf) when a
        parameter of the car is outside the table's range.
      bad_parameter: Index into `PARAMETER_NAMES` of that parameter, or -1.
    """

    solution: solver.LapSolution
    bad_parameter: jax.Array


def _lap(car: Car, mesh: solver.Track, n_sectors: int, openlap_compat: bool) -> Lap:
    """The lap of a (label-free) car: range checks from the parameter table, then the point-mass solver."""
    bad = parameter_violation(car)
    sol = solver.solve_lap(car.vehicle, mesh, n_sectors=n_sectors, openlap_compat=openlap_compat)
    out_of_range = bad >= 0
    status = solver.LapStatus.where(out_of_range, solver.LapStatus.parameter_out_of_range, sol.status)
    lap_time = jnp.where(out_of_range, jnp.inf, sol.lap_time)
    return Lap(sol._replace(status=status, lap_time=lap_time), bad)


_compiled_lap = eqx.filter_jit(_lap)


@eqx.filter_jit
def _compiled_lap_time(car: Car, mesh: solver.Track, openlap_compat: bool) -> jax.Array:
    """Only the lap time (XLA then drops the channels, which most of a full solution's cost is)."""
    return _lap(car, mesh, 1, openlap_compat).solution.lap_time


def solve(car: Car, track: Track, *, openlap_compat: bool = False) -> Lap:
    """The compiled lap (one compilation per array shape, drive type and mode; names do not retrace).

    Pure and traceable: works under `jax.jit`, `jax.vmap` and `jax.grad` with respect to the car's leaves.
    """
    return _compiled_lap(_numbers(car), track.mesh, _n_sectors(track), openlap_compat)


def _n_sectors(track: Track) -> int:
    """The track's number of sectors, or 1 for a traced track (whose sector numbers are not known here)."""
    try:
        return track.n_sectors
    except jax.errors.ConcretizationTypeError:
        return 1


def _failure_message(lap: Lap, car: Car, track: Track) -> str:
    """What went wrong, from the status code and its index (no recomputation)."""
    sol = lap.solution
    status = sol.status
    where = f"car {car.name!r} on track {track.name!r}"
    if status == solver.LapStatus.parameter_out_of_range:
        name = PARAMETER_NAMES[int(lap.bad_parameter)]
        return range_message(name, getattr(car, name))
    i = int(sol.failed_at)
    at = f"{float(track.distance[i]):.1f} m (mesh point {i})" if i >= 0 else "an unknown point"
    if status == solver.LapStatus.cannot_complete:
        return f"{where}: cannot complete the lap, its speed drops to zero at {at}; check power, grip and gearing"
    if status == solver.LapStatus.drag_not_converged:
        return f"{where}: the cornering envelope's drag compensation did not converge at {at}"
    return f"{where}: {solver.LapStatus[status]}"


def simulate(car: Car, track: Track, *, openlap_compat: bool = False) -> LapResult:
    """Simulate one lap of `car` on `track` and return every channel, the lap and sector times and the KPIs.

    Args:
      car: The car (`load_vehicle`, `with_params`).
      track: The meshed track (`load_track`).
      openlap_compat: Reproduce OpenLAP exactly, including its corner speeds that ignore power (quirk 10 of
        OpenLAP); default False, where a corner is never faster than the car can sustain against drag.

    Raises:
      ValueError: a parameter out of range, or a car that cannot complete the track (the message says where).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lap = solve(car, track, openlap_compat=openlap_compat)
        if lap.solution.status != solver.LapStatus.ok:
            raise ValueError(_failure_message(lap, car, track))
        top_speed = float(solver.rev_limited_top_speed(car.vehicle))
    settings = {
        "vehicle": car.name,
        "vehicle_source": car.source,
        "track": track.name,
        "track_source": track.info.source,
        "mesh_size_m": float(track.mesh_size),
        "n_points": track.n_points,
        "closed": track.closed,
        "openlap_compat": openlap_compat,
        "friction_model": "workbook friction coefficients (OpenLAP)",
        "solver": "jaxlap two-scan point-mass solver (OpenLAP model)",
    }
    result = from_solution(lap.solution, np.asarray(track.mesh.sector), top_speed, car.name, track.name, settings)
    return dataclasses.replace(result, warnings=tuple(str(w.message) for w in caught))


def lap_time(car: Car, track: Track, *, openlap_compat: bool = False):
    """Lap time (s), compiled and cached; a pure JAX function of the car (jit-, vmap- and grad-friendly).

    A car that cannot complete the lap, or has an out-of-range parameter, gets `inf` (so a batched sweep
    flags it instead of failing); `simulate` says why, `solve` gives the status code.
    """
    return _compiled_lap_time(_numbers(car), track.mesh, openlap_compat)
