"""The four-wheel model's input: mass, geometry, roll stiffness, aero and one tyre model per axle (SI units)."""

from __future__ import annotations

from typing import Literal

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

import tyre

from ._numerics import G

TyreModel = tyre.MagicFormula | tyre.CoefficientGrid
GripScaling = Literal["force", "friction"]
Scalar = Float[ArrayLike, ""]


def evaluation_tyre(model: TyreModel) -> TyreModel:
    """The right-hand tyre without its labels (`tyre.without_labels`), after checking that it is a tyre model."""
    if not isinstance(model, (tyre.MagicFormula, tyre.CoefficientGrid)):
        kinds = "a tyre.MagicFormula or a tyre.CoefficientGrid"
        raise ValueError(f"ymd.Chassis: a tyre must be {kinds}, got {type(model)}")
    return tyre.without_labels(model)


class Chassis(eqx.Module):
    """A car for the four-wheel steady-state model (ISO 8855 axes: x forward, y left, z up; SI units).

    Attributes:
      mass: Total mass, kg (all sprung: the roll moment acts on the whole mass).
      front_mass_fraction: Share of the weight on the front axle, 0..1.
      wheelbase: m.
      cg_height: Centre of gravity height, m.
      track_front, track_rear: Track widths, m.
      roll_stiffness_front, roll_stiffness_rear: Roll stiffness per axle, N·m/rad.
      roll_centre_front, roll_centre_rear: Roll centre heights, m (0 = on the ground).
      cl: Lift coefficient times its scale, - (negative = downforce, OpenLAP's sign).
      front_aero_fraction: Front axle share of the downforce, 0..1.
      frontal_area: Reference area of `cl`, m².
      air_density: kg/m³.
      camber_front, camber_rear: Static camber, rad (negative = top of the wheel inward).
      camber_gain_front, camber_gain_rear: Camber change relative to the road per unit body roll, rad/rad
        (positive = the wheel leans with the body, so the outside wheel gains positive camber; 1 = a wheel rigidly
        fixed to the body, 0 = camber held at its static value).
      tyre_pressure_front, tyre_pressure_rear: Inflation pressure of each axle's tyres, Pa.
      tyre_grip_factor: Scales the tyre data (rig belt to road), -; how depends on `grip_scaling`.
      tyre_front, tyre_rear: The tyre of each axle (`tyre.MagicFormula` or `tyre.CoefficientGrid`), kept as the
        right-hand tyre (`tyre.right_hand`); the left tyres are its mirror image. A model labelled TYRESIDE 'LEFT'
        is data measured on a left tyre, so it is mirrored for the right wheels; any other is right-hand data.
      grip_scaling: ``"friction"`` (default) scales only the friction (`tyre.scale_grip`: the cornering
        stiffness is unchanged); ``"force"`` scales the lateral force, hence μ and the cornering stiffness (the
        original QFSAE tool's ``lateralForce``).
    """

    mass: Scalar
    front_mass_fraction: Scalar
    wheelbase: Scalar
    cg_height: Scalar
    track_front: Scalar
    track_rear: Scalar
    roll_stiffness_front: Scalar
    roll_stiffness_rear: Scalar
    roll_centre_front: Scalar
    roll_centre_rear: Scalar
    cl: Scalar
    front_aero_fraction: Scalar
    frontal_area: Scalar
    air_density: Scalar
    camber_front: Scalar
    camber_rear: Scalar
    camber_gain_front: Scalar
    camber_gain_rear: Scalar
    tyre_pressure_front: Scalar
    tyre_pressure_rear: Scalar
    tyre_grip_factor: Scalar
    tyre_front: TyreModel = eqx.field(converter=evaluation_tyre)
    tyre_rear: TyreModel = eqx.field(converter=evaluation_tyre)
    grip_scaling: GripScaling = eqx.field(static=True, default="friction")

    def __check_init__(self):
        if self.grip_scaling not in ("force", "friction"):
            raise ValueError(f"ymd.Chassis.grip_scaling must be 'force' or 'friction', got {self.grip_scaling!r}")


class Axles(eqx.Module):
    """Both axles as the corner model sees them, each field of shape (2,) = (front, rear) (ISO axes, SI units).

    Attributes:
      x: Longitudinal position of the axle from the CG, m (front > 0).
      track: Track width, m.
      static_load: Axle load at zero lateral acceleration (weight share plus downforce share), N.
      transfer_per_acc: Lateral load transfer per unit lateral acceleration, N per m/s² (to the right tyre for
        Ay > 0).
      camber: Static camber, rad (negative = top inward).
      camber_gain: Camber change per unit roll, rad/rad (see `Chassis`).
      pressure: Tyre inflation pressure, Pa.
      force_factor: Multiplier on the tyre forces (the grip factor in ``"force"`` mode, else 1).
      tyres: The right-hand tyre of each axle (front, rear), the grip factor applied in ``"friction"`` mode.
    """

    x: Array
    track: Array
    static_load: Array
    transfer_per_acc: Array
    camber: Array
    camber_gain: Array
    pressure: Array
    force_factor: Array
    tyres: tuple[TyreModel, TyreModel]


def downforce(chassis: Chassis, speed: Scalar) -> Scalar:
    """Aerodynamic downforce at ``speed`` (m/s), N (positive = pushing the car down)."""
    return -0.5 * chassis.air_density * chassis.cl * chassis.frontal_area * speed**2


def static_loads(chassis: Chassis, speed: Scalar, xp=jnp) -> Array:
    """Axle loads (front, rear) at zero lateral acceleration, N: weight share plus downforce share at ``speed``
    (m/s); `xp` is `jax.numpy` or, for a chassis of host arrays, NumPy (nothing to compile)."""
    c = chassis
    weight = xp.stack([c.front_mass_fraction, 1 - c.front_mass_fraction])
    aero = xp.stack([c.front_aero_fraction, 1 - c.front_aero_fraction])
    return c.mass * G * weight + aero * downforce(c, speed)


def roll_per_acc(chassis: Chassis) -> Scalar:
    """Body roll angle per unit lateral acceleration, rad per m/s² (positive: right side down for Ay > 0)."""
    return chassis.mass * _roll_arm(chassis) / (chassis.roll_stiffness_front + chassis.roll_stiffness_rear)


def _roll_arm(chassis: Chassis) -> Scalar:
    """Height of the CG above the roll axis, m."""
    w = chassis.front_mass_fraction  # = (CG to rear axle) / wheelbase
    return chassis.cg_height - (w * chassis.roll_centre_front + (1 - w) * chassis.roll_centre_rear)


def axles(chassis: Chassis, speed: Scalar) -> Axles:
    """Front and rear axle data at ``speed`` (m/s): static and aero loads and the lateral load transfer.

    Load transfer per axle: m·Ay/t·(h'·K_axle/K + share·h_rc), with h' the CG height above the roll axis, K the
    total roll stiffness and share the axle's weight share (the roll-centre, i.e. geometric, part).
    """
    c = chassis
    w = jnp.stack([c.front_mass_fraction, 1 - c.front_mass_fraction])  # weight share per axle
    stiffness = jnp.stack([c.roll_stiffness_front, c.roll_stiffness_rear])
    track = jnp.stack([c.track_front, c.track_rear])
    roll_centre = jnp.stack([c.roll_centre_front, c.roll_centre_rear])
    factor = c.tyre_grip_factor
    friction_mode = c.grip_scaling == "friction"
    tyres = (c.tyre_front, c.tyre_rear)
    return Axles(
        x=jnp.stack([w[1], -w[0]]) * c.wheelbase,
        track=track,
        static_load=static_loads(c, speed),
        transfer_per_acc=c.mass / track * (_roll_arm(c) * stiffness / jnp.sum(stiffness) + w * roll_centre),
        camber=jnp.stack([c.camber_front, c.camber_rear]),
        camber_gain=jnp.stack([c.camber_gain_front, c.camber_gain_rear]),
        pressure=jnp.stack([c.tyre_pressure_front, c.tyre_pressure_rear]),
        force_factor=jnp.ones_like(w) * (1.0 if friction_mode else factor),
        tyres=tuple(tyre.scale_grip(t, factor) for t in tyres) if friction_mode else tyres,
    )
