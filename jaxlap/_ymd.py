"""Yaw moment diagrams and the steady-state friction coefficient of a `Car` with tyre models (the `ymd` engine).

Conventions: ISO 8855 axes (x forward, y left, z up); δ is the road-wheel steer angle (δ > 0 turns left), β the
body slip of the CG velocity (β > 0 when it points left of the heading), Ay > 0 to the left, N > 0
counter-clockwise seen from above. Radians inside, degrees in the arguments named ``*_deg``.
"""

from __future__ import annotations

import functools
import json
import math
import pathlib
import warnings
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

import sensitivity
import solver
import tyre
import ymd

from . import _traced
from ._options import filled_options
from .io._cells import output_folder

# Chassis numbers read from the car under the same names (`cl` is folded with `cl_scale`).
_SAME_NAME = (
    "mass", "front_mass_fraction", "wheelbase", "cg_height", "track_front", "track_rear", "roll_stiffness_front",
    "roll_stiffness_rear", "roll_centre_front", "roll_centre_rear", "front_aero_fraction", "frontal_area",
    "air_density", "camber_front", "camber_rear", "camber_gain_front", "camber_gain_rear",
    "tyre_pressure_front", "tyre_pressure_rear", "tyre_grip_factor",
)  # fmt: skip
# m/s: 9, 12, ..., 36 (below about 9 m/s an FSAE car at the limit needs more than the 20 deg of steer searched)
DEFAULT_SPEEDS = tuple(float(v) for v in range(9, 37, 3))
MAX_RESOLUTION = 401  # angles per axis of a diagram: 401 x 401 points take minutes on a laptop CPU
#: More than this share of the steady-state mu's speed weights resting on corner loads above a tyre model's
#: tested ones gets a warning (`cornering_load_warnings`): the bundled car's few fastest speeds (7 %) load its
#: outer rear wheel beyond the bundled tyre's FZMAX of 2000 N, which hardly moves its mu.
EXTRAPOLATED_WEIGHT_SHARE = 0.1
PRESSURE_SCATTER = 2e3  # Pa: a rig's scatter about its set pressure; a pressure this near the tested ones is tested
CAMBER_SCATTER = math.radians(0.25)  # rad: a rig's scatter about its set inclination, likewise
ANGLE_LIMIT_DEG = 90.0  # steer and body slip stay below it: at 90 deg a wheel or the car moves sideways
DIAGRAM_SPEED = 16.0  # m/s: the default speed of a single diagram (`jaxlap ymd`, `jaxlap.sweep`)
# A single diagram's default steer and body-slip ranges, ± deg: wide enough that the bundled car's limit point at
# DIAGRAM_SPEED lies inside the grid (at ±12 / ±8 it sat on the slip edge).
DIAGRAM_STEER_MAX_DEG = 15.0
DIAGRAM_SLIP_MAX_DEG = 12.0
STEADY_MU_STEER_MAX_DEG = 20.0  # the original tool's steer, body-slip and step settings for steady mu
STEADY_MU_SLIP_MAX_DEG = 15.0
STEADY_MU_STEP_DEG = 1.0
KMH_LIKE_SPEED = 50.0  # m/s (180 km/h): a steady-state speed above it that finds no state was most likely km/h

_diagram = sensitivity.OnePointJit(ymd.diagram)
_steady_mu = sensitivity.OnePointJit(ymd.steady_mu)


def four_wheel(car) -> ymd.Chassis:
    """The four-wheel model's input from a car's leaves (pure `jax.numpy`, works under jit and grad).

    Raises:
      ValueError: when the car has no tyre models (a plain OpenLAP workbook).
    """
    if car.tyre_front is None or car.tyre_rear is None:
        raise ValueError(
            f"car {car.name!r} has no tyre models: the yaw moment diagram and steady mu need a tyre per axle "
            "(workbook rows 'Front Tyre File' and 'Rear Tyre File', a .tir or coefficient-grid file)"
        )
    return ymd.Chassis(
        **{name: getattr(car, name) for name in _SAME_NAME},
        cl=car.cl * car.cl_scale,
        tyre_front=car.tyre_front,
        tyre_rear=car.tyre_rear,
        grip_scaling=car.grip_scaling,
    )


def _pressures(low, high) -> str:
    """'at p', 'from p1 to p2', 'up to p2' or 'from p1 up' (Pa in, kPa out)."""
    if low is not None and high is not None:
        return f"at {low / 1e3:g} kPa" if low == high else f"from {low / 1e3:g} to {high / 1e3:g} kPa"
    return f"up to {high / 1e3:g} kPa" if low is None else f"from {low / 1e3:g} kPa up"


class _TestedRange(NamedTuple):
    """What a tyre model's data covers: its name in messages, what it does beyond, the largest tested load (N),
    the tested pressures (Pa) and inclinations (rad, ISO-W, of the data as measured); None where the file does not
    say."""

    label: str
    beyond: str
    fz_max: float | None
    pressures: tuple[float | None, float | None]
    inclinations: tuple[float | None, float | None]


def _tested(model) -> _TestedRange:
    if isinstance(model, tyre.CoefficientGrid):
        pressures = (float(np.min(model.pressure)), float(np.max(model.pressure)))
        inclinations = (float(np.min(model.gamma)), float(np.max(model.gamma)))
        beyond = "the grid holds its edge values beyond them"
        return _TestedRange(model.label, beyond, float(np.max(model.fz)), pressures, inclinations)
    fz_max = tyre.tested_range(model, "FZ", "VERTICAL_FORCE_RANGE")[1]
    pressures = tyre.tested_range(model, "PRES", "INFLATION_PRESSURE_RANGE")
    inclinations = tyre.tested_range(model, "CAM", "INCLINATION_ANGLE_RANGE")
    beyond = "the Magic Formula extrapolates beyond them"
    return _TestedRange(f"{model.name!r}", beyond, fz_max, pressures, inclinations)


def tested_range_warnings(car, speed: float = DIAGRAM_SPEED) -> list[str]:
    """Where `car` uses its tyre models outside the range their data was tested over, so the friction there is
    extrapolated: a static corner load at `speed` (m/s, weight and downforce) above the largest tested load (a
    grid's last load, a .tir's FZMAX), and the tyre pressure more than `PRESSURE_SCATTER` outside the tested
    pressures (a grid's pressure axis, a .tir's PRESMIN..PRESMAX: a fit to one set pressure spans only the rig's
    scatter about it), and the static camber outside the tested inclinations (`_static_camber_note`). Computed on
    the host: reading a car compiles nothing. The loads at the cornering limit
    are checked where the steady-state mu is solved (`cornering_load_warnings`)."""
    loads = ymd.static_loads(four_wheel(jax.tree.map(np.asarray, car)), speed, xp=np) / 2
    pressures = (float(car.tyre_pressure_front), float(car.tyre_pressure_rear))
    notes = []
    for axle, model, load, pressure in zip(("front", "rear"), (car.tyre_front, car.tyre_rear), loads, pressures):
        tested = _tested(model)
        if tested.fz_max is not None and load > tested.fz_max:
            notes.append(
                f"the {axle} tyre model ({tested.label}) was tested up to {tested.fz_max:g} N, but the car's static "
                f"{axle} corner load at {speed:g} m/s is {load:.0f} N: {tested.beyond}, so its friction there is a "
                "guess"
            )
        p_min, p_max = tested.pressures
        if (p_min is not None and pressure < p_min - PRESSURE_SCATTER) or (
            p_max is not None and pressure > p_max + PRESSURE_SCATTER
        ):
            notes.append(
                f"the {axle} tyre model ({tested.label}) was tested {_pressures(p_min, p_max)}, but the car's {axle} "
                f"tyre pressure is {pressure / 1e3:g} kPa: {tested.beyond}, so its friction there is a guess"
            )
        note = _static_camber_note(axle, model, tested, float(getattr(car, f"camber_{axle}")))
        if note:
            notes.append(note)
    return notes


def _static_camber_note(axle: str, model, tested: _TestedRange, camber: float) -> str | None:
    """Where the car's static camber (rad, negative = top inward) runs the tyre's data outside its tested
    inclinations, by more than `CAMBER_SCATTER`. Both wheels of an axle run the car's right-hand tyre at
    inclination = camber (ISO-W), which is the data as measured unless the model mirrors a left tyre's (then
    -camber)."""
    low, high = tested.inclinations
    mirrored = isinstance(model, tyre.MagicFormula) and tyre.right_hand(model).mirrored
    gamma = -camber if mirrored else camber
    if (low is None or gamma >= low - CAMBER_SCATTER) and (high is None or gamma <= high + CAMBER_SCATTER):
        return None
    span = f"{math.degrees(low or 0.0):.3g} to {math.degrees(high or 0.0):.3g} deg"
    return (
        f"the {axle} tyre model ({tested.label}) was tested at inclinations {span} (ISO-W, as measured), but the "
        f"car's static {axle} camber of {math.degrees(camber):.3g} deg runs it at {math.degrees(gamma):.3g} deg: "
        f"{tested.beyond}, so its friction there is a guess"
    )


def steady_state_warnings(car, steady: ymd.SteadyMu, steer_max_deg: float = STEADY_MU_STEER_MAX_DEG) -> list[str]:
    """What limits a steady-state mu of `car` solved over steer 0..`steer_max_deg`: speeds without a
    zero-yaw-moment state (weight 0: km/h typed for m/s, say), speeds whose best state lies at the largest steer
    searched (the limit may lie beyond it, so their mu is a lower bound), and `cornering_load_warnings`. On the
    host, from `steady`."""
    speeds, found = np.asarray(steady.speeds, float), np.asarray(steady.found)
    at_edge = found & np.isclose(np.rad2deg(np.asarray(steady.steer, float)), steer_max_deg)
    notes = []
    if found.any() and not found.all():
        missing = speeds[~found]
        if missing.max() > KMH_LIKE_SPEED:
            check = "speeds are in m/s (90 m/s is 324 km/h): check them"
        else:
            check = "check the chassis (roll stiffness, CG height, track widths) and the tyre data"
        notes.append(
            f"no zero-yaw-moment state with grip at {_listed(missing)} m/s: those speeds get weight 0 in the "
            f"steady-state mu; {check}, or widen the search (jaxlap.steady_mu's steer_max_deg / slip_max_deg)"
        )
    if at_edge.any():
        notes.append(
            f"the best zero-yaw-moment state at {_listed(speeds[at_edge])} m/s lies at the largest steer searched, "
            f"{steer_max_deg:g} deg: the cornering limit may need more steer, so the steady-state mu there is a "
            "lower bound (jaxlap.steady_mu(car, steer_max_deg=...) searches further)"
        )
    return notes + cornering_load_warnings(car, steady)


def _listed(speeds) -> str:
    return ", ".join(f"{v:g}" for v in speeds)


def cornering_load_warnings(car, steady: ymd.SteadyMu) -> list[str]:
    """Where the steady-state mu of `car` rests on corner loads above its tyre models' largest tested load: the
    speeds whose best state loads a corner of an axle beyond it carry more than `EXTRAPOLATED_WEIGHT_SHARE` of
    the speed weights. The static check (`tested_range_warnings`) cannot see these: at the limit the outer
    wheels carry the load transfer as well (computed on the host from `steady`, nothing compiles)."""
    weights = np.asarray(steady.weights, float)
    total = weights.sum()
    peak_per_axle = np.max(np.asarray(steady.wheel_loads, float), axis=-1)  # (k, 2): the outer corner of each axle
    notes = []
    for i, (axle, model) in enumerate(zip(("front", "rear"), (car.tyre_front, car.tyre_rear))):
        tested = _tested(model)
        if tested.fz_max is None or not total > 0:
            continue
        beyond = (peak_per_axle[:, i] > tested.fz_max) & (weights > 0)
        share = weights[beyond].sum() / total
        if share > EXTRAPOLATED_WEIGHT_SHARE:
            speeds = _listed(np.asarray(steady.speeds, float)[beyond])
            peak = peak_per_axle[beyond, i].max()
            notes.append(
                f"the {axle} tyre model ({tested.label}) was tested up to {tested.fz_max:g} N, but at the cornering "
                f"limit of the steady-state mu the outer {axle} corner carries up to {peak:.0f} N "
                f"(at {speeds} m/s, {share:.0%} of the speed weights): {tested.beyond}, so "
                "that share of the steady-state mu is a guess"
            )
    return notes


def _dtype(car):
    return jnp.result_type(car.mass, float)


def _check_speeds(speeds) -> None:
    if np.size(speeds) == 0:
        raise ValueError("speeds is empty: give at least one speed in m/s (>= 5)")
    for speed in np.atleast_1d(np.asarray(speeds, dtype=float)):
        reason = ymd.speed_error(float(speed))
        if reason:
            raise ValueError(reason)


def _check_angle_max(name: str, value: float) -> None:
    """ValueError unless `value` (deg) is a positive angle below `ANGLE_LIMIT_DEG`."""
    if not (math.isfinite(value) and 0 < value < ANGLE_LIMIT_DEG):
        raise ValueError(
            f"{name} must be a positive angle below {ANGLE_LIMIT_DEG:g} deg (at {ANGLE_LIMIT_DEG:g} deg a wheel or "
            f"the car moves sideways), got {value!r}"
        )


def _angles(name: str, max_deg: float, resolution: int, values_deg, symmetric: bool = True) -> np.ndarray:
    """An angle vector in rad from explicit degrees or from ±max (0..max when not symmetric)."""
    if values_deg is not None:
        values = np.atleast_1d(np.asarray(values_deg, dtype=float))
        if values.ndim != 1 or values.size < 2 or not np.all(np.abs(values) < ANGLE_LIMIT_DEG):
            raise ValueError(
                f"{name}_deg must be a vector of at least 2 angles in degrees, each within "
                f"+-{ANGLE_LIMIT_DEG:g} (exclusive), got {values_deg!r}"
            )
        return np.deg2rad(values)
    _check_angle_max(f"{name}_max_deg", max_deg)
    if int(resolution) != resolution or not 2 <= resolution <= MAX_RESOLUTION:
        raise ValueError(f"resolution must be an integer within 2..{MAX_RESOLUTION}, got {resolution!r}")
    return np.deg2rad(np.linspace(-max_deg if symmetric else 0.0, max_deg, int(resolution)))


def yaw_moment_diagram(
    car,
    speed: float = DIAGRAM_SPEED,
    steer_max_deg: float = DIAGRAM_STEER_MAX_DEG,
    slip_max_deg: float = DIAGRAM_SLIP_MAX_DEG,
    resolution: int = 41,
    steer_deg: ArrayLike | None = None,
    slip_deg: ArrayLike | None = None,
    *,
    include_aligning_moment: bool = False,
    options: ymd.Options | None = None,
) -> ymd.Diagram:
    """The yaw moment diagram of a car with tyre models at one speed, vectorised and compiled.

    Args:
      car: A `jaxlap.Car` with `tyre_front`/`tyre_rear`.
      speed: Speed of the car, m/s (≥ 5).
      steer_max_deg, slip_max_deg, resolution: Road-wheel steer and body-slip grids from −max to +max, deg.
      steer_deg, slip_deg: Explicit steer/slip vectors in degrees instead (asymmetric ranges allowed).
      include_aligning_moment: Add the tyres' aligning moments to N (Magic Formula tyres only).
      options: Fixed-point settings (`ymd.Options`); the defaults suit FSAE cars.

    Returns:
      A `ymd.Diagram`: ``.steer``, ``.slip`` (rad), ``.lat_acc`` (m/s²), ``.yaw_moment`` (N·m), ``.mu``,
      ``.converged`` (steer × slip), ``.max_lat_acc`` with ``.max_lat_acc_yaw_moment`` and ``.max_lat_acc_mu``,
      ``.limit_steer``/``.limit_slip`` and ``.derivatives["trim"]``/``["limit"]`` (dN_dbeta, dN_ddelta in N·m/rad,
      dAy_dbeta, dAy_ddelta in m/s² per rad; exact derivatives of the fixed point) with ``.trim_converged``.

    A limit point on the edge of the grid gets a warning (`limit_edge_warnings`), and so do a diagram of which less
    than half the points converged (`converged_share_warnings`) and angles beyond a tyre's tested slip angles
    (`tested_slip_warnings`).

    Raises:
      ValueError: speed below 5 m/s, a car without tyre models, or bad angle inputs.
    """
    inputs = _diagram_inputs(
        car, speed, steer_max_deg, slip_max_deg, resolution, steer_deg, slip_deg, include_aligning_moment, options
    )
    diagram = _traced.call("ymd", ymd.diagram, inputs, (), _diagram, sensitivity.one_point_compiler_options())
    notes = top_speed_warnings(car, speed) + limit_edge_warnings(diagram) + converged_share_warnings(diagram)
    for note in notes + tested_slip_warnings(car, diagram):
        warnings.warn(note, stacklevel=2)
    return diagram


def tested_slip_warnings(car, diagram: ymd.Diagram) -> list[str]:
    """A note where the diagram's angles reach beyond a Magic Formula model's tested slip angles (a .tir's
    ALPMIN..ALPMAX), judged by the body slip for the rear tyres and body slip plus steer for the front ones (their
    slip angles but for the yaw rate's small share): the forces there are the Magic Formula's extrapolation."""
    slip, steer = (float(np.max(np.abs(np.asarray(a)))) for a in (diagram.slip, diagram.steer))
    notes = []
    for axle, model, reach in (("front", car.tyre_front, slip + steer), ("rear", car.tyre_rear, slip)):
        if not isinstance(model, tyre.MagicFormula):
            continue
        limits = [abs(x) for x in tyre.tested_range(model, "ALP", "SLIP_ANGLE_RANGE") if x is not None]
        tested = min(limits, default=math.inf)
        if reach > tested:
            notes.append(
                f"the yaw moment diagram's angles (body slip up to {math.degrees(slip):.3g} deg, steer up to "
                f"{math.degrees(steer):.3g} deg) reach {axle} slip angles beyond the {axle} tyre model's tested ones "
                f"({model.name!r}: up to {math.degrees(tested):.3g} deg): the Magic Formula extrapolates there"
            )
    return notes


#: A diagram with fewer of its points converged gets a warning: its limit and limit derivatives are those of the few
#: converged points.
MIN_CONVERGED_SHARE = 0.5


def converged_share_warnings(diagram: ymd.Diagram) -> list[str]:
    """A note where less than `MIN_CONVERGED_SHARE` of the diagram's points reached a steady state."""
    share = float(np.mean(np.asarray(diagram.converged)))
    if share >= MIN_CONVERGED_SHARE:
        return []
    return [
        f"only {100 * share:.1f} % of the yaw moment diagram's points reached a steady state: its limit and limit "
        "derivatives are those of the converged points alone, and the car may not be what it is meant to be (check "
        "the chassis values)"
    ]


def top_speed_warnings(car, speed: float) -> list[str]:
    """A note where a diagram's speed (m/s) is above the car's rev-limited top speed: a state it never reaches
    (km/h typed for m/s, say)."""
    top = float(solver.rev_limited_top_speed(jax.tree.map(np.asarray, car.vehicle)))
    if not speed > top:
        return []
    return [
        f"speed {speed:g} m/s is above the car's rev-limited top speed, {top:.3g} m/s: the diagram is of a state "
        f"the car never reaches; speeds are in m/s ({speed:g} km/h is {speed / 3.6:.3g} m/s)"
    ]


def limit_edge_warnings(diagram: ymd.Diagram) -> list[str]:
    """A note where the diagram's limit point (its converged point of largest Ay) lies on the edge of its steer or
    body-slip grid: the car's limit may lie beyond, and the limit derivatives are those of the edge point."""
    edges = []
    for name, angles, k in (
        ("steer", diagram.steer, diagram.limit_index[0]),
        ("body slip", diagram.slip, diagram.limit_index[1]),
    ):
        angles, k = np.asarray(angles, float), int(k)
        if k in (0, angles.size - 1):
            edges.append(f"{name} {math.degrees(angles[k]):.2f} deg, the {'first' if k == 0 else 'last'} of its grid")
    if not edges:
        return []
    return [
        f"the yaw moment diagram's limit point (largest Ay, {float(diagram.max_lat_acc):.2f} m/s^2) lies on the edge "
        f"of its grid, at {' and '.join(edges)}: the car's limit may lie beyond it, and the limit derivatives are "
        "those of the edge point; widen the steer / body-slip range (angles in degrees)"
    ]


def _diagram_inputs(
    car, speed, steer_max_deg, slip_max_deg, resolution, steer_deg, slip_deg, include_aligning_moment, options
) -> tuple[ymd.Chassis, Array, Array, Array, ymd.Options]:
    """The checked (chassis, speed, steer, slip, options) of `yaw_moment_diagram` (angles in rad)."""
    _check_speeds(speed)
    chassis = four_wheel(car)
    dtype = _dtype(car)
    steer = jnp.asarray(_angles("steer", steer_max_deg, resolution, steer_deg), dtype)
    slip = jnp.asarray(_angles("slip", slip_max_deg, resolution, slip_deg), dtype)
    options = (options or ymd.Options())._replace(include_aligning_moment=include_aligning_moment)
    return chassis, jnp.asarray(speed, dtype), steer, slip, options


def diagram_outputs(car, speed: float, **diagram_options) -> dict[str, Array]:
    """The sweepable numbers of `yaw_moment_diagram(car, speed, **diagram_options)`: ``max_lat_acc`` (m/s²) and
    ``trim_dN_dbeta`` (the yaw stability derivative dN/dβ at δ = β = 0, N·m/rad), each NaN where its fixed point
    did not converge (no converged grid point; no steady state at trim).

    Traceable in the car's leaves (jit, vmap); `speed` and the options are concrete and checked as there.
    """
    diagram = _diagram(*_diagram_inputs(car, speed, **filled_options(yaw_moment_diagram, diagram_options, skip=2)))
    return {
        "max_lat_acc": jnp.where(diagram.converged[diagram.limit_index], diagram.max_lat_acc, jnp.nan),
        "trim_dN_dbeta": jnp.where(diagram.trim_converged, diagram.derivatives["trim"]["dN_dbeta"], jnp.nan),
    }


def _steady_grids(steer_max_deg: float, slip_max_deg: float, step_deg: float, dtype) -> tuple[Array, Array]:
    """The original tool's grids: steer 0..max and slip ±max, spaced by at most ``step_deg`` (rad)."""
    _check_angle_max("steer_max_deg", steer_max_deg)
    _check_angle_max("slip_max_deg", slip_max_deg)
    if not (math.isfinite(step_deg) and step_deg > 0):
        raise ValueError(f"step_deg must be a positive angle in degrees, got {step_deg!r}")
    steer = np.linspace(0.0, steer_max_deg, math.ceil(steer_max_deg / step_deg) + 1)
    slip = np.linspace(-slip_max_deg, slip_max_deg, math.ceil(2 * slip_max_deg / step_deg) + 1)
    return jnp.asarray(np.deg2rad(steer), dtype), jnp.asarray(np.deg2rad(slip), dtype)


def _steady_state_mu(car, speeds, weighting_speed, angles_deg, narrow_steer: bool, options) -> ymd.SteadyMu:
    """The one evaluation behind `steady_mu` and `steady_mu_state`; `angles_deg` = (steer max, slip max, step)."""
    dtype = _dtype(car)
    steer, slip = _steady_grids(*angles_deg, dtype)
    args = (four_wheel(car), jnp.asarray(speeds, dtype), jnp.asarray(weighting_speed, dtype), steer, slip)
    args += (options or ymd.Options(),)
    plain = functools.partial(ymd.steady_mu, narrow_steer=narrow_steer)
    compiled = functools.partial(_steady_mu, narrow_steer=narrow_steer)
    return _traced.call("steady_mu", plain, args, (narrow_steer,), compiled, sensitivity.one_point_compiler_options())


def _check_steady_speeds(speeds, weighting_speed) -> None:
    """ValueError for a bad speed or weighting speed; a warning where the weighting speed lies outside the speeds
    solved: the weights then grow towards the nearest end instead of peaking (km/h typed for m/s, say)."""
    _check_speeds(speeds)
    if not (math.isfinite(weighting_speed) and weighting_speed > 0):
        raise ValueError(f"weighting_speed must be a positive speed in m/s, got {weighting_speed!r}")
    low, high = float(np.min(speeds)), float(np.max(speeds))
    if not low <= weighting_speed <= high:
        warnings.warn(
            f"weighting_speed {weighting_speed:g} m/s lies outside the speeds solved ({low:g}..{high:g} m/s): the "
            "speed weights then grow towards the nearest speed instead of peaking at it; speeds are in m/s "
            f"({weighting_speed:g} km/h is {weighting_speed / 3.6:.3g} m/s)",
            UserWarning,
            stacklevel=3,
        )


def steady_mu(
    car,
    speeds: ArrayLike = DEFAULT_SPEEDS,
    weighting_speed: float = 16.0,
    *,
    steer_max_deg: float = STEADY_MU_STEER_MAX_DEG,
    slip_max_deg: float = STEADY_MU_SLIP_MAX_DEG,
    step_deg: float = STEADY_MU_STEP_DEG,
    narrow_steer: bool = False,
    options: ymd.Options | None = None,
) -> ymd.SteadyMu:
    """The steady-state friction coefficient the point-mass lap uses in place of the workbook μ.

    At each speed: the largest μ = m·Ay/ΣFz of a zero-yaw-moment steady state over steer 0..``steer_max_deg``
    and body slip ±``slip_max_deg`` (``step_deg`` apart); then the average weighted by v_w/max(|v − v_w|, 1),
    which peaks at ``weighting_speed`` (m/s). ``narrow_steer`` searches the original QFSAE tool's steer window
    instead, which narrows from one speed to the next (a speed-up there, none here: every column is computed
    anyway). Use it only to reproduce that tool's numbers: the window moves at most two steps per speed, so it
    lags the best steer and its μ depends on ``step_deg`` (the bundled car: 1.377, 1.411, 1.441 at 0.5, 1, 2°;
    searching every column, 1.450, 1.450, 1.449).

    Args:
      car: A `jaxlap.Car` with tyre models.
      speeds: The speeds of the steady states, m/s, each >= 5 (default 9, 12, ..., 36).
      weighting_speed: The speed the weights peak at, m/s.
      steer_max_deg, slip_max_deg, step_deg: The road-wheel steer searched (0..steer_max_deg), the body slip
        (±slip_max_deg) and their step, degrees (defaults 20, 15 and 1: the original tool's).
      narrow_steer: Search the original tool's narrowing steer window (above).
      options: The lateral-acceleration fixed point's settings (`ymd.Options`; None: its defaults).

    Returns:
      A `ymd.SteadyMu`: ``.mu`` (the weighted value), ``.speeds`` (m/s), ``.mu_per_speed``, ``.found`` (a
      zero-yaw-moment state existed; a speed without one has weight 0), and the steer, slip, Ay and corner loads
      of each speed's best state. Speeds without a state, best states at the largest steer and corner loads
      above a tyre model's tested ones give warnings (`steady_state_warnings`).

    Raises:
      ValueError: a speed below 5 m/s, a car without tyre models, bad angles, or no zero-yaw-moment state at
        any speed (widen the steer or slip range).
    """
    _check_steady_speeds(speeds, weighting_speed)
    result = _steady_state_mu(
        car, speeds, weighting_speed, (steer_max_deg, slip_max_deg, step_deg), narrow_steer, options
    )
    if not bool(jnp.any(result.found)):
        raise ValueError(
            f"no zero-yaw-moment state with grip (mu > 0) at any speed within steer 0..{steer_max_deg:g} deg and "
            f"body slip ±{slip_max_deg:g} deg: check the tyre data (signs, scalings such as LMUY) and the chassis "
            "(track widths, mass, CG height, roll centres), or widen steer_max_deg / slip_max_deg"
        )
    for note in steady_state_warnings(car, result, steer_max_deg):
        warnings.warn(note, stacklevel=2)
    return result


def steady_mu_state(
    car,
    speeds: ArrayLike = DEFAULT_SPEEDS,
    weighting_speed: ArrayLike = 16.0,
    *,
    steer_max_deg: float = STEADY_MU_STEER_MAX_DEG,
    slip_max_deg: float = STEADY_MU_SLIP_MAX_DEG,
    step_deg: float = STEADY_MU_STEP_DEG,
    narrow_steer: bool = False,
    options: ymd.Options | None = None,
) -> ymd.SteadyMu:
    """`steady_mu(...)` as a pure function: jit-able, vmap-able and differentiable w.r.t. the car's leaves.

    Speeds given as concrete numbers are checked (≥ 5 m/s); traced speeds are not. Its ``.mu`` is 0 when no
    speed found a zero-yaw-moment state (`steady_mu` raises instead).
    """
    if not isinstance(speeds, jax.core.Tracer):
        _check_speeds(speeds)
    return _steady_state_mu(
        car, speeds, weighting_speed, (steer_max_deg, slip_max_deg, step_deg), narrow_steer, options
    )


def steady_mu_output(car, **steady_mu_options) -> Array:
    """`steady_mu(car, **steady_mu_options).mu` (-) for sweeps: NaN instead of an error where no speed found a
    zero-yaw-moment state. Traceable in the car's leaves; the options are concrete and checked as there."""
    o = filled_options(steady_mu, steady_mu_options, skip=1)
    _check_steady_speeds(o["speeds"], o["weighting_speed"])
    angles = (o["steer_max_deg"], o["slip_max_deg"], o["step_deg"])
    result = _steady_state_mu(car, o["speeds"], o["weighting_speed"], angles, o["narrow_steer"], o["options"])
    return jnp.where(jnp.any(result.found), result.mu, jnp.nan)


DERIVATIVE_UNITS = {"dN_dbeta": "N*m/rad", "dN_ddelta": "N*m/rad", "dAy_dbeta": "m/s^2/rad", "dAy_ddelta": "m/s^2/rad"}


def diagram_summary(diagram: ymd.Diagram, steady: ymd.SteadyMu | None = None) -> dict:
    """Plain numbers of a diagram (and a steady μ, None where there is none) for printing and JSON: limit point,
    derivatives with their units, SI/deg; the steady μ's outer corner loads per speed as [front, rear], N."""
    out = {
        "speed_m_s": float(diagram.speed),
        "converged_fraction": float(jnp.mean(diagram.converged)),
        "limit": {
            "lat_acc_m_s2": float(diagram.max_lat_acc),
            "yaw_moment_N_m": float(diagram.max_lat_acc_yaw_moment),
            "mu": float(diagram.max_lat_acc_mu),
            "steer_deg": math.degrees(float(diagram.limit_steer)),
            "slip_deg": math.degrees(float(diagram.limit_slip)),
        },
        "derivatives": {
            where: {name: float(value) for name, value in values.items()}
            for where, values in diagram.derivatives.items()
        },
        "derivative_units": DERIVATIVE_UNITS,
    }
    out["steady_mu"] = (
        None
        if steady is None
        else {
            "mu": float(steady.mu),
            "speeds_m_s": np.asarray(steady.speeds).tolist(),
            "mu_per_speed": np.asarray(steady.mu_per_speed).tolist(),
            "found": np.asarray(steady.found).tolist(),
            "outer_corner_load_N": np.max(np.asarray(steady.wheel_loads), axis=-1).tolist(),  # [front, rear]
        }
    )
    return out


def format_summary(summary: dict) -> str:
    """Human-readable lines of `diagram_summary`."""
    limit = summary["limit"]
    units = summary["derivative_units"]
    lines = [
        f"yaw moment diagram at {summary['speed_m_s']:g} m/s ({100 * summary['converged_fraction']:.1f} % of "
        "the points converged)",
        f"  limit: Ay {limit['lat_acc_m_s2']:.3f} m/s^2, N {limit['yaw_moment_N_m']:.1f} N*m, mu {limit['mu']:.4f}"
        f" at steer {limit['steer_deg']:.2f} deg, body slip {limit['slip_deg']:.2f} deg",
    ]
    for where, values in summary["derivatives"].items():
        terms = ", ".join(f"{name} {value:.4g} {units[name]}" for name, value in values.items())
        lines.append(f"  {where} derivatives: {terms}")
    lines.append(
        "    (ISO 8855; beta body slip, delta road-wheel steer; each diagram point is in steady state, its yaw rate "
        "Ay/V, so dN_ddelta includes the yaw damping of the Ay the steer adds; a stable car has dN_dbeta > 0 at trim)"
    )
    steady = summary["steady_mu"]
    if steady is None:
        lines.append("  steady mu: none (no zero-yaw-moment state with grip at any speed)")
    else:
        per_speed = ", ".join(f"{v:g}: {m:.4f}" for v, m in zip(steady["speeds_m_s"], steady["mu_per_speed"]))
        lines.append(f"  steady mu {steady['mu']:.4f} (per speed, m/s: {per_speed})")
        loads = ", ".join(
            f"{v:g}: {f:.0f}/{r:.0f}" for v, (f, r) in zip(steady["speeds_m_s"], steady["outer_corner_load_N"])
        )
        lines.append(f"  outer corner loads there, front/rear N (per speed, m/s: {loads})")
    return "\n".join(lines)


def write_diagram(diagram: ymd.Diagram, summary: dict, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """The diagram's matrices as CSV (rows = steer, columns = slip, degrees in the headers) and the summary as
    JSON (``ymd.json``, with the matrices in SI units)."""
    out = output_folder(out_dir)
    steer_deg, slip_deg = np.rad2deg(np.asarray(diagram.steer)), np.rad2deg(np.asarray(diagram.slip))
    paths = []
    for name, unit in (("lat_acc", "m/s^2"), ("yaw_moment", "N*m"), ("mu", "-"), ("converged", "bool")):
        values = np.asarray(getattr(diagram, name), dtype=float)
        path = out / f"ymd_{name}.csv"
        header = f"steer_deg \\ slip_deg ({name} [{unit}])," + ",".join(f"{b:g}" for b in slip_deg)
        rows = [f"{d:g}," + ",".join(f"{v:.9g}" for v in row) for d, row in zip(steer_deg, values)]
        path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
        paths.append(path)
    document = summary | {
        "steer_rad": np.asarray(diagram.steer).tolist(),
        "slip_rad": np.asarray(diagram.slip).tolist(),
        **{f"{name}": np.asarray(getattr(diagram, name)).tolist() for name in ("lat_acc", "yaw_moment", "mu")},
        "converged": np.asarray(diagram.converged).tolist(),
        "units": {"lat_acc": "m/s^2", "yaw_moment": "N*m", "mu": "-", "steer_rad": "rad", "slip_rad": "rad"},
    }
    path = out / "ymd.json"
    path.write_text(json.dumps(document, indent=1), encoding="utf-8")
    return [*paths, path]
