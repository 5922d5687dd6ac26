"""End-to-end API: load a car and a track, simulate a lap, get a differentiable lap time."""

from pathlib import Path

import equinox as eqx
import numpy as np

import solver

from ._car import Car
from ._result import LapResult, from_solution
from ._track import Track

SAVED_SUFFIXES = (".npz", ".json")


def _load_saved(path: Path, cls):
    """A saved object of class `cls` from a .npz/.json file, or a ValueError saying what the file holds instead."""
    from .io.saved import load

    obj = load(path)
    if not isinstance(obj, cls):
        raise ValueError(f"{path}: holds a {type(obj).__name__}, not a saved {cls.__name__}")
    return obj


def load_vehicle(path) -> Car:
    """Read a car from an OpenLAP vehicle workbook (.xlsx) or a saved car (.npz or .json).

    Raises:
      ValueError: naming the file, sheet, row and parameter of any bad input.
    """
    path = Path(path)
    if path.suffix.lower() in SAVED_SUFFIXES:
        return _load_saved(path, Car)
    from .io.vehicle_workbook import load_vehicle as read_workbook

    return read_workbook(path)


def load_track(path, mesh_size: float = 0.5, log_mode: str = "speed & latacc", filter_dt: float = 0.1) -> Track:
    """Read and mesh a track: OpenTRACK shape-data workbook (.xlsx), logged-data CSV (.csv) or saved (.npz/.json).

    Args:
      path: The file.
      mesh_size: Mesh spacing, m (0.5 m default; OpenLAP used 1 m). Ignored for saved tracks.
      log_mode: Curvature source of a logged CSV: "speed & latacc" (r = ay / v^2) or "speed & yaw" (r = yaw / v).
      filter_dt: Moving-average window of a logged CSV, s.
    """
    path = Path(path)
    if path.suffix.lower() in SAVED_SUFFIXES:
        return _load_saved(path, Track)
    from .io.track import load_track as read_track

    return read_track(path, mesh_size=mesh_size, log_mode=log_mode, filter_dt=filter_dt)


def _n_sectors(track: Track) -> int:
    return int(np.max(np.asarray(track.mesh.sector)))


@eqx.filter_jit
def _solve(vehicle: solver.Vehicle, mesh: solver.Track, n_sectors: int, throw: bool) -> solver.LapSolution:
    return solver.solve_lap(vehicle, mesh, n_sectors=n_sectors, throw=throw)


def _check_smoothing(smoothing: float) -> None:
    if smoothing != 0:
        raise ValueError(
            f"smoothing={smoothing!r}: only smoothing=0 (the exact hard minimum) is available in this version"
        )


def simulate(car: Car, track: Track, *, smoothing: float = 0.0) -> LapResult:
    """Simulate one lap of `car` on `track` and return every channel, the lap and sector times and the KPIs.

    Args:
      car: The car (`load_vehicle`, `with_params`).
      track: The meshed track (`load_track`).
      smoothing: 0 (the exact hard minimum of the speed passes, OpenLAP's answer).

    Raises:
      ValueError: a parameter out of range, or a car that cannot complete the track (the message says where
        its speed drops to zero).
    """
    _check_smoothing(smoothing)
    try:
        sol = _solve(car.vehicle, track.mesh, _n_sectors(track), True)
    except eqx.EquinoxRuntimeError as err:
        raise ValueError(str(err).splitlines()[0]) from None
    if not bool(sol.ok):
        v = np.asarray(sol.channels["speed"])
        start = 0 if track.closed else 1
        bad = start + int(np.argmax(~(np.isfinite(v[start:]) & (v[start:] > 0))))
        raise ValueError(
            f"car {car.name!r} cannot complete track {track.name!r}: its speed drops to zero at "
            f"{float(track.distance[bad]):.1f} m (mesh point {bad}); check power, grip and gearing"
        )
    top_speed = float(solver.rev_limited_top_speed(car.vehicle))
    settings = {
        "vehicle": car.name,
        "vehicle_source": car.source,
        "track": track.name,
        "track_source": track.info.source,
        "mesh_size_m": float(track.mesh_size),
        "n_points": track.n_points,
        "closed": track.closed,
        "smoothing": smoothing,
        "solver": "jaxlap two-scan point-mass solver (OpenLAP model)",
    }
    return from_solution(sol, np.asarray(track.mesh.sector), top_speed, car.name, track.name, settings)


def lap_time(car: Car, track: Track, *, smoothing: float = 0.0):
    """Lap time (s) as a pure JAX function of the car: jit-, vmap- and differentiation-friendly.

    A car that cannot complete the lap, or has an out-of-range parameter, gets `inf` (so a batched sweep
    flags it instead of failing); use `simulate` for a diagnostic message.
    """
    _check_smoothing(smoothing)
    return solver.solve_lap(car.vehicle, track.mesh).lap_time
