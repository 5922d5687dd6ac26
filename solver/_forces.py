"""Point-mass force model shared by the envelope and the speed passes (OpenLAP's vehicle model).

Sign conventions as in OpenLAP: aero lift `< 0` is downforce, drag, rolling resistance and the uphill weight
component are negative forces. Loads are in N, accelerations in m/s^2.
"""

from typing import NamedTuple

import jax.numpy as jnp

from ._numerics import G, safe_div, safe_sqrt
from ._vehicle import Vehicle


class PointLoads(NamedTuple):
    """Forces at one speed and one mesh point (any broadcastable shape).

    Attributes:
      wz: Normal component of weight, N (> 0).
      wy: Lateral component of weight from banking, N.
      wx: Longitudinal component of weight, N (negative uphill).
      downforce: Aero normal force, N (OpenLAP sign: < 0 pushes the car down).
      drag: Aero drag force, N (< 0).
      rolling: Rolling resistance force, N (< 0).
    """

    wz: jnp.ndarray
    wy: jnp.ndarray
    wx: jnp.ndarray
    downforce: jnp.ndarray
    drag: jnp.ndarray
    rolling: jnp.ndarray

    @property
    def normal(self):
        """Total normal load, N (> 0)."""
        return self.wz - self.downforce

    @property
    def resistance(self):
        """Drag + rolling resistance + weight component, N (negative when it slows the car)."""
        return self.drag + self.rolling + self.wx


class Road(NamedTuple):
    """The road's grade and bank at mesh points (any broadcastable shape) as their cosines and sines, -.

    Built once per point (`road`, `Mesh.road`) so that the solver's loops evaluate no trigonometry per step.
    """

    cos_grade: jnp.ndarray
    sin_grade: jnp.ndarray
    cos_bank: jnp.ndarray
    sin_bank: jnp.ndarray


def road(grade, bank, xp=jnp) -> Road:
    """`Road` of a `grade` (rad, uphill positive) and a `bank` (rad), computed with the array module `xp`."""
    return Road(xp.cos(grade), xp.sin(grade), xp.cos(bank), xp.sin(bank))


FLAT = Road(1.0, 0.0, 1.0, 0.0)  # a level road without banking


class Friction(NamedTuple):
    """Load-sensitive friction at a mesh point: mu(Fz) = mu + sensitivity * (rating - Fz) per tyre."""

    mux: jnp.ndarray
    dmx: jnp.ndarray
    nx: jnp.ndarray
    muy: jnp.ndarray
    dmy: jnp.ndarray
    ny: jnp.ndarray

    def mu_x_at(self, fz):
        """Longitudinal friction coefficient at a tyre load `fz` (N), -."""
        return self.mux + self.dmx * (self.nx - fz)

    def mu_y_at(self, fz):
        """Lateral friction coefficient at a tyre load `fz` (N), -."""
        return self.muy + self.dmy * (self.ny - fz)


def aero_coefficients(vehicle: Vehicle):
    """Half rho A times the scaled CL and CD, kg/m (multiply by v^2 for N)."""
    q = 0.5 * vehicle.air_density * vehicle.frontal_area
    return q * vehicle.cl_scale * vehicle.cl, q * vehicle.cd_scale * vehicle.cd


def point_loads(vehicle: Vehicle, speed, road: Road) -> PointLoads:
    """Forces at `speed` (m/s) on a `road` (its grade and bank)."""
    m = vehicle.mass
    cl_half, cd_half = aero_coefficients(vehicle)
    wz = m * G * road.cos_bank * road.cos_grade
    downforce = cl_half * speed**2
    return PointLoads(
        wz=wz,
        wy=-m * G * road.sin_bank,
        wx=-m * G * road.sin_grade,
        downforce=downforce,
        drag=cd_half * speed**2,
        rolling=vehicle.rolling_resistance * (wz - downforce),
    )


def friction(vehicle: Vehicle, track_grip) -> Friction:
    """Friction parameters with the track and vehicle grip factors applied (they scale mu and sensitivity)."""
    grip = track_grip * vehicle.grip_factor
    return Friction(
        mux=grip * vehicle.mu_x,
        dmx=grip * vehicle.mu_x_sensitivity,
        nx=vehicle.mu_x_load_rating * G,
        muy=grip * vehicle.mu_y,
        dmy=grip * vehicle.mu_y_sensitivity,
        ny=vehicle.mu_y_load_rating * G,
    )


ALL_WHEELS = (1.0, 1.0, 4.0)  # `drive_factors` of all four wheels driven (AWD, and OpenLAP's backward pass)


def drive_factors(vehicle: Vehicle):
    """(mass fraction, aero fraction, number of wheels) on the driven axle(s)."""
    if vehicle.drive == "RWD":
        return 1.0 - vehicle.front_mass_fraction, 1.0 - vehicle.front_aero_fraction, 2.0
    if vehicle.drive == "FWD":
        return vehicle.front_mass_fraction, vehicle.front_aero_fraction, 2.0
    return ALL_WHEELS


def per_kg(force, mass):
    """`force` (N) per kg of `mass`, m/s^2: a product with 1 / mass rather than a division. In the speed passes'
    loops the reciprocal is loop-invariant and XLA computes it once; each division would stay in every step and,
    used twice, keep its kernel apart from its consumers (a 1024-car float32 sweep ran 8-12 % faster)."""
    return force * (1 / mass)


def lateral_limit(f: Friction, loads: PointLoads, sign, mass, include_banking: bool):
    """Maximum lateral acceleration with four tyres at load normal/4 each, m/s^2 (signed by `sign`)."""
    fz = loads.normal
    return per_kg(sign * f.mu_y_at(fz / 4) * fz + (loads.wy if include_banking else 0.0), mass)


def traction_limit(f: Friction, loads: PointLoads, mass, factors):
    """Maximum driving acceleration the driven wheels can transmit, m/s^2 (> 0)."""
    f_drive, f_aero, wheels = factors
    wd = (f_drive * loads.wz - f_aero * loads.downforce) / wheels
    return per_kg(f.mu_x_at(wd) * wd * wheels, mass)


def resistance_coefficients(vehicle: Vehicle, road: Road):
    """Resistance (drag + rolling + weight component) on a `road` as r0 + r2 v^2: r0 in N (per point), r2 in
    N s^2/m^2."""
    cl_half, cd_half = aero_coefficients(vehicle)
    return point_loads(vehicle, 0.0, road).resistance, cd_half - vehicle.rolling_resistance * cl_half


def traction_limited_speed(vehicle: Vehicle, f: Friction, road: Road, factors):
    """The lowest speed (m/s) at which the driven tyres can no longer transmit the resistance on a `road`; inf if
    never.

    With u = v^2, the driven-wheel load is linear in u, so traction + resistance is a quadratic in u; this is its
    smallest non-negative root (0 if the tyres cannot even hold the car at rest).
    """
    f_drive, f_aero, wheels = factors
    rest, unit = point_loads(vehicle, 0.0, road), point_loads(vehicle, 1.0, road)
    wd0 = f_drive * rest.wz / wheels
    wd1 = -f_aero * unit.downforce / wheels
    r0, r2 = resistance_coefficients(vehicle, road)
    k = f.mux + f.dmx * f.nx
    alpha = -wheels * f.dmx * wd1**2
    beta = wheels * (k * wd1 - 2 * f.dmx * wd0 * wd1) + r2
    gamma = wheels * (k * wd0 - f.dmx * wd0**2) + r0
    disc = beta**2 - 4 * alpha * gamma
    den = -beta + safe_sqrt(disc)
    u = safe_div(2 * gamma, jnp.where((disc >= 0) & (den > 0), den, 0.0), jnp.inf)
    return jnp.where(gamma <= 0, 0.0, safe_sqrt(u))


def friction_ellipse(used, limit):
    """sqrt(1 - (used / limit)^2): the share of the tyres' grip left in one direction when `used` of the `limit`
    in the other is taken (0 at and beyond the limit, 1 when nothing is used or the limit is 0), -."""
    return safe_sqrt(1 - safe_div(used, limit) ** 2)


def braking_limit(f: Friction, loads: PointLoads, mass):
    """Maximum braking deceleration of all four wheels, m/s^2 (< 0)."""
    fz = loads.normal
    return per_kg(-f.mu_x_at(fz / 4) * fz, mass)


def brake_pressure_per_force(vehicle: Vehicle):
    """OpenLAP's brake model: line pressure per N of tyre braking force, Pa/N."""
    piston_area = vehicle.brake_pistons * jnp.pi * vehicle.brake_piston_diameter**2 / 4
    effective_radius = vehicle.brake_disc_diameter / 2 - vehicle.brake_pad_height / 2
    return vehicle.tyre_radius / effective_radius / piston_area / vehicle.brake_pad_mu / 4
