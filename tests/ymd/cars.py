"""Hand-built four-wheel test cars around the bundled FSAE tyre (MFeval's FSAE_Defaults.tir, MF 6.1)."""

import equinox as eqx
import jax
import jax.numpy as jnp

import tyre
import ymd
from jaxlap import examples

BASE = dict(
    mass=280.0,
    front_mass_fraction=0.47,
    wheelbase=1.53,
    cg_height=0.3,
    track_front=1.22,
    track_rear=1.18,
    roll_stiffness_front=20000.0,
    roll_stiffness_rear=17000.0,
    roll_centre_front=0.03,
    roll_centre_rear=0.05,
    cl=-3.0,
    front_aero_fraction=0.45,
    frontal_area=1.1,
    air_density=1.2,
    camber_front=-0.02,
    camber_rear=-0.01,
    camber_gain_front=0.6,
    camber_gain_rear=0.5,
    tyre_pressure_front=83e3,
    tyre_pressure_rear=83e3,
    tyre_grip_factor=0.75,
)


def fsae_tyre(**coefficients) -> tyre.MagicFormula:
    model = tyre.load_tir(examples.tyre)
    return tyre.replace(model, **coefficients) if coefficients else model


def chassis(model=None, grip_scaling="friction", **overrides) -> ymd.Chassis:
    model = fsae_tyre() if model is None else model
    numbers = {k: jnp.asarray(v, dtype=jnp.float64) for k, v in (BASE | overrides).items()}
    return ymd.Chassis(**numbers, tyre_front=model, tyre_rear=model, grip_scaling=grip_scaling)


def as_float32(tree):
    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float32) if eqx.is_inexact_array_like(x) else x, tree)
