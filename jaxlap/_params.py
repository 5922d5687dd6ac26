"""Read and change a car's numbers by canonical name, with the parameter table's range checks.

Names are those of `jaxlap._parameters.PARAMETERS` (`mass`, `cl`, `gear_ratios`, ...), `tyre_pressure` for
both axles' pressures at once (`AXLE_PAIRS`), and Magic Formula coefficients of the tyre models:
`tyre_front.LMUY`, `tyre_rear.PKY1`, and `tyre.LMUY` for both axles at once.
"""

import dataclasses
import difflib
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import tyre

from ._car import Car, expect_input
from ._parameters import (
    ANY,
    AXLE_PAIRS,
    MULTIPLIER,
    PARAMETER_NAMES,
    POSITIVE,
    TABLE,
    TYRE_PRESSURE,
    VECTOR_PARAMETERS,
    Parameter,
)  # fmt: skip

AXLES = ("tyre_front", "tyre_rear")
BOTH_AXLES = "tyre"


def _split_tyre_name(name: str) -> tuple[tuple[str, ...], str] | None:
    """('tyre_front',), 'LMUY' for 'tyre_front.LMUY'; both axles for 'tyre.LMUY'; None for other names."""
    prefix, dot, key = name.partition(".")
    if not dot or prefix not in (*AXLES, BOTH_AXLES):
        return None
    return (AXLES if prefix == BOTH_AXLES else (prefix,)), key.upper()


def _tyre_values(model) -> dict:
    """The differentiable coefficients of a tyre model: .tir values of a `MagicFormula`, columns of a grid."""
    return model.params if isinstance(model, tyre.MagicFormula) else model.values


def parameter_info(name: str) -> Parameter:
    """The table entry of a canonical parameter (unit, range, help, category, typical step, effect).

    Tyre coefficients (`tyre_front.LMUY`, `tyre.PKY1`) get an entry of their own: SI units as in the `.tir`
    file after its [UNITS] conversion, any finite value (> 0 for `tyre.POSITIVE`, such as FNOMIN in N; NOMPRES
    and INFLPRES within the range of the tyre pressures), a typical step of 0.01 in those units (1 % of a scaling
    factor such as LMUY, which is about 1).

    Raises:
      ValueError: an unknown name (the message lists the valid ones).
    """
    if name in TABLE:
        return TABLE[name]
    if name in AXLE_PAIRS:
        return AXLE_PAIRS[name][0]
    split = _split_tyre_name(name)
    if split is None:
        close = difflib.get_close_matches(str(name).lower(), (*PARAMETER_NAMES, *AXLE_PAIRS), n=3)
        hint = f" (did you mean {' or '.join(map(repr, close))}?)" if close else ""
        pairs = ", ".join(f"{n} ({' and '.join(pair)})" for n, (_, pair) in AXLE_PAIRS.items())
        raise ValueError(
            f"unknown parameter {name!r}{hint}; valid names are: {', '.join(PARAMETER_NAMES)}; {pairs}; and tyre "
            "coefficients as tyre_front.NAME, tyre_rear.NAME or tyre.NAME (both axles)"
        )
    axles, key = split
    positive = key in tyre.POSITIVE
    if key in tyre.PRESSURE_COEFFICIENTS:  # a tyre pressure, Pa, like the car's own
        unit, value_range = "Pa", TYRE_PRESSURE
    elif key in tyre.FRICTION_SCALES:  # a multiplier, like the grip factors
        unit, value_range = "-", MULTIPLIER
    else:
        unit, value_range = (tyre.POSITIVE[key][1], POSITIVE) if positive else ("SI", ANY)
    return Parameter(
        name=name,
        unit=unit,
        range=value_range,
        help=f"Magic Formula coefficient {key} of the {' and '.join(a.removeprefix('tyre_') for a in axles)} tyre",
        category="Tyre model",
        typical_step=0.01,
        effect="tyre model",
    )


def params(car: Car) -> dict:
    """Every canonical parameter of `car` and its value (SI units; vectors as arrays), then the coefficients of
    its tyre models as `tyre_front.NAME` and `tyre_rear.NAME`."""
    values = {name: getattr(car, name) for name in PARAMETER_NAMES}
    for axle in AXLES:
        model = getattr(car, axle)
        if model is not None:
            values |= {f"{axle}.{key}": value for key, value in _tyre_values(model).items()}
    return values


def param_value(car: Car, name: str):
    """The value of one parameter of `car` by canonical name (SI units; vectors as arrays). `tyre_pressure` and
    `tyre.NAME` are the value both axles share.

    Raises:
      ValueError: an unknown name, a tyre coefficient of a car without tyre models or of a model without it, or
        `tyre_pressure` or `tyre.NAME` where the axles' values differ.
    """
    parameter_info(name)  # a ValueError listing the valid names
    if name in AXLE_PAIRS:
        pair = AXLE_PAIRS[name][1]
        return _shared_value(name, dict(zip(("front", "rear"), (getattr(car, n) for n in pair))), pair)
    split = _split_tyre_name(name)
    if split is None:
        return getattr(car, name)
    axles, key = split
    values = {a.removeprefix("tyre_"): _tyre_values(_tyre_model(car, name, a, key))[key] for a in axles}
    return _shared_value(name, values, [f"{a}.{key}" for a in AXLES])


def _numbers_set(name: str) -> tuple[str, ...]:
    """The per-axle numbers a parameter name sets: both axles' for `tyre_pressure` and `tyre.NAME`, else its own."""
    if name in AXLE_PAIRS:
        return AXLE_PAIRS[name][1]
    split = _split_tyre_name(name)
    return (name,) if split is None else tuple(f"{axle}.{split[1]}" for axle in split[0])


def check_disjoint(names, what: str = "parameters") -> None:
    """A ValueError where two of `names` set the same number (`tyre.LMUY` beside `tyre_front.LMUY`, `tyre_pressure`
    beside `tyre_pressure_rear`): the later would overwrite the earlier, or a derivative count it twice."""
    first: dict[str, str] = {}
    for name in names:
        for number in _numbers_set(name):
            if first.setdefault(number, name) != name:
                raise ValueError(
                    f"{what} {first[number]!r} and {name!r} both set {number} (a name for both axles sets each "
                    "axle's); give one of them"
                )


def _shared_value(name: str, values: dict, names):
    """The value both axles share (`values`: axle -> value), or a ValueError naming the per-axle `names`."""
    first = next(iter(values.values()))
    if any(not np.array_equal(np.asarray(v), np.asarray(first)) for v in values.values()):
        shown = ", ".join(f"{axle} {float(np.asarray(v)):g}" for axle, v in values.items())
        raise ValueError(f"parameter {name!r}: the axles' values differ ({shown}); use {' and '.join(names)}")
    return first


def range_message(name: str, value) -> str:
    """The one message for an out-of-range value, used by the reader, `with_params`, `--set` and `simulate`; a
    value that is no finite number (inf, or NaN from a blank) says so."""
    values = np.asarray(value, dtype=float)
    shown = np.vectorize(lambda x: float(f"{x:.6g}"))(values).tolist()  # 6 digits: -0.261799, not -0.2617993877991494
    expected = parameter_info(name).expected()
    if not np.all(np.isfinite(values)) and not expected.startswith("a finite number"):
        expected = f"a finite number, {expected}"
    return f"parameter {name!r} must be {expected}, got {shown!r}"


def unusual_value_note(info: Parameter, value: float) -> str | None:
    """Why a value (SI) of a parameter is most likely a unit mistake (or a sign mistake, as the span's `why` says),
    outside its entry's `usual` span of race cars (280 m of CG height, given in mm), or None; the reader and
    `with_params` warn with it."""
    if info.usual is None or info.usual.contains(np.asarray(value)):
        return None
    unit = "" if info.unit == "-" else f" {info.unit}"
    return (
        f"{float(value):g}{unit} is outside {info.usual.low:g}..{info.usual.high:g}{unit}, the usual span of race "
        f"cars; {info.usual.why or 'check the unit'}"
    )


def gear_order_note(ratios) -> str | None:
    """Why gear ratios (1st gear first) are most likely out of order, or None: each gear should be taller (a
    smaller ratio) than the one before it."""
    ratios = np.atleast_1d(np.asarray(ratios, float))
    rising = np.flatnonzero(np.diff(ratios) >= 0)
    if rising.size == 0:
        return None
    k = int(rising[0])
    return (
        f"gear {k + 2} ({ratios[k + 1]:g}) is not taller than gear {k + 1} ({ratios[k]:g}): gear ratios fall from "
        "1st to top gear; the lap takes the best gear at each speed, but the gear channel, the shift points and the "
        "straight-line test follow the order given"
    )


def as_leaf(value) -> jnp.ndarray:
    """A parameter value as a car leaf: a float array of the default float type, never weakly typed (so a value
    set by name compiles like the value read from a workbook). `device_put`: `jnp.asarray` would compile a
    copy for every new shape."""
    return jax.device_put(np.asarray(value, dtype=float))


def _check_value(name: str, value):
    """Shape and (for concrete values) range checks of one parameter; returns the value as an array."""
    info = parameter_info(name)
    if isinstance(value, jax.core.Tracer):
        return value
    if np.asarray(value).dtype.kind not in "iuf":  # text ("280", "RIGHT"), None, a bool
        unit = "" if info.unit == "-" else f" in {info.unit}"
        raise ValueError(f"parameter {name!r} must be a number{unit}, got {value!r}")
    arr = np.asarray(value, dtype=float)
    if name in VECTOR_PARAMETERS:
        arr = np.atleast_1d(arr)  # a scalar is a one-element vector (a one-gear car)
        if arr.ndim != 1 or arr.shape[0] < 1:
            raise ValueError(f"parameter {name!r} must be a number or a non-empty 1-D vector, got shape {arr.shape}")
    elif arr.ndim != 0:
        raise ValueError(f"parameter {name!r} must be a scalar, got shape {arr.shape}")
    if not np.all(info.range.contains(arr)):
        raise ValueError(range_message(name, value))
    if arr.ndim == 0:
        note = unusual_value_note(info, arr)
    else:
        note = gear_order_note(arr) if name == "gear_ratios" else None
    if note:
        warnings.warn(f"parameter {name!r}: {note}", stacklevel=3)
    if name == "engine_speed" and np.any(np.diff(arr) <= 0):
        k = int(np.flatnonzero(np.diff(arr) <= 0)[0])
        raise ValueError(
            f"parameter 'engine_speed' must be strictly increasing (rad/s): point {k + 2} ({arr[k + 1]:.6g}) is not "
            f"above point {k + 1} ({arr[k]:.6g})"
        )
    return as_leaf(arr)


def _tyre_model(car: Car, name: str, axle: str, key: str):
    """The `axle` tyre model of `car`, which must hold the coefficient `key` of parameter `name`."""
    model = getattr(car, axle)
    if model is None:
        raise ValueError(f"parameter {name!r}: this car has no tyre models (plain OpenLAP car)")
    if key not in _tyre_values(model):
        raise ValueError(f"parameter {name!r}: the {axle} model has no coefficient {key!r}")
    return model


def _replace_tyre(car: Car, name: str, axle: str, key: str, value) -> Car:
    """The car with coefficient `key` of its `axle` tyre model set: through `tyre.replace` for a Magic Formula
    model (its unit and sign warnings, as a .tir file gets), a column of a coefficient grid as given."""
    model = _tyre_model(car, name, axle, key)
    if isinstance(model, tyre.MagicFormula):
        model = tyre.replace(model, **{key: value})
    else:
        model = dataclasses.replace(model, values={**model.values, key: value})
    return dataclasses.replace(car, **{axle: model})


def with_params(car: Car, **changes) -> Car:
    """A copy of `car` with parameters changed by canonical name (SI units, OpenLAP sign conventions).

    Works eagerly (values are range-checked, errors are `ValueError`) and inside `jit`/`vmap`/`grad` (traced
    values are checked by the compiled lap, which returns `LapStatus.parameter_out_of_range`).

    Example: `with_params(car, mass=260.0, cl=-3.2, final_drive=3.1)`; `with_params(car, tyre_pressure=90e3)`
    for the pressure of all four tyres, `with_params(car, **{"tyre.LMUY": 0.9})` for a tyre coefficient of both
    axles.

    Raises:
      ValueError: unknown name (the message lists the valid ones), wrong shape, an out-of-range value, or two
        names that set the same number (`check_disjoint`).
    """
    expect_input("jaxlap.with_params", "car", car, Car, "jaxlap.load_vehicle")
    check_disjoint(changes)
    plain = {}
    for name, value in changes.items():
        value = _check_value(name, value)
        split = _split_tyre_name(name)
        if name in AXLE_PAIRS:
            plain |= dict.fromkeys(AXLE_PAIRS[name][1], value)
            continue
        if split is None:
            plain[name] = value
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for axle in split[0]:
                car = _replace_tyre(car, name, axle, split[1], value)
        for note in dict.fromkeys(str(w.message).partition(": ")[2] for w in caught):  # once for both axles
            warnings.warn(f"parameter {name!r}: {note}", stacklevel=2)
    if plain:
        speed = plain.get("engine_speed", car.engine_speed)
        torque = plain.get("engine_torque", car.engine_torque)
        if jnp.shape(speed) != jnp.shape(torque):
            raise ValueError(
                f"engine_speed and engine_torque must have the same length, got {jnp.shape(speed)} and "
                f"{jnp.shape(torque)}"
            )
        names = list(plain)
        car = eqx.tree_at(lambda c: [getattr(c, n) for n in names], car, [plain[n] for n in names])
    return car


def _bounds(lengths: tuple[int, ...]):
    """Per element of the parameters laid end to end (`lengths` values each, in `PARAMETER_NAMES` order): the
    parameter's index, its lower and upper bounds (+-inf if none) and whether each bound is open (NumPy)."""
    ranges = [TABLE[n].range for n in PARAMETER_NAMES]
    owner = np.repeat(np.arange(len(ranges)), lengths)

    def per_element(values):
        return np.asarray(values)[owner]

    low = per_element([-np.inf if r.low is None else r.low for r in ranges])
    high = per_element([np.inf if r.high is None else r.high for r in ranges])
    return owner, low, high, per_element([r.open_low for r in ranges]), per_element([r.open_high for r in ranges])


def parameter_violation(car: Car) -> jnp.ndarray:
    """Index into `PARAMETER_NAMES` of the first parameter outside its range, or -1 (traceable; vmap-able).

    All parameters are checked at once, as one vector (one XLA kernel instead of one per parameter).
    """
    values = [jnp.ravel(jnp.asarray(getattr(car, n))) for n in PARAMETER_NAMES]
    x = jnp.concatenate(values)
    owner, low, high, open_low, open_high = _bounds(tuple(v.shape[0] for v in values))
    low, high = jnp.asarray(low, x.dtype), jnp.asarray(high, x.dtype)
    ok = jnp.isfinite(x) & jnp.where(open_low, x > low, x >= low) & jnp.where(open_high, x < high, x <= high)
    first = jnp.where(jnp.all(ok), len(PARAMETER_NAMES), jnp.asarray(owner)[jnp.argmin(ok)])
    speed_index = PARAMETER_NAMES.index("engine_speed")
    first = jnp.where(jnp.any(jnp.diff(car.engine_speed) <= 0), jnp.minimum(first, speed_index), first)
    return jnp.where(first < len(PARAMETER_NAMES), first, -1)
