"""Canonical parameter names: read and change a car's numbers by name (SI units, OpenLAP signs)."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import solver

from ._car import Car

PARAMETER_NAMES: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(solver.Vehicle) if not f.metadata.get("static", False)
)
VECTOR_PARAMETERS = ("gear_ratios", "engine_speed", "engine_torque")
_RULES = {name: (rule, message) for name, rule, message in solver.VEHICLE_RULES}


def params(car: Car) -> dict:
    """Every canonical parameter of `car` and its current value (SI units; vectors as arrays)."""
    return {name: getattr(car.vehicle, name) for name in PARAMETER_NAMES}


def _check_value(name: str, value):
    """Shape and (for concrete values) range checks of one parameter; returns the value as an array."""
    arr = jnp.asarray(value)
    if name in VECTOR_PARAMETERS:
        if arr.ndim != 1 or arr.shape[0] < 1:
            raise ValueError(f"parameter {name!r} must be a non-empty 1-D vector, got shape {arr.shape}")
    elif arr.ndim != 0 and not isinstance(value, jax.core.Tracer):
        raise ValueError(f"parameter {name!r} must be a scalar, got shape {arr.shape}")
    if isinstance(value, jax.core.Tracer):
        return arr
    concrete = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(concrete)):
        raise ValueError(f"parameter {name!r} must be finite, got {value!r}")
    if name in _RULES:
        rule, message = _RULES[name]
        if not bool(np.all(rule(concrete))):
            raise ValueError(f"{message}, got {name}={value!r}")
    if name == "engine_speed" and np.any(np.diff(concrete) <= 0):
        raise ValueError("parameter 'engine_speed' must be strictly increasing (rad/s)")
    return arr


def with_params(car: Car, **changes) -> Car:
    """A copy of `car` with parameters changed by canonical name (SI units, OpenLAP sign conventions).

    Works eagerly (values are range-checked, errors are `ValueError`) and inside `jit`/`vmap`/`grad` (traced
    values are not range-checked here; the solver flags or raises on them).

    Example: `with_params(car, mass=260.0, cl=-3.2, final_drive=3.1)`.

    Raises:
      ValueError: unknown name (the message lists the valid ones), wrong shape, or an out-of-range value.
    """
    unknown = sorted(set(changes) - set(PARAMETER_NAMES))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; valid names are: {', '.join(PARAMETER_NAMES)}")
    if not changes:
        return car
    names = list(changes)
    values = [_check_value(name, changes[name]) for name in names]
    if "engine_speed" in changes or "engine_torque" in changes:
        speed = changes.get("engine_speed", car.vehicle.engine_speed)
        torque = changes.get("engine_torque", car.vehicle.engine_torque)
        if jnp.shape(speed) != jnp.shape(torque):
            raise ValueError(
                f"engine_speed and engine_torque must have the same length, got {jnp.shape(speed)} and "
                f"{jnp.shape(torque)}"
            )
    return eqx.tree_at(lambda c: [getattr(c.vehicle, name) for name in names], car, values, is_leaf=lambda x: x is None)
