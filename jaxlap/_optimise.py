"""Setup optimisation: the lap time minimised over parameters of the car within bounds (optax Adam or L-BFGS)."""

import dataclasses
import warnings
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

import sensitivity

from . import _traced
from ._api import check_car_and_track, friction_model, lap_time
from ._car import Car
from ._params import parameter_info, with_params
from ._sensitivity import check_names, parameter_values
from ._sweep import lap_context, lap_times, warn_without_effect
from ._track import Track
from ._ymd import steady_mu_state, steady_state_warnings, tested_range_warnings

#: A parameter without explicit bounds may move this many typical steps either way (within its allowed range).
DEFAULT_BOUND_STEPS = 10.0
#: Step limit of the exact-model polish after a smoothed optimisation, unless `polish_steps` is given.
POLISH_STEPS = 50


@dataclasses.dataclass(frozen=True)
class Polish:
    """The exact-model polish after a smoothed optimisation (`optimise` with `smoothing` > 0).

    Attributes:
      history: `sensitivity.History` of the polish: per step and start, the lap time on the exact model (s), the
        parameters and the projected gradient norm; start i continues from the smoothed run's best point of start i.
      smoothed_lap_time: Lap time of the smoothed optimum on the exact model (before the polish), s.
      kept: The polished point is the result (False: the smoothed optimum was at least as fast on the exact model,
        and it is the result).
      steps: Polish steps taken.
      converged: Per start: met a convergence criterion before the polish's step limit.
    """

    history: sensitivity.History
    smoothed_lap_time: float
    kept: bool
    steps: int
    converged: np.ndarray


@dataclasses.dataclass(frozen=True)
class Optimised:
    """The result of `optimise`.

    Attributes:
      car: The optimised car.
      params: Name -> optimised value (free and tied parameters), SI units.
      lap_time: Lap time of `car` on the exact model (smoothing 0), s.
      start_lap_time: Lap time of the car before optimisation on the exact model, s.
      bounds: Name -> (low, high) used, SI units.
      history: `sensitivity.History` (per step and start: lap time on the optimised model, i.e. smoothed when
        `smoothing` > 0, parameters, projected gradient norm); the polish has its own, `polish.history`.
      converged: Per start: met a convergence criterion before the step limit (the smoothed run when smoothing).
      best_start: Index of the start that gave `car` (in the polish when `polish.kept`).
      steps: Steps taken (the smoothed run when smoothing; the polish's are `polish.steps`).
      method: "adam" or "lbfgs".
      smoothing: The powertrain smoothing optimised on, m/s (0: the exact model).
      polish: The exact-model polish, or None (smoothing 0, or `polish_steps=0`).
      at_bound: Free parameter name -> -1 where the optimum is at its lower bound, +1 at its upper bound, 0 inside
        (an array for a vector): at a bound the lap time may fall further beyond it.
    """

    car: Car
    params: dict
    lap_time: float
    start_lap_time: float
    bounds: dict
    history: sensitivity.History
    converged: np.ndarray
    best_start: int
    steps: int
    method: str
    smoothing: float = 0.0
    polish: Polish | None = None
    at_bound: dict = dataclasses.field(default_factory=dict)


def default_bounds(name: str, value) -> tuple[np.ndarray, np.ndarray]:
    """Today's value +- `DEFAULT_BOUND_STEPS` typical steps, inside the parameter's allowed range, SI units; on
    today's side of zero for a parameter whose sign is the physics (`Parameter.keeps_sign`: CL stays downforce)."""
    info = parameter_info(name)
    reach = DEFAULT_BOUND_STEPS * info.typical_step
    value = np.asarray(value, float)
    low, high = value - reach, value + reach
    if info.keeps_sign:
        low, high = np.where(value > 0, np.maximum(low, 0.0), low), np.where(value < 0, np.minimum(high, 0.0), high)
    allowed = info.range
    if allowed.low is not None:
        # keep an open lower end (e.g. mass > 0) strictly inside
        low = np.maximum(low, allowed.low + (1e-3 * info.typical_step if allowed.open_low else 0.0))
    if allowed.high is not None:
        high = np.minimum(high, allowed.high - (1e-3 * info.typical_step if allowed.open_high else 0.0))
    return low, high


def _ties(fixed_ratio: Mapping, fixed_sum: Mapping, names: tuple[str, ...], theta0: dict) -> tuple:
    ties = []
    for kind, pairs in (("ratio", fixed_ratio), ("sum", fixed_sum)):
        for dependent, on in pairs.items():
            check_names([dependent, on])
            if on not in names:
                raise ValueError(f"fixed {kind} {dependent}:{on}: {on!r} must be one of the optimised parameters")
            if dependent in names:
                raise ValueError(f"fixed {kind} {dependent}:{on}: {dependent!r} follows {on!r}, so it cannot be free")
            ties.append(sensitivity.tie(dependent, on, kind, theta0))
    return tuple(ties)


def _check_ties(ties: tuple, box: Mapping) -> None:
    """ValueError where a tied parameter leaves its allowed range inside the box of the one it follows (those
    points fail, and the optimiser cannot tell a failed lap from a flat one)."""
    for t in ties:
        ends = sensitivity.apply_ties({t.on: np.stack([np.asarray(b) for b in box[t.on]])}, (t,))[t.dependent]
        allowed = parameter_info(t.dependent)
        if not np.all(allowed.range.contains(np.asarray(ends))):
            low, high = (np.asarray(box[t.on][i]).tolist() for i in (0, 1))
            span = ", ".join(f"{float(x):.4g}" for x in np.sort(np.ravel(ends)))
            raise ValueError(
                f"fixed {t.kind} {t.dependent}:{t.on}: over the bounds of {t.on} [{low}, {high}], "
                f"{t.dependent} runs over [{span}], which leaves its allowed range ({allowed.expected()}); narrow "
                f"the bounds of {t.on}"
            )


def optimise(
    car: Car,
    track: Track,
    wrt: Sequence[str],
    *,
    bounds: Mapping[str, tuple] | None = None,
    method: sensitivity.Method = "adam",
    steps: int = 200,
    starts: int | Sequence[Mapping] = 1,
    learning_rate: float | None = None,
    fixed_ratio: Mapping[str, str] | None = None,
    fixed_sum: Mapping[str, str] | None = None,
    bound_mode: sensitivity.BoundMode | None = None,
    candidates: int | None = None,
    seed: int = 0,
    polish_steps: int | None = None,
    **lap_options,
) -> Optimised:
    """Minimise the lap time of `car` on `track` over the parameters `wrt`, within box bounds.

    Args:
      car: The starting car.
      track: The meshed track.
      wrt: Canonical names of the free parameters (vectors included).
      bounds: Name -> (low, high) in SI units (scalars, or arrays for a vector); a parameter without bounds gets
        `default_bounds` (today's value +- 10 typical steps, within its allowed range; CL keeps its sign). No
        evaluated point is ever outside the bounds.
      method: "adam" (cosine-decayed learning rate, projected onto the box) or "lbfgs" (optax's L-BFGS with a zoom
        line search, box by a sigmoid reparametrisation).
      steps: Step limit per start.
      starts: Number of starts (the car itself, then the best of `candidates` random points of the box, all run
        at once), or a list of starting points (name -> value).
      learning_rate: Adam's initial step, in box widths (default `sensitivity.ADAM_LEARNING_RATE`, 0.05); not for
        "lbfgs", whose line search sets its steps.
      fixed_ratio: Dependent name -> free name whose ratio stays as in `car`, e.g. {"cd": "cl"} keeps |CL/CD|
        (the aero efficiency) fixed.
      fixed_sum: Dependent name -> free name whose sum stays as in `car`.
      bound_mode: "project" or "reparametrise" (default: by method).
      candidates: Random candidates screened for the starts (default 16 per start).
      seed: Seed of the candidates.
      polish_steps: Step limit of the exact-model polish (smoothing 0) that follows a smoothed optimisation: the
        same method, learning rate, bounds and ties, each start continuing from its smoothed best point; the
        result is whichever of the smoothed optimum and the polished point has the lower exact lap time (never
        worse than the smoothed optimum). Default `POLISH_STEPS` (50) when `smoothing` > 0; 0 turns it off; it
        must be 0 or left out at smoothing 0.
      lap_options: Keyword options of `jaxlap.lap_time` (`openlap_compat`, `friction`, `smoothing`). With
        `smoothing` (m/s) > 0 the optimiser minimises the smoothed lap time, whose powertrain has no corners
        (see `jaxlap.simulate`), so that it is not trapped by the small local minima of the exact lap time over
        ratios, then polishes on the exact model (`polish_steps`); the result's lap times are those of the exact
        model.

    Returns:
      An `Optimised`; its `lap_time` is that of the optimised car on the exact model (smoothing 0).

    Raises:
      ValueError: unknown names, bad bounds or ties, a starting point outside the bounds or without a value for
        each parameter, or a `steps`, `starts` or `polish_steps` that is not a whole number in range.
    """
    check_car_and_track("jaxlap.optimise", car, track)
    check_count("steps", steps, 1)
    names = check_names(wrt)
    sensitivity.check_learning_rate(method, learning_rate)
    theta0 = parameter_values(car, names)
    given = dict(bounds or {})
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ValueError(f"bounds given for {unknown}, which are not in wrt={list(names)}")
    for name, pair in given.items():
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
            unit = parameter_info(name).unit
            in_unit = "" if unit == "-" else f" in {unit}"
            raise ValueError(f"bounds of {name!r} must be a pair (low, high){in_unit}, got {pair!r}")
    limits = {name: given.get(name) or default_bounds(name, theta0[name]) for name in names}
    box = sensitivity.check_box(theta0, limits)
    for name, (low, high) in box.items():
        allowed = parameter_info(name)
        if not (np.all(allowed.range.contains(np.asarray(low))) and np.all(allowed.range.contains(np.asarray(high)))):
            raise ValueError(
                f"bounds of {name!r} {limits[name]!r} leave its allowed range: it must be {allowed.expected()}"
            )
    all_values = parameter_values(car, set(names) | set(fixed_ratio or {}) | set(fixed_sum or {}))
    ties = _ties(fixed_ratio or {}, fixed_sum or {}, names, all_values)
    _check_ties(ties, box)
    context = lap_context(car, track, sectors=False, **lap_options)
    warn_without_effect(context, names)
    smoothing = float(dict(context.options)["smoothing"])
    n_polish = _polish_steps(polish_steps, smoothing)
    points = _starts(starts, theta0, context, box, ties, candidates, seed)
    run = {"ties": ties, "method": method, "learning_rate": learning_rate, "bound_mode": bound_mode}
    run["wrap"] = _traced.wrap  # saved traces in the CLI
    _warn_of_inset_starts(points, box, method, bound_mode)
    found = sensitivity.minimise(lap_times, points, context, box, steps=steps, **run)
    if not np.isfinite(found.value):
        shown = ", ".join(f"{k} [{np.asarray(lo).tolist()}, {np.asarray(hi).tolist()}]" for k, (lo, hi) in box.items())
        raise ValueError(
            f"jaxlap.optimise: no start found a car that completes the lap within the bounds ({shown}): check them "
            "with `jaxlap sweep` or `jaxlap lap --set`"
        )
    exact = {**lap_options, "smoothing": 0.0}
    best, polish = _point(car, track, found, exact), None
    if n_polish:
        polished = sensitivity.minimise(
            lap_times, found.start_params, lap_context(car, track, sectors=False, **exact), box, steps=n_polish, **run
        )
        candidate = _point(car, track, polished, exact)
        kept = candidate.lap_time < best.lap_time
        polish = Polish(polished.history, best.lap_time, kept, polished.steps, polished.converged)
        best = candidate if kept else best
    _warn_of_its_tyres(best.car, exact)
    return Optimised(
        car=best.car,
        params=best.params,
        lap_time=best.lap_time,
        start_lap_time=float(lap_time(car, track, **exact)),
        bounds={k: tuple(np.asarray(b) for b in box[k]) for k in names},
        history=found.history,
        converged=found.converged,
        best_start=best.start,
        steps=found.steps,
        method=method,
        smoothing=smoothing,
        polish=polish,
        at_bound={k: _at_bound(best.params[k], *box[k]) for k in names},
    )


#: Nearer a bound than this share of the box's width counts as at it (L-BFGS's sigmoid only nears a bound).
AT_BOUND_TOLERANCE = 1e-4


def _at_bound(value, low, high) -> np.ndarray:
    """-1 where `value` is at `low`, +1 at `high`, 0 inside (`AT_BOUND_TOLERANCE`)."""
    value, low, high = (np.asarray(x, float) for x in (value, low, high))
    near = AT_BOUND_TOLERANCE * (high - low)
    return np.where(value <= low + near, -1, np.where(value >= high - near, 1, 0))


class _Point(NamedTuple):
    """A run's best point: the car, its parameters (SI units), its exact lap time (s) and the start that found it."""

    car: Car
    params: dict
    lap_time: float
    start: int


def _warn_of_its_tyres(car: Car, lap_options: Mapping) -> None:
    """The tyre checks of a lap for the optimised car: more downforce or mass loads its tyres beyond their data.
    The steady state is the one a tyre-based lap solves (`steady_mu_state` at its defaults), without the lap."""
    if not car.has_tyre_models:
        return
    notes = tested_range_warnings(car)
    if friction_model(car, lap_options.get("friction", "auto")) == "tyre":
        notes += steady_state_warnings(car, steady_mu_state(car))
    for note in notes:
        warnings.warn(f"the optimised car: {note}", stacklevel=3)


def _point(car: Car, track: Track, found: sensitivity.Minimum, exact: dict) -> _Point:
    params = {k: np.asarray(v) for k, v in found.params.items()}
    best = with_params(car, **params)
    return _Point(best, params, float(lap_time(best, track, **exact)), found.start)


def _warn_of_inset_starts(points: Mapping, box: Mapping, method: str, bound_mode: str | None) -> None:
    """A warning where the sigmoid box (L-BFGS's default) moves a start that lies on or near a bound inside it."""
    if sensitivity.bound_mode_of(method, bound_mode) != "reparametrise":
        return
    moved = []
    for name, values in points.items():
        low, high = (np.asarray(b) for b in box[name])
        u = (np.asarray(values) - low) / (high - low)
        if np.any((u < sensitivity.INSET) | (u > 1 - sensitivity.INSET)):
            moved.append(name)
    if moved:
        warnings.warn(
            f"a start of {', '.join(moved)} lies within {sensitivity.INSET:.0%} of the box's width of a bound, where "
            "the sigmoid box (L-BFGS's default) has no slope: it starts that far inside, so the history does not "
            "start at start_lap_time; bound_mode='project' (--bound-mode project) starts on the bound",
            stacklevel=3,
        )


def check_count(name: str, value, minimum: int) -> None:
    """A ValueError unless `value` is an integer (not a bool, not 2.5) of at least `minimum`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _polish_steps(polish_steps: int | None, smoothing: float) -> int:
    """The polish's step limit: `POLISH_STEPS` by default when smoothing, else 0; a ValueError for a bad one."""
    if polish_steps is None:
        return POLISH_STEPS if smoothing > 0 else 0
    check_count("polish_steps", polish_steps, 0)
    if polish_steps and smoothing == 0:
        raise ValueError(
            f"polish_steps={polish_steps} polishes a smoothed optimum on the exact model: it needs smoothing > 0"
        )
    return int(polish_steps)


def _starts(starts: int | Sequence[Mapping], theta0: dict, context, box: dict, ties: tuple, candidates, seed) -> dict:
    """The starting points, name -> (n_starts, ...): the car and screened random points, or the given ones."""
    if isinstance(starts, (int, np.integer, bool, float)):
        check_count("starts", starts, 1)
        first = {k: np.clip(v, *map(np.asarray, box[k])) for k, v in theta0.items()}
        moved = [k for k in theta0 if not np.array_equal(first[k], np.asarray(theta0[k]))]
        if moved:
            warnings.warn(
                f"the car's own {', '.join(moved)} {'lies' if len(moved) == 1 else 'lie'} outside the bounds: the "
                "first start is the nearest point of the box, so the history does not start at start_lap_time",
                stacklevel=3,
            )
        if starts == 1:
            return {k: v[None] for k, v in first.items()}
        n_candidates = candidates or 16 * starts
        return sensitivity.screened_starts(
            lap_times, first, context, box, ties=ties, n_starts=starts, n_candidates=n_candidates, seed=seed,
            wrap=_traced.wrap,
        )  # fmt: skip
    for i, start in enumerate(starts):
        missing = [k for k in theta0 if not isinstance(start, Mapping) or k not in start]
        if missing:
            raise ValueError(
                f"start {i} of starts must be a mapping with a value for each parameter of wrt ({list(theta0)}); "
                f"it lacks {missing}"
            )
    points = {k: np.stack([np.asarray(s[k], float) for s in starts]) for k in theta0}
    for k, v in points.items():
        low, high = map(np.asarray, box[k])
        if np.any(v < low) or np.any(v > high):
            raise ValueError(f"a start of {k!r} is outside its bounds [{low}, {high}]")
    return points
