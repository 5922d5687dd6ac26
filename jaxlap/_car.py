"""The car: one description of the vehicle that every engine reads.

Every number is one leaf, named by its canonical parameter name (`jaxlap._parameters.PARAMETERS` gives unit,
range and help). The engines keep their own input types and get them from the car through pure `jax.numpy`
functions (`Car.vehicle` for the point-mass lap solver, `jaxlap._ymd.four_wheel` for the four-wheel model), so a
gradient with respect to a car leaf sums every path through every engine.
"""

import os
from typing import Literal

import equinox as eqx
from jaxtyping import Array, ArrayLike, Float

import solver
import tyre

TyreModel = tyre.MagicFormula | tyre.CoefficientGrid
GripScaling = Literal["force", "friction"]
Scalar = Float[ArrayLike, ""]


class Car(eqx.Module):
    """A car, as read from a vehicle workbook or a saved file (SI units, OpenLAP signs).

    Numbers: the canonical parameters (`jaxlap.PARAMETER_NAMES`; `jaxlap.parameter_info(name)` gives the unit,
    range and help of each). Tyre models: `tyre_front`, `tyre_rear` (a `tyre.MagicFormula` or
    `tyre.CoefficientGrid` per axle, right-hand tyre data; None for a plain OpenLAP car).

    Static fields (they are not numbers): `drive` ("RWD", "FWD" or "AWD"), `grip_scaling` (how
    `tyre_grip_factor` scales the tyre data: "friction" or "force"), `speed_grid_points` (length of OpenLAP's
    tractive-force speed grid, fixed when the car is read so that changing a ratio does not change shapes),
    `name`, `type`, `source` and `extra_rows` (workbook rows the reader did not recognise, as (description,
    value, unit)). Only shapes and `drive`/`grip_scaling` change what the compiled functions compile; names do
    not (`jaxlap.lap_time` strips them).
    """

    mass: Scalar
    front_mass_fraction: Scalar
    wheelbase: Scalar
    steering_rack_ratio: Scalar
    cl: Scalar
    cd: Scalar
    cl_scale: Scalar
    cd_scale: Scalar
    front_aero_fraction: Scalar
    frontal_area: Scalar
    air_density: Scalar
    brake_disc_diameter: Scalar
    brake_pad_height: Scalar
    brake_pad_mu: Scalar
    brake_pistons: Scalar
    brake_piston_diameter: Scalar
    master_cylinder_diameter: Scalar
    pedal_ratio: Scalar
    grip_factor: Scalar
    tyre_radius: Scalar
    rolling_resistance: Scalar
    mu_x: Scalar
    mu_x_load_rating: Scalar
    mu_x_sensitivity: Scalar
    mu_y: Scalar
    mu_y_load_rating: Scalar
    mu_y_sensitivity: Scalar
    front_cornering_stiffness: Scalar
    rear_cornering_stiffness: Scalar
    power_factor: Scalar
    thermal_efficiency: Scalar
    fuel_lhv: Scalar
    shift_time: Scalar
    primary_efficiency: Scalar
    final_efficiency: Scalar
    gearbox_efficiency: Scalar
    primary_drive: Scalar
    final_drive: Scalar
    gear_ratios: Float[Array, " n_gears"]
    engine_speed: Float[Array, " n_curve"]
    engine_torque: Float[Array, " n_curve"]
    cg_height: Scalar
    track_front: Scalar
    track_rear: Scalar
    roll_stiffness_front: Scalar
    roll_stiffness_rear: Scalar
    roll_centre_front: Scalar
    roll_centre_rear: Scalar
    tyre_pressure_front: Scalar
    tyre_pressure_rear: Scalar
    camber_front: Scalar
    camber_rear: Scalar
    camber_gain_front: Scalar
    camber_gain_rear: Scalar
    tyre_grip_factor: Scalar
    tyre_front: TyreModel | None = None
    tyre_rear: TyreModel | None = None
    drive: solver.DriveType = eqx.field(static=True, default="RWD")
    grip_scaling: GripScaling = eqx.field(static=True, default="friction")
    speed_grid_points: int = eqx.field(static=True, default=500)
    name: str = eqx.field(static=True, default="car")
    type: str = eqx.field(static=True, default="")
    source: str = eqx.field(static=True, default="")
    extra_rows: tuple[tuple[str, str, str], ...] = eqx.field(static=True, default=())

    def __check_init__(self):
        if (self.tyre_front is None) != (self.tyre_rear is None):
            raise ValueError("Car: give a tyre model for both axles (tyre_front and tyre_rear) or for neither")
        if self.grip_scaling not in ("force", "friction"):
            raise ValueError(f"Car.grip_scaling must be 'force' or 'friction', got {self.grip_scaling!r}")

    @property
    def has_tyre_models(self) -> bool:
        """True when the car carries Magic Formula (or coefficient grid) tyre models."""
        return self.tyre_front is not None

    @property
    def vehicle(self) -> solver.Vehicle:
        """The point-mass lap solver's input, built from the car's leaves (pure `jax.numpy`, works under jit)."""
        return solver.Vehicle(
            **{name: getattr(self, name) for name in solver.VEHICLE_NUMBERS},
            drive=self.drive,
            speed_grid_points=self.speed_grid_points,
        )

    @property
    def n_gears(self) -> int:
        """Number of gearbox ratios."""
        return self.gear_ratios.shape[0]


def expect_input(function: str, what: str, value, kind: type, reader: str) -> None:
    """A `TypeError` naming `function` unless `value` (the argument `what`) is a `kind`, which `reader` reads
    from a file: a path or another jaxlap object given in its place says so."""
    if isinstance(value, kind):
        return
    if isinstance(value, (str, os.PathLike)):
        got = f"the path {str(value)!r}: read it with {reader}(path) first"
    else:
        got = f"a {type(value).__module__.split('.')[0]}.{type(value).__name__}"
        got = got.replace("builtins.", "")
    raise TypeError(f"{function}: {what} must be a jaxlap.{kind.__name__} ({reader} reads one), got {got}")
