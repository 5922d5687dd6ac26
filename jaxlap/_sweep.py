"""Sweeps of the lap time and of yaw moment diagram outputs over parameters of the car: grids or zipped lists,
derived axes, CSV and NPZ output.

`LapContext` and `lap_times` are the one place where the sensitivity, sweep and optimisation tools evaluate a
lap: a pure function of a dict of parameter values (`theta`) and the car and track (`LapContext`).
`sweep_outputs` adds the four-wheel model's numbers to it, all in one function of `theta`.
"""

import csv
import dataclasses
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

import sensitivity
import solver

from . import _api, _traced, _ymd
from ._car import Car, expect_input
from ._options import filled_options
from ._params import (
    check_disjoint,
    param_value,
    parameter_info,
    parameter_violation,
    unusual_value_note,
    with_params,
)  # fmt: skip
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


@dataclasses.dataclass(frozen=True)
class _NamedSetter:
    """A built-in axis's setter that prints as its `module.qualname`: the CLI's saved traces key on what the
    inputs print (`jaxlap/_traced.py`), and a plain function prints its address, different in every process."""

    setter: Setter

    def __call__(self, car: Car, value) -> Car:
        return self.setter(car, value)

    def __repr__(self) -> str:
        return sensitivity.qualified_name(self.setter)


TORQUE_CURVE = ("engine_speed", "engine_torque")  # vector parameters of one length: a case changes one of them

#: Sweep axes that are not parameters: name -> (setter, getter of today's value, unit), applied in this order
#: after the parameters (cl_area first: aero_efficiency sets CD from the CL it leaves).
DERIVED_AXES: dict[str, tuple[Setter, Callable[[Car], float], str]] = {
    "cl_area": (_NamedSetter(set_cl_area), cl_area, "m^2"),
    "aero_efficiency": (_NamedSetter(set_aero_efficiency), aero_efficiency, "-"),
}
#: The parameters a derived axis overrides: an axis of them beside it would have no effect.
OVERRIDDEN = {"cl_area": ("cl", "cl_scale"), "aero_efficiency": ("cd", "cd_scale")}


class LapContext(eqx.Module):
    """What a lap needs besides the swept or differentiated values.

    Attributes:
      car: The car the values are applied to.
      track: The meshed track.
      sectors: Also report the sector times (static).
      setters: (name, setter) for the entries of `theta` that are not parameters, applied in order after the
        parameters (static).
      options: Keyword options of `jaxlap.lap_time` (e.g. openlap_compat, friction) as (name, value) pairs
        (static).
    """

    car: Car
    track: Track
    sectors: bool = eqx.field(static=True)
    setters: tuple[tuple[str, Setter], ...] = eqx.field(static=True, default=())
    options: tuple[tuple[str, object], ...] = eqx.field(static=True, default=())


def _lap_options(given: Mapping) -> tuple[tuple[str, object], ...]:
    """Every keyword option of `jaxlap.lap_time`, defaults filled in (so equal settings compile once)."""
    return tuple(filled_options(_api.lap_time, given, skip=2).items())


def lap_context(car: Car, track: Track, *, sectors: bool, setters=(), **lap_options) -> LapContext:
    """The `LapContext` of a car on a track (sector times included when `sectors`); `lap_options` are keyword
    options of `jaxlap.lap_time`."""
    return LapContext(car, track, sectors, tuple(setters), _lap_options(lap_options))


def lap_effects(car: Car, friction: str = "auto") -> tuple[str, ...]:
    """The parameter effects (`jaxlap._parameters.Effect`) that change the lap of `car` with `friction`: the
    four-wheel ones ("tyre model") where the lap's friction is the tyre models' steady-state mu, the workbook's
    friction rows ("workbook friction") where it is not."""
    return ("lap", "tyre model") if _api.friction_model(car, friction) == "tyre" else ("lap", "workbook friction")


#: Why a parameter of each effect (`jaxlap._parameters.Effect`) cannot change a lap (`warn_without_effect`).
_NO_EFFECT_BECAUSE = {
    "none": "not in the lap model (reports only)",
    "tyre model": "only through the tyre models' steady-state mu, which this lap does not use (a car without tyre "
    "models, or friction 'workbook')",
    "workbook friction": "OpenLAP's friction rows, which this lap replaces by the tyre models' steady-state mu "
    "(friction 'workbook' uses them)",
}


def warn_without_effect(context: LapContext, names: Sequence[str]) -> None:
    """A warning naming the parameters of `names` that cannot change the context's lap: their derivatives are
    exactly 0 and a sweep or an optimisation over them is flat, which says nothing about the real car."""
    effects = lap_effects(context.car, dict(context.options)["friction"])
    idle = {effect: [n for n in names if parameter_info(n).effect == effect] for effect in _NO_EFFECT_BECAUSE}
    why = "; ".join(f"{', '.join(n)}: {_NO_EFFECT_BECAUSE[e]}" for e, n in idle.items() if n and e not in effects)
    if why:
        warnings.warn(f"these parameters cannot change this lap time, so their effect shows as 0: {why}", stacklevel=3)


def apply(theta: Mapping, context: LapContext) -> Car:
    """The context's car with the parameters of `theta` set, then its derived or custom entries."""
    custom = dict(context.setters)
    car = with_params(context.car, **{k: v for k, v in theta.items() if k not in custom})
    for name, setter in context.setters:
        car = setter(car, theta[name])
    return car


def lap_times(theta: Mapping, context: LapContext):
    """The lap time, s (scalar), or with `sectors` the lap time followed by the sector times, shape (1 + n,).

    inf everywhere when the car cannot complete the lap or a value is out of range.
    """
    return _lap_times(apply(theta, context), context)


def _lap_times(car: Car, context: LapContext):
    """`lap_times` of a car with the values already applied."""
    options = dict(context.options)
    if not context.sectors:
        return _api.lap_time(car, context.track, **options)
    solution = _api.solve(car, context.track, channels=False, **options).solution
    finite = jnp.isfinite(solution.lap_time)
    return jnp.concatenate([solution.lap_time[None], jnp.where(finite, solution.sector_times, jnp.inf)])


#: What a sweep can evaluate per case: name -> unit. lap_time: the lap (s); max_lat_acc: the largest converged Ay
#: of the yaw moment diagram (m/s^2); trim_dN_dbeta: the yaw stability derivative dN/dbeta at zero steer and
#: body slip (N*m/rad, > 0 stable); steady_mu: the speed-weighted steady-state friction coefficient (-).
OUTPUTS = {"lap_time": "s", "max_lat_acc": "m/s^2", "trim_dN_dbeta": "N*m/rad", "steady_mu": "-"}
DIAGRAM_OUTPUTS = ("max_lat_acc", "trim_dN_dbeta")


class SweepContext(eqx.Module):
    """What `sweep_outputs` needs besides the swept values.

    Attributes:
      lap: The car and the setters (with "lap_time" also the track, the sectors flag and the lap options).
      outputs: Names from `OUTPUTS`, in the order asked (static).
      ymd_speed: Speed of the yaw moment diagram, m/s (static).
      ymd_options: Every option of `jaxlap.yaw_moment_diagram` after the speed, as (name, value) pairs (static).
      steady_mu_options: Every option of `jaxlap.steady_mu`, likewise (static).
    """

    lap: LapContext
    outputs: tuple[str, ...] = eqx.field(static=True)
    ymd_speed: float = eqx.field(static=True)
    ymd_options: tuple[tuple[str, object], ...] = eqx.field(static=True)
    steady_mu_options: tuple[tuple[str, object], ...] = eqx.field(static=True)


def _static(options: dict) -> tuple[tuple[str, object], ...]:
    """Options as hashable (name, value) pairs: vectors (speeds, angles in deg) become tuples of floats."""

    def hashable(value):
        if value is None or isinstance(value, (str, tuple)):  # ymd.Options is a tuple
            return value
        if np.ndim(value) == 0:
            return np.asarray(value).item()
        return tuple(float(v) for v in np.ravel(value))

    return tuple((name, hashable(value)) for name, value in options.items())


def _ymd_values(car: Car, context: SweepContext) -> dict:
    """The requested four-wheel-model outputs of a car (NaN where a fixed point failed or a parameter is out of
    its range); traceable in the car's leaves."""
    out = {}
    if any(name in context.outputs for name in DIAGRAM_OUTPUTS):
        values = _ymd.diagram_outputs(car, context.ymd_speed, **dict(context.ymd_options))
        out |= {name: values[name] for name in DIAGRAM_OUTPUTS if name in context.outputs}
    if "steady_mu" in context.outputs:
        out["steady_mu"] = _ymd.steady_mu_output(car, **dict(context.steady_mu_options))
    if not out:
        return out
    bad = parameter_violation(car) >= 0
    return {name: jnp.where(bad, jnp.nan, value) for name, value in out.items()}


def sweep_outputs(theta: Mapping, context: SweepContext) -> dict:
    """Every output of `context.outputs` for one case, name -> value in the unit of `OUTPUTS` ("lap_time" with
    the sector times after it with `context.lap.sectors`, see `lap_times`); inf (lap) or NaN (the others)
    where the case failed."""
    car = apply(theta, context.lap)
    out = {"lap_time": _lap_times(car, context.lap)} if "lap_time" in context.outputs else {}
    return out | _ymd_values(car, context)


def sweep_context(
    car: Car,
    track: Track | None,
    outputs=("lap_time",),
    *,
    sectors: bool = False,
    setters=(),
    ymd_speed: float = _ymd.DIAGRAM_SPEED,
    ymd_options: Mapping | None = None,
    steady_mu_options: Mapping | None = None,
    **lap_options,
) -> SweepContext:
    """The checked `SweepContext` of `sweep` (arguments as there; the track is dropped without "lap_time").

    Raises:
      ValueError: unknown or no outputs, a missing track, sectors without the lap time, YMD outputs of a car
        without tyre models, unknown options.
    """
    outputs = tuple(dict.fromkeys([outputs] if isinstance(outputs, str) else outputs))
    unknown = [name for name in outputs if name not in OUTPUTS]
    if unknown or not outputs:
        raise ValueError(f"unknown sweep output(s) {unknown} (at least one is needed); choose from {list(OUTPUTS)}")
    with_lap = "lap_time" in outputs
    if with_lap and track is None:
        raise ValueError("the sweep output 'lap_time' needs a track")
    if sectors and not with_lap:
        raise ValueError("sectors=True (--sectors) needs the output 'lap_time' (--output lap_time)")
    ymd_outputs = [name for name in outputs if name != "lap_time"]
    if ymd_outputs and not car.has_tyre_models:
        raise ValueError(
            f"sweep outputs {ymd_outputs} need the four-wheel model, but car {car.name!r} has no tyre models "
            "(workbook rows 'Front Tyre File' and 'Rear Tyre File')"
        )
    lap = (
        lap_context(car, track, sectors=sectors, setters=setters, **lap_options)
        if with_lap
        else LapContext(car, None, False, tuple(setters), _lap_options(lap_options))
    )
    return SweepContext(
        lap,
        outputs,
        float(ymd_speed),
        _static(filled_options(_ymd.yaw_moment_diagram, ymd_options or {}, skip=2)),
        _static(filled_options(_ymd.steady_mu, steady_mu_options or {}, skip=1)),
    )


def _warn_out_of_range(axes: Mapping[str, np.ndarray]) -> None:
    """A warning for each parameter axis with values outside the parameter's allowed range (their cases fail)."""
    for name, values in axes.items():
        info = parameter_info(name)
        inside = info.range.contains(values).reshape(len(values), -1).all(axis=1)
        if not inside.all():
            shown = ", ".join(f"{v:g}" for v in np.asarray(values)[~inside].reshape(-1)[:5])
            warnings.warn(
                f"sweep axis {name!r}: {int((~inside).sum())} of {len(values)} values ({shown}"
                f"{', ...' if (~inside).sum() > 5 else ''}) outside its range, {info.expected()}: those cases fail",
                stacklevel=3,
            )


def _axis(name: str, spec, car: Car) -> tuple[np.ndarray, Setter | None, float | None, str]:
    """(values, setter or None for a parameter, today's value or None, unit) of one sweep axis."""
    if isinstance(spec, tuple):
        if len(spec) not in (2, 3) or not callable(spec[1]):
            raise ValueError(f"sweep axis {name!r}: give values, or (values, setter(car, value) -> car[, getter])")
        baseline = float(spec[2](car)) if len(spec) == 3 else None
        return _numbers(name, spec[0]), spec[1], baseline, ""
    if callable(spec):
        raise ValueError(
            f"sweep axis {name!r}: a function axis is (values, setter(car, value) -> car[, getter]), not a bare "
            "function"
        )
    values = _numbers(name, spec)
    if name in DERIVED_AXES:
        setter, getter, unit = DERIVED_AXES[name]
        if name == "cl_area" and np.any(values < 0):
            raise ValueError(
                f"sweep axis 'cl_area': |CL| x cl_scale x frontal area, m^2, is >= 0 (CL keeps its sign: downforce "
                f"stays downforce), got {values[values < 0][0]:g}"
            )
        if name == "aero_efficiency" and not np.all(values > 0):
            raise ValueError(f"sweep axis 'aero_efficiency': |CL/CD| is > 0, got {values[~(values > 0)][0]:g}")
        if values.ndim != 1:
            raise ValueError(f"sweep axis {name!r}: one number per case, got values of shape {values.shape}")
        return values, setter, getter(car), unit
    info = parameter_info(name)  # a ValueError naming the valid names for an unknown one
    value = np.asarray(param_value(car, name), float)
    if value.ndim == 0:
        if values.ndim != 1:
            raise ValueError(
                f"sweep axis {name!r}: a scalar parameter takes one number per case, got values of shape {values.shape}"
            )
        return values, None, float(value), info.unit
    if values.ndim != 2:
        raise ValueError(
            f"sweep axis {name!r}: a vector parameter ({value.size} value{'s' * (value.size > 1)} on this car) "
            f"takes a vector per case, values of shape (cases, n), got shape {values.shape}; or sweep a scalar such "
            "as final_drive"
        )
    if name in TORQUE_CURVE and values.shape[1] != value.size:
        raise ValueError(
            f"sweep axis {name!r}: the car's torque curve has {value.size} points (engine_speed and engine_torque "
            f"have one value each per point), got {values.shape[1]} per case"
        )
    return values, None, None, info.unit


def _numbers(name: str, values) -> np.ndarray:
    """An axis's values as a float array, or a ValueError naming the axis."""
    try:
        return np.asarray(values, float)
    except (TypeError, ValueError):
        raise ValueError(f"sweep axis {name!r}: values must be numbers, got {values!r}") from None


def _check_axes(specs: Mapping, car: Car) -> None:
    """ValueError for axes that contradict each other (a parameter beside the derived axis that overrides it), or
    an aero efficiency swept on a car without downforce (CD = |CL| / efficiency would be 0 throughout)."""
    check_disjoint([name for name, spec in specs.items() if spec[1] is None], "sweep axes")  # parameter axes
    for derived, overridden in OVERRIDDEN.items():
        clash = [name for name in overridden if name in specs and derived in specs]
        if clash:
            raise ValueError(
                f"sweep axes {derived!r} and {clash[0]!r}: {derived} sets {overridden[0]} (scales included), so an "
                f"axis of {clash[0]} beside it has no effect; sweep one of them"
            )
    downforce = "cl" in specs or "cl_area" in specs or float(car.cl * car.cl_scale) != 0
    if "aero_efficiency" in specs and not downforce:
        raise ValueError(
            "sweep axis 'aero_efficiency': the car has no downforce (cl = 0), and |CL/CD| changes CD at fixed CL, "
            "so CD would be 0 in every case; sweep cd, or give the car a cl first"
        )


def _warn_of_unusual_values(axes: Mapping[str, np.ndarray]) -> None:
    """A warning for each scalar parameter axis with values inside the parameter's range but outside its usual
    span (a unit mistake, as `with_params` warns of one value; `_warn_out_of_range` names the others)."""
    for name, values in axes.items():
        info = parameter_info(name)
        if info.usual is None or values.ndim != 1:
            continue
        odd = values[info.range.contains(values) & ~info.usual.contains(values)]
        if odd.size:
            warnings.warn(f"sweep axis {name!r}: {unusual_value_note(info, odd[0])}", stacklevel=3)


def _baseline_lap(car: Car, track: Track, lap_options: Mapping):
    """The unchanged car's lap solution; a warning saying why where it fails (percentages of it are then NaN)."""
    lap = _api.solve(car, track, **lap_options)
    if lap.solution.status != solver.LapStatus.ok:
        warnings.warn(
            f"the baseline car fails, so the sweep's percentages of its lap time are NaN: "
            f"{_api.failure_message(lap, car, track)}",
            stacklevel=3,
        )
    return lap.solution


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """Lap times and yaw moment diagram outputs over a sweep.

    Attributes:
      axes: Axis name -> values (in the order given).
      units: Axis name -> unit.
      grid: True for every combination (arrays shaped like the grid, first axis first), False for zipped axes.
      lap_time: Lap time per case, s (inf where the car failed), or None without the output "lap_time".
      ok: True where every output of the case is finite (the lap completed, the fixed points converged).
      sector_times: Sector times per case (case shape + (n_sectors,)), s, or None.
      baseline_lap_time: Lap time of the unchanged car, s, or None.
      baseline_sector_times: Its sector times, s, or None.
      baseline: Axis name -> the unchanged car's value (None where unknown or a vector).
      outputs: Output name -> values per case (lap_time included when asked; NaN where a YMD output failed).
      output_units: Output name -> unit (see `OUTPUTS`).
      baseline_outputs: Output name -> the unchanged car's value.
    """

    axes: dict
    units: dict
    grid: bool
    lap_time: np.ndarray | None
    ok: np.ndarray
    sector_times: np.ndarray | None
    baseline_lap_time: float | None
    baseline_sector_times: np.ndarray | None
    baseline: dict
    outputs: dict
    output_units: dict
    baseline_outputs: dict

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the case arrays."""
        return self.ok.shape

    @property
    def percent_of_baseline(self) -> np.ndarray | None:
        """Lap time as a percentage of the baseline lap (100 = unchanged, < 100 = faster; NaN where the baseline
        or the case failed), or None."""
        if self.lap_time is None:
            return None
        if not np.isfinite(self.baseline_lap_time):
            return np.full(self.lap_time.shape, np.nan)
        return np.where(np.isfinite(self.lap_time), 100.0 * self.lap_time / self.baseline_lap_time, np.nan)

    def columns(self) -> dict[str, np.ndarray]:
        """One row per case: the axis values (a vector axis one column per element), each output with its unit
        (the lap time followed by its percentage of the baseline), ok, sector times."""
        batch, _ = sensitivity.cases(self.axes, grid=self.grid)
        cols = {}
        for name, values in batch.items():
            unit = self.units[name]
            suffix = f" [{unit}]" if unit else ""
            if values.ndim == 1:
                cols[name + suffix] = values
            else:
                cols |= {f"{name}[{i}]{suffix}": values[:, i] for i in range(values.shape[1])}
        for name, values in self.outputs.items():
            cols[f"{name} [{self.output_units[name]}]"] = values.reshape(-1)
            if name == "lap_time":
                cols["percent_of_baseline [%]"] = self.percent_of_baseline.reshape(-1)
        cols["ok"] = self.ok.reshape(-1).astype(int)
        if self.sector_times is not None:
            flat = self.sector_times.reshape(-1, self.sector_times.shape[-1])
            cols |= {f"sector_{i + 1} [s]": flat[:, i] for i in range(flat.shape[1])}
        return cols

    def write_csv(self, path) -> Path:
        """Write `columns()` as a CSV file with a header row; numbers to 15 significant digits (a linspace's
        3.9000000000000004 is 3.9)."""
        path = Path(path)
        cols = self.columns()

        def cell(x):
            return f"{x:.15g}" if isinstance(x, float) else x

        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols)
            writer.writerows(zip(*([cell(x) for x in c.tolist()] for c in cols.values())))
        return path

    def write_npz(self, path) -> Path:
        """Write the grid arrays: axes as `axis_<name>` with `unit_axis_<name>` and the car's own value
        `baseline_axis_<name>` (where known), each output under its name with
        `baseline_<name>` and `unit_<name>` (a string), percent of baseline (with the lap time), ok, sector times
        with `baseline_sector_times` and `unit_sector_times` (s)."""
        path = Path(path)
        arrays = {f"axis_{k}": v for k, v in self.axes.items()}
        arrays |= {f"unit_axis_{k}": np.asarray(self.units[k]) for k in self.axes}
        arrays |= {f"baseline_axis_{k}": np.asarray(v) for k, v in self.baseline.items() if v is not None}
        for name, values in self.outputs.items():
            arrays[name] = values
            arrays[f"baseline_{name}"] = np.asarray(self.baseline_outputs[name])
            arrays[f"unit_{name}"] = np.asarray(self.output_units[name])
        if self.lap_time is not None:
            arrays["percent_of_baseline"] = self.percent_of_baseline
        arrays |= {"ok": self.ok, "grid": np.asarray(self.grid)}
        if self.sector_times is not None:
            arrays["sector_times"] = self.sector_times
            arrays["baseline_sector_times"] = np.asarray(self.baseline_sector_times)
            arrays["unit_sector_times"] = np.asarray("s")
        np.savez(path, **arrays)
        return path


def sweep(
    car: Car,
    track: Track | None,
    axes: Mapping[str, object],
    *,
    outputs: Sequence[str] = ("lap_time",),
    grid: bool = True,
    sectors: bool = False,
    ymd_speed: float = _ymd.DIAGRAM_SPEED,
    ymd_options: Mapping | None = None,
    steady_mu_options: Mapping | None = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    devices=None,
    **lap_options,
) -> SweepResult:
    """Lap times and yaw moment diagram outputs of `car` over a sweep of parameters, in one vectorised, sharded,
    chunked computation (every output of a case from one compiled function).

    Args:
      car: The baseline car.
      track: The meshed track (None when "lap_time" is not among the outputs; ignored then).
      axes: Name -> values. A name is a canonical parameter (SI units; a vector parameter takes an array of
        shape (n, k)), a derived axis (`aero_efficiency`: |CL/CD| by changing CD at fixed CL; `cl_area`:
        |CL| x area in m^2 by changing CL), or any name with `(values, setter)` or `(values, setter, getter)`
        where `setter(car, value) -> car` uses the public API (e.g. `jaxlap.with_params`) and `getter(car)`
        gives today's value for the baseline mark. Parameters are set first, then the derived axes (`cl_area`
        before `aero_efficiency`), then the custom ones in order.
      outputs: Names from `OUTPUTS`: "lap_time" (s), "max_lat_acc" (the yaw moment diagram's largest converged
        lateral acceleration, m/s^2), "trim_dN_dbeta" (its yaw stability derivative dN/dbeta at zero steer and
        body slip, N*m/rad), "steady_mu" (the speed-weighted steady-state mu of `jaxlap.steady_mu`, -). The
        last three need a car with tyre models.
      grid: Every combination (True) or the values zipped (False, equal lengths).
      sectors: Also return the sector times (with "lap_time").
      ymd_speed: Speed of the yaw moment diagram, m/s (>= 5).
      ymd_options: Keyword options of `jaxlap.yaw_moment_diagram` (steer_max_deg, slip_max_deg, resolution,
        ...), its defaults otherwise.
      steady_mu_options: Keyword options of `jaxlap.steady_mu` (speeds, weighting_speed, steer_max_deg, ...),
        its defaults otherwise.
      chunk_size: Cases per compiled call (bounds memory); default `sensitivity.CHUNK_PER_DEVICE` per device.
      progress: tqdm progress bar; default for sweeps of more than one chunk.
      devices: Devices to shard over; default all (`jax.devices()`: every process under `jax.distributed`;
        on a CPU set `XLA_FLAGS=--xla_force_host_platform_device_count=N` before importing JAX).
      lap_options: Keyword options of `jaxlap.lap_time` (`openlap_compat`, `friction`, `smoothing`).

    Returns:
      A `SweepResult`; a combination where the car fails (the lap is not completed, a fixed point does not
      converge, a value is out of range) is inf (lap) or NaN and flagged in `.ok`, never an error.

    Raises:
      ValueError: an unknown axis, output or option; YMD outputs of a car without tyre models; "lap_time"
        without a track.
    """
    if track is None:
        expect_input("jaxlap.sweep", "car", car, Car, "jaxlap.load_vehicle")
    else:
        _api.check_car_and_track("jaxlap.sweep", car, track)
    specs = {name: _axis(name, spec, car) for name, spec in axes.items()}
    _check_axes(specs, car)
    values = {name: s[0] for name, s in specs.items()}
    derived = [name for name in DERIVED_AXES if name in specs]
    custom = [name for name, s in specs.items() if s[1] is not None and name not in DERIVED_AXES]
    setters = tuple((name, specs[name][1]) for name in derived + custom)
    batch, shape = sensitivity.cases(values, grid=grid)
    context = sweep_context(
        car,
        track,
        outputs,
        sectors=sectors,
        setters=setters,
        ymd_speed=ymd_speed,
        ymd_options=ymd_options,
        steady_mu_options=steady_mu_options,
        **lap_options,
    )
    parameters = [name for name, s in specs.items() if s[1] is None]
    if "lap_time" in context.outputs:
        warn_without_effect(context.lap, parameters)
    _warn_out_of_range({name: values[name] for name in parameters})
    _warn_of_unusual_values({name: values[name] for name in parameters})
    baseline = {k: float(v) for k, v in _ymd_values(car, context).items()}  # checks the YMD options first
    lap = None
    if "lap_time" in context.outputs:
        lap = _baseline_lap(car, track, lap_options)
        baseline["lap_time"] = float(lap.lap_time)
    out = sensitivity.map_batch(
        sweep_outputs, batch, context, chunk_size=chunk_size, progress=progress, devices=devices,
        wrap=_traced.wrap,
    )  # fmt: skip
    got = {name: np.asarray(v) for name, v in out.values.items()}
    times = got.get("lap_time")
    if sectors:
        got["lap_time"] = times[:, 0]
    results = {name: got[name].reshape(shape) for name in context.outputs}
    return SweepResult(
        axes=values,
        units={name: s[3] for name, s in specs.items()},
        grid=grid,
        lap_time=results.get("lap_time"),
        ok=out.ok.reshape(shape),
        sector_times=times[:, 1:].reshape(*shape, -1) if sectors else None,
        baseline_lap_time=baseline.get("lap_time"),
        baseline_sector_times=np.asarray(lap.sector_times) if sectors else None,
        baseline={name: s[2] for name, s in specs.items()},
        outputs=results,
        output_units={name: OUTPUTS[name] for name in context.outputs},
        baseline_outputs={name: baseline[name] for name in context.outputs},
    )
