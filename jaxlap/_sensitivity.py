"""Lap-time sensitivities: dT/dp of the lap and of every sector for any parameters, in one compiled call."""

import dataclasses
import warnings
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

import sensitivity

from . import _traced
from ._api import check_car_and_track, simulate
from ._car import Car
from ._parameters import PARAMETER_NAMES
from ._params import check_disjoint, param_value, parameter_info
from ._sweep import lap_context, lap_effects, lap_times, warn_without_effect
from ._track import Track


def default_wrt(car: Car, friction: str = "auto") -> tuple[str, ...]:
    """Every parameter that can change this car's lap time with `friction` (the four-wheel ones only where the
    lap uses the tyre models' steady-state mu)."""
    effects = lap_effects(car, friction)
    return tuple(name for name in PARAMETER_NAMES if parameter_info(name).effect in effects)


@dataclasses.dataclass(frozen=True)
class Sensitivities(Mapping):
    """Lap-time derivatives: a mapping name -> dT/dp (s per SI unit of p; an array for a vector parameter).

    Attributes:
      gradients: Name -> dT/dp, s per unit.
      lap_time: Lap time, s.
      sector_times: Sector times, s.
      value: Name -> parameter value, SI units.
      units: Name -> SI unit of the parameter.
      elasticity: Name -> p/T dT/dp, - (per element for vectors).
      typical_step: Name -> typical step of the parameter (the parameter table's), SI units.
      typical_effect: Name -> lap-time change for a typical step, dT/dp x step, s (per element for vectors).
      sectors: Name -> d(sector time)/dp, shape (n_sectors,) + the parameter's shape, s per unit.
      mode: "forward" or "reverse" (how the derivatives were computed).
    """

    gradients: dict
    lap_time: float
    sector_times: np.ndarray
    value: dict
    units: dict
    elasticity: dict
    typical_step: dict
    typical_effect: dict
    sectors: dict
    mode: str

    def __getitem__(self, name: str) -> np.ndarray:
        return self.gradients[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.gradients)

    def __len__(self) -> int:
        return len(self.gradients)

    def total_effect(self, name: str) -> float:
        """Lap-time change for a typical step of the parameter (every element of a vector at once), s."""
        return float(np.sum(self.typical_effect[name]))

    def ranked(self) -> list[str]:
        """Parameter names, the largest |typical effect| first ("what is worth most lap time"); a vector ranks by
        the larger of its elements' and its all-at-once effect (a signed sum can hide elements that cancel)."""
        return sorted(
            self.gradients, key=lambda k: -np.max(np.abs([self.total_effect(k), *np.ravel(self.typical_effect[k])]))
        )


def check_names(names: Sequence[str]) -> tuple[str, ...]:
    """The names as a tuple, or a ValueError for an unknown or repeated one, or two that set the same number."""
    if isinstance(names, str):
        raise TypeError(f"give the parameter names as a list, such as [{names!r}], not the string {names!r}")
    names = tuple(names)
    if not names:
        raise ValueError("give at least one parameter name")
    for name in names:
        parameter_info(name)  # a ValueError listing the valid names
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"parameter(s) {repeated} given more than once")
    check_disjoint(names)
    return names


def parameter_values(car: Car, names: Sequence[str]) -> dict:
    """Name -> the car's value as a float array."""
    return {name: np.asarray(param_value(car, name), float) for name in names}


def sensitivities(
    car: Car,
    track: Track,
    wrt: Sequence[str] | None = None,
    *,
    mode: sensitivity.Mode = "auto",
    **lap_options,
) -> Sensitivities:
    """Derivatives of the lap and sector times of `car` on `track` with respect to parameters, in one compiled call.

    Run in float64 (`jax.config.update("jax_enable_x64", True)`) for reports; the derivatives are exact (they
    equal central differences of the same model).

    Args:
      car: The car.
      track: The meshed track.
      wrt: Canonical parameter names (vectors such as `gear_ratios` and `engine_torque` included; tyre
        coefficients as `tyre_front.LMUY`, `tyre_pressure` for both axles); default: every parameter of the
        table that can change this lap with its friction model. A parameter that cannot change the lap gets a
        warning (its derivative is exactly 0).
      mode: "forward" (jacfwd), "reverse" (jacrev) or "auto" (forward for few inputs per output).
      lap_options: Keyword options of `jaxlap.lap_time` (`openlap_compat`, `friction`, `smoothing`).

    Returns:
      `Sensitivities`: a mapping name -> dT/dp (s per SI unit), with the lap and sector times, elasticities,
      typical steps and their effects, and the per-sector derivatives (see its attributes).

    Raises:
      ValueError: an unknown name, or a car that cannot complete the lap (with `simulate`'s message).
    """
    check_car_and_track("jaxlap.sensitivities", car, track)
    context = lap_context(car, track, sectors=True, **lap_options)
    names = check_names(default_wrt(car, dict(context.options)["friction"]) if wrt is None else wrt)
    theta = parameter_values(car, names)
    warn_without_effect(context, names)
    n_outputs = 1 + track.n_sectors
    y, jac, used = sensitivity.value_and_jacobian(
        lap_times, theta, context, mode=mode, n_outputs=n_outputs, wrap=_traced.wrap
    )
    y = np.asarray(y)
    if not np.isfinite(y[0]):
        simulate(car, track, **lap_options)  # raises the diagnostic ValueError
        raise ValueError(f"car {car.name!r} has no finite lap time on track {track.name!r}")
    gradients = {k: np.asarray(v)[0] for k, v in jac.items()}
    steps = {k: np.broadcast_to(parameter_info(k).typical_step, np.shape(v)).astype(float) for k, v in theta.items()}
    _warn_of_steps_out_of_range(theta, steps)
    return Sensitivities(
        gradients=gradients,
        lap_time=float(y[0]),
        sector_times=y[1:],
        value=theta,
        units={k: parameter_info(k).unit for k in names},
        elasticity=sensitivity.elasticities(y[0], theta, gradients),
        typical_step=steps,
        typical_effect=sensitivity.typical_effects(gradients, steps),
        sectors={k: np.asarray(v)[1:] for k, v in jac.items()},
        mode=used,
    )


def _warn_of_steps_out_of_range(theta: Mapping, steps: Mapping) -> None:
    """A warning naming the parameters (elements of a vector) whose typical step up leaves their allowed range
    (an efficiency of 1): their effect is that of a change the car cannot make."""
    out = []
    for name, value in theta.items():
        info = parameter_info(name)
        for label, i in elements(name, value):
            if not info.range.contains(value[i] + steps[name][i]):
                out.append(f"{label} (+{steps[name][i]:g} from {float(value[i]):g}; {info.expected()})")
    if out:
        warnings.warn(
            f"a typical step up leaves the allowed range of {', '.join(out)}: the effect shown is for a change the "
            "car cannot make; a step down changes the lap time by about the opposite amount",
            stacklevel=3,
        )


def elements(name: str, value) -> list[tuple[str, tuple]]:
    """(label, index) per element: `name` for a scalar, `name[i]` for each element of a vector."""
    if np.ndim(value) == 0:
        return [(name, ())]
    return [(f"{name}[{i}]", (i,)) for i in range(np.size(value))]


def finite_difference_check(car: Car, track: Track, names: Sequence[str], **lap_options) -> dict:
    """Central differences of the lap time (relative step 1e-6, float64), name -> dT/dp, for checking gradients."""
    theta = parameter_values(car, check_names(names))
    context = lap_context(car, track, sectors=False, **lap_options)
    return sensitivity.central_differences(lap_times, theta, context)
