"""The point-mass vehicle: every physical number of an OpenLAP car, in SI units."""

import dataclasses
from typing import Literal

import equinox as eqx
from jaxtyping import Array, ArrayLike, Float

DriveType = Literal["RWD", "FWD", "AWD"]


class Vehicle(eqx.Module):
    """A point-mass car, as OpenLAP models it.

    Every number is a PyTree leaf, so it can be differentiated, vmapped over and changed without recompiling.
    Sign conventions follow OpenLAP: `cl < 0` is downforce, `cd < 0` and `rolling_resistance < 0` are resistive.

    Attributes:
      mass: Total mass, kg (> 0).
      front_mass_fraction: Static front axle mass fraction, 0..1.
      wheelbase: Wheelbase, m.
      steering_rack_ratio: Steering wheel angle per road wheel angle, -.
      cl: Lift coefficient, - (negative = downforce).
      cd: Drag coefficient, - (negative, OpenLAP convention).
      cl_scale: Multiplier on `cl`, -.
      cd_scale: Multiplier on `cd`, -.
      front_aero_fraction: Front axle share of downforce, 0..1.
      frontal_area: Reference area for `cl` and `cd`, m^2.
      air_density: Air density, kg/m^3.
      brake_disc_diameter: Brake disc outer diameter, m.
      brake_pad_height: Brake pad height, m.
      brake_pad_mu: Pad friction coefficient, -.
      brake_pistons: Number of calliper pistons, -.
      brake_piston_diameter: Calliper piston diameter, m.
      master_cylinder_diameter: Master cylinder piston diameter, m.
      pedal_ratio: Brake pedal ratio, -.
      grip_factor: Vehicle grip multiplier on friction (mu and sensitivity), -.
      tyre_radius: Loaded tyre radius, m.
      rolling_resistance: Rolling resistance coefficient, - (negative, OpenLAP convention).
      mu_x: Longitudinal friction coefficient at the rated load, -.
      mu_x_load_rating: Load (per tyre) at which `mu_x` is rated, kg.
      mu_x_sensitivity: Drop of `mu_x` per N of load above the rating, 1/N.
      mu_y: Lateral friction coefficient at the rated load, -.
      mu_y_load_rating: Load (per tyre) at which `mu_y` is rated, kg.
      mu_y_sensitivity: Drop of `mu_y` per N of load above the rating, 1/N.
      front_cornering_stiffness: Front axle cornering stiffness per tyre, N/rad.
      rear_cornering_stiffness: Rear axle cornering stiffness per tyre, N/rad.
      power_factor: Multiplier on engine force, -.
      thermal_efficiency: Engine thermal efficiency, 0..1.
      fuel_lhv: Fuel lower heating value, J/kg.
      shift_time: Gear shift time (straight-line test only), s.
      primary_efficiency: Primary drive efficiency, 0..1.
      final_efficiency: Final drive efficiency, 0..1.
      gearbox_efficiency: Gearbox efficiency, 0..1.
      primary_drive: Primary reduction ratio, -.
      final_drive: Final drive reduction ratio, -.
      gear_ratios: Gearbox ratios, first gear first, shape (n_gears,), -.
      engine_speed: Torque-curve engine speeds, strictly increasing, shape (n_curve,), rad/s.
      engine_torque: Torque-curve engine torques, shape (n_curve,), N*m.
      drive: Driven axle(s): "RWD", "FWD" or "AWD" (static).
      speed_grid_points: Number of points of OpenLAP's tractive-force speed grid, without the v = 0 point
        (static; fixed when the car is built so that changing ratios does not change array shapes).
    """

    mass: Float[ArrayLike, ""]
    front_mass_fraction: Float[ArrayLike, ""]
    wheelbase: Float[ArrayLike, ""]
    steering_rack_ratio: Float[ArrayLike, ""]
    cl: Float[ArrayLike, ""]
    cd: Float[ArrayLike, ""]
    cl_scale: Float[ArrayLike, ""]
    cd_scale: Float[ArrayLike, ""]
    front_aero_fraction: Float[ArrayLike, ""]
    frontal_area: Float[ArrayLike, ""]
    air_density: Float[ArrayLike, ""]
    brake_disc_diameter: Float[ArrayLike, ""]
    brake_pad_height: Float[ArrayLike, ""]
    brake_pad_mu: Float[ArrayLike, ""]
    brake_pistons: Float[ArrayLike, ""]
    brake_piston_diameter: Float[ArrayLike, ""]
    master_cylinder_diameter: Float[ArrayLike, ""]
    pedal_ratio: Float[ArrayLike, ""]
    grip_factor: Float[ArrayLike, ""]
    tyre_radius: Float[ArrayLike, ""]
    rolling_resistance: Float[ArrayLike, ""]
    mu_x: Float[ArrayLike, ""]
    mu_x_load_rating: Float[ArrayLike, ""]
    mu_x_sensitivity: Float[ArrayLike, ""]
    mu_y: Float[ArrayLike, ""]
    mu_y_load_rating: Float[ArrayLike, ""]
    mu_y_sensitivity: Float[ArrayLike, ""]
    front_cornering_stiffness: Float[ArrayLike, ""]
    rear_cornering_stiffness: Float[ArrayLike, ""]
    power_factor: Float[ArrayLike, ""]
    thermal_efficiency: Float[ArrayLike, ""]
    fuel_lhv: Float[ArrayLike, ""]
    shift_time: Float[ArrayLike, ""]
    primary_efficiency: Float[ArrayLike, ""]
    final_efficiency: Float[ArrayLike, ""]
    gearbox_efficiency: Float[ArrayLike, ""]
    primary_drive: Float[ArrayLike, ""]
    final_drive: Float[ArrayLike, ""]
    gear_ratios: Float[Array, " n_gears"]
    engine_speed: Float[Array, " n_curve"]
    engine_torque: Float[Array, " n_curve"]
    drive: DriveType = eqx.field(static=True, default="RWD")
    speed_grid_points: int = eqx.field(static=True, default=500)

    def __check_init__(self):
        if self.drive not in ("RWD", "FWD", "AWD"):
            raise ValueError(f"the drive must be 'RWD', 'FWD' or 'AWD', got {self.drive!r}")
        if self.speed_grid_points < 2:
            raise ValueError(f"speed_grid_points (the speed grid's size) must be >= 2, got {self.speed_grid_points}")

    @property
    def n_gears(self) -> int:
        """Number of gearbox ratios."""
        return self.gear_ratios.shape[0]


#: The numeric fields of `Vehicle`, in order.
VEHICLE_NUMBERS: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(Vehicle) if not f.metadata.get("static", False)
)
