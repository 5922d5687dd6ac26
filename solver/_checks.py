"""Run-time validity checks on the solver's inputs (inside jit, via `equinox.error_if`)."""

import dataclasses

import equinox as eqx
import jax.numpy as jnp

from ._track import Track
from ._vehicle import Vehicle

# (field, predicate on the value, message). Messages name the parameter and its valid range.
VEHICLE_RULES = (
    ("mass", lambda x: x > 0, "mass must be > 0 kg"),
    ("tyre_radius", lambda x: x > 0, "tyre_radius must be > 0 m"),
    ("front_mass_fraction", lambda x: (x >= 0) & (x <= 1), "front_mass_fraction must be within 0..1"),
    ("front_aero_fraction", lambda x: (x >= 0) & (x <= 1), "front_aero_fraction must be within 0..1"),
    ("mu_x", lambda x: x >= 0, "mu_x must be >= 0"),
    ("mu_y", lambda x: x >= 0, "mu_y must be >= 0"),
    ("air_density", lambda x: x >= 0, "air_density must be >= 0 kg/m^3"),
    ("frontal_area", lambda x: x >= 0, "frontal_area must be >= 0 m^2"),
    ("power_factor", lambda x: x >= 0, "power_factor must be >= 0"),
    ("grip_factor", lambda x: x >= 0, "grip_factor must be >= 0"),
    ("primary_drive", lambda x: x > 0, "primary_drive must be > 0"),
    ("final_drive", lambda x: x > 0, "final_drive must be > 0"),
    ("gear_ratios", lambda x: x > 0, "gear_ratios must all be > 0"),
    ("primary_efficiency", lambda x: (x > 0) & (x <= 1), "primary_efficiency must be within (0, 1]"),
    ("final_efficiency", lambda x: (x > 0) & (x <= 1), "final_efficiency must be within (0, 1]"),
    ("gearbox_efficiency", lambda x: (x > 0) & (x <= 1), "gearbox_efficiency must be within (0, 1]"),
    ("engine_torque", lambda x: x >= 0, "engine_torque must be >= 0 N*m"),
)


def _violations(vehicle: Vehicle):
    """(violated, message) for every check: each numeric field finite, then each range rule."""
    for field in dataclasses.fields(vehicle):
        if not field.metadata.get("static", False):
            value = jnp.asarray(getattr(vehicle, field.name))
            yield ~jnp.all(jnp.isfinite(value)), f"Vehicle.{field.name} must be finite (got NaN/inf)"
    for name, rule, message in VEHICLE_RULES:
        yield ~jnp.all(rule(jnp.asarray(getattr(vehicle, name)))), f"Vehicle.{message}"


def vehicle_valid(vehicle: Vehicle) -> jnp.ndarray:
    """True when every leaf is finite and in its physical range (a boolean scalar, vmap-able)."""
    return ~jnp.any(jnp.stack([violated for violated, _ in _violations(vehicle)]))


def check_inputs(vehicle: Vehicle, track: Track) -> Vehicle:
    """Raise an `EquinoxRuntimeError` naming the first invalid input (works inside `eqx.filter_jit`)."""
    for violated, message in list(_violations(vehicle)):
        vehicle = eqx.error_if(vehicle, violated, message)
    return eqx.error_if(vehicle, ~jnp.all(track.dx > 0), "Track.dx must be > 0 m at every point")
