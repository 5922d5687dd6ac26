"""Sweeps of the lap time over parameters of the car: grids or zipped lists, derived axes, CSV and NPZ output.

`LapContext` and `lap_times` are the one place where the sensitivity, sweep and optimisation tools evaluate a
lap: a pure function of a dict of parameter values (`theta`) and the car and track (`LapContext`).
"""

import csv
import dataclasses
import inspect
from collections.abc import Callable, Mapping
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

import sensitivity

from . import _api
from ._car import Car
from ._params import parameter_info, params, with_params
from ._track import Track

Setter = Callable[[Car, object], Car]


def _sign(x):
    """+1 or -1 (negative for 0: OpenLAP's downforce and drag are negative)."""
    return jnp.where(jnp.asarray(x) > 0, 1.0, -1.0)


def set_aero_efficiency(car: Car, efficiency) -> Car:
    """The car with |CL/CD| (scales included) = `efficiency`, changing CD at fixed CL; CD keeps its sign."""
    cd = _sign(car.cd) * jnp.abs(car.cl * car.cl_scale) / (efficiency * car.cd_scale)
    return with_params(car, cd=cd)


def aero_efficiency(car: Car) -> float:
    """|CL/CD| of the car (scales included), -."""
    return float(abs(car.cl * car.cl_scale / (car.cd * car.cd_scale)))


def set_cl_area(car: Car, cl_area) -> Car:
    """The car with |CL| x scale x frontal area = `cl_area` (m^2), changing CL; CL keeps its sign."""
    cl = _sign(car.cl) * cl_area / (car.frontal_area * car.cl_scale)
    return with_params(car, cl=cl)


def cl_area(car: Car) -> float:
    """|CL| x cl_scale x frontal area of the car, m^2."""
    return float(abs(car.cl * car.cl_scale) * car.frontal_area)


#: Sweep axes that are not parameters: name -> (setter, getter of today's value, unit).
DERIVED_AXES: dict[str, tuple[Setter, Callable[[Car], float], str]] = {
    "aero_efficiency": (set_aero_efficiency, aero_efficiency, "-"),
    "cl_area": (set_cl_area, cl_area, "m^2"),
}


class LapContext(eqx.Module):
    """What a lap needs besides the swept or differentiated values.

    Attributes:
      car: The car the values are applied to.
      track: The meshed track.
      n_sectors: Number of sectors reported (0: the lap time only).
      setters: (name, setter) for the entries of `theta` that are not parameters, applied in order after the
        parameters (static).
      options: Keyword options of `jaxlap.lap_time` (e.g. openlap_compat, friction) as (name, value) pairs
        (static).
    """

    car: Car
    track: Track
    n_sectors: int = eqx.field(static=True)
    setters: tuple[tuple[str, Setter], ...] = eqx.field(static=True, default=())
    options: tuple[tuple[str, object], ...] = eqx.field(static=True, default=())


def _lap_options(given: Mapping) -> tuple[tuple[str, object], ...]:
    """Every keyword option of `jaxlap.lap_time`, defaults filled in (so equal settings compile once)."""
    known = {n: p.default for n, p in inspect.signature(_api.lap_time).parameters.items() if p.kind is p.KEYWORD_ONLY}
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ValueError(f"unknown lap option(s) {unknown}; jaxlap.lap_time takes {sorted(known)}")
    return tuple(sorted({**known, **given}.items()))


def lap_context(car: Car, track: Track, *, sectors: bool, setters=(), **lap_options) -> LapContext:
    """The `LapContext` of a car on a track (sector times included when `sectors`); `lap_options` are keyword
    options of `jaxlap.lap_time`."""
    return LapContext(car, track, track.n_sectors if sectors else 0, tuple(setters), _lap_options(lap_options))


def apply(theta: Mapping, context: LapContext) -> Car:
    """The context's car with the parameters of `theta` set, then its derived or custom entries."""
    custom = dict(context.setters)
    car = with_params(context.car, **{k: v for k, v in theta.items() if k not in custom})
    for name, setter in context.setters:
        car = setter(car, theta[name])
    return car


def lap_times(theta: Mapping, context: LapContext):
    """The lap time, s (scalar), or with `n_sectors` the lap time followed by the sector times, shape (1 + n,).

    inf everywhere when the car cannot complete the lap or a value is out of range.
    """
    car, options = apply(theta, context), dict(context.options)
    if not context.n_sectors:
        return _api.lap_time(car, context.track, **options)
    # The public `solve` cannot count the sectors of a traced track, so the sector count comes from the context.
    solution = _api._lap(car, context.track.mesh, context.n_sectors, **options).solution
    finite = jnp.isfinite(solution.lap_time)
    return jnp.concatenate([solution.lap_time[None], jnp.where(finite, solution.sector_times, jnp.inf)])


def _axis(name: str, spec, car: Car) -> tuple[np.ndarray, Setter | None, float | None, str]:
    """(values, setter or None for a parameter, today's value or None, unit) of one sweep axis."""
    if isinstance(spec, tuple):
        if len(spec) not in (2, 3) or not callable(spec[1]):
            raise ValueError(f"sweep axis {name!r}: give values, or (values, setter(car, value) -> car[, getter])")
        baseline = float(spec[2](car)) if len(spec) == 3 else None
        return np.asarray(spec[0], float), spec[1], baseline, ""
    values = np.asarray(spec, float)
    if name in DERIVED_AXES:
        setter, getter, unit = DERIVED_AXES[name]
        return values, setter, getter(car), unit
    info = parameter_info(name)  # a ValueError naming the valid names for an unknown one
    value = np.asarray(params(car)[name], float)
    return values, None, (float(value) if value.ndim == 0 else None), info.unit


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """Lap times over a sweep.

    Attributes:
      axes: Axis name -> values (in the order given).
      units: Axis name -> unit.
      grid: True for every combination (arrays shaped like the grid, first axis first), False for zipped axes.
      lap_time: Lap time per case, s (inf where the car failed).
      ok: True where the lap completed.
      sector_times: Sector times per case (case shape + (n_sectors,)), s, or None.
      baseline_lap_time: Lap time of the unchanged car, s.
      baseline_sector_times: Its sector times, s, or None.
      baseline: Axis name -> the unchanged car's value (None where unknown or a vector).
    """

    axes: dict
    units: dict
    grid: bool
    lap_time: np.ndarray
    ok: np.ndarray
    sector_times: np.ndarray | None
    baseline_lap_time: float
    baseline_sector_times: np.ndarray | None
    baseline: dict

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the case arrays."""
        return self.lap_time.shape

    @property
    def percent_of_baseline(self) -> np.ndarray:
        """Lap time as a percentage of the baseline lap (100 = unchanged, < 100 = faster)."""
        return 100.0 * self.lap_time / self.baseline_lap_time

    def columns(self) -> dict[str, np.ndarray]:
        """One row per case: the axis values (a vector axis one column per element), lap time, percent, ok,
        sector times."""
        batch, _ = sensitivity.cases(self.axes, grid=self.grid)
        cols = {}
        for name, values in batch.items():
            unit = self.units[name]
            suffix = f" [{unit}]" if unit else ""
            if values.ndim == 1:
                cols[name + suffix] = values
            else:
                cols |= {f"{name}[{i}]{suffix}": values[:, i] for i in range(values.shape[1])}
        cols["lap_time [s]"] = self.lap_time.reshape(-1)
        cols["percent_of_baseline [%]"] = self.percent_of_baseline.reshape(-1)
        cols["ok"] = self.ok.reshape(-1).astype(int)
        if self.sector_times is not None:
            flat = self.sector_times.reshape(-1, self.sector_times.shape[-1])
            cols |= {f"sector_{i + 1} [s]": flat[:, i] for i in range(flat.shape[1])}
        return cols

    def write_csv(self, path) -> Path:
        """Write `columns()` as a CSV file with a header row."""
        path = Path(path)
        cols = self.columns()
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols)
            writer.writerows(zip(*(c.tolist() for c in cols.values())))
        return path

    def write_npz(self, path) -> Path:
        """Write the grid arrays (axes as `axis_<name>`, lap time, percent of baseline, ok, sector times)."""
        path = Path(path)
        arrays = {f"axis_{k}": v for k, v in self.axes.items()}
        arrays |= {"lap_time": self.lap_time, "percent_of_baseline": self.percent_of_baseline, "ok": self.ok}
        arrays |= {"baseline_lap_time": np.asarray(self.baseline_lap_time), "grid": np.asarray(self.grid)}
        if self.sector_times is not None:
            arrays["sector_times"] = self.sector_times
        np.savez(path, **arrays)
        return path


def sweep(
    car: Car,
    track: Track,
    axes: Mapping[str, object],
    *,
    grid: bool = True,
    sectors: bool = False,
    chunk_size: int = sensitivity.DEFAULT_CHUNK,
    progress: bool | None = None,
    devices=None,
    **lap_options,
) -> SweepResult:
    """Lap times of `car` on `track` over a sweep of parameters, in one vectorised, sharded, chunked computation.

    Args:
      car: The baseline car.
      track: The meshed track.
      axes: Name -> values. A name is a canonical parameter (SI units; a vector parameter takes an array of
        shape (n, k)), a derived axis (`aero_efficiency`: |CL/CD| by changing CD at fixed CL; `cl_area`:
        |CL| x area in m^2 by changing CL), or any name with `(values, setter)` or `(values, setter, getter)`
        where `setter(car, value) -> car` uses the public API (e.g. `jaxlap.with_params`) and `getter(car)`
        gives today's value for the baseline mark. Parameters are set first, then the others in order.
      grid: Every combination (True) or the values zipped (False, equal lengths).
      sectors: Also return the sector times.
      chunk_size: Cases per compiled call (bounds memory).
      progress: tqdm progress bar; default for sweeps of more than one chunk.
      devices: Devices to shard over; default all (`jax.devices()`: every process under `jax.distributed`;
        on a CPU set `XLA_FLAGS=--xla_force_host_platform_device_count=N` before importing JAX).
      lap_options: Keyword options of `jaxlap.lap_time` (`openlap_compat`, `friction`, `smoothing`).

    Returns:
      A `SweepResult`; a combination where the car fails is inf and flagged in `.ok`, never an error.
    """
    specs = {name: _axis(name, spec, car) for name, spec in axes.items()}
    values = {name: s[0] for name, s in specs.items()}
    setters = tuple((name, s[1]) for name, s in specs.items() if s[1] is not None)
    batch, shape = sensitivity.cases(values, grid=grid)
    context = lap_context(car, track, sectors=sectors, setters=setters, **lap_options)
    out = sensitivity.map_batch(lap_times, batch, context, chunk_size=chunk_size, progress=progress, devices=devices)
    times = np.asarray(out.values)
    baseline = _api.solve(car, track, **lap_options).solution
    lap = times[:, 0] if sectors else times
    return SweepResult(
        axes=values,
        units={name: s[3] for name, s in specs.items()},
        grid=grid,
        lap_time=lap.reshape(shape),
        ok=out.ok.reshape(shape),
        sector_times=times[:, 1:].reshape(*shape, -1) if sectors else None,
        baseline_lap_time=float(baseline.lap_time),
        baseline_sector_times=np.asarray(baseline.sector_times) if sectors else None,
        baseline={name: s[2] for name, s in specs.items()},
    )
