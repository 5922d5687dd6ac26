"""GGV map: the longitudinal/lateral acceleration envelope at a set of speeds (OpenVEHICLE's GGV).

Flat road, no bank, vehicle grip factor only. At each speed the lateral limit ay_max sets N ellipse points
ay = ay_max cos(linspace(0, pi, N)); the driving branch is min(traction * e, engine) + drag and the braking
branch braking * e + drag, with e = sqrt(1 - (ay / ay_max)^2) and drag = aero drag + rolling resistance.
"""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._forces import (
    FLAT,
    braking_limit,
    drive_factors,
    friction,
    friction_ellipse,
    lateral_limit,
    point_loads,
    traction_limit,
)
from ._powertrain import engine_force, rev_limited_top_speed, tractive_table
from ._vehicle import Vehicle

SPEED_STEP = 2.0  # m/s, OpenVEHICLE's GGV speed step


class GGV(NamedTuple):
    """Acceleration envelope, 2 N - 1 points per speed: the N driving points, then N - 1 braking points.

    Attributes:
      speed: Speeds, m/s, shape (n_v,).
      ax: Longitudinal acceleration, m/s^2 (< 0 braking), shape (n_v, 2 N - 1).
      ay: Lateral acceleration, m/s^2, shape (n_v, 2 N - 1).
    """

    speed: Float[Array, " n_v"]
    ax: Float[Array, "n_v n_p"]
    ay: Float[Array, "n_v n_p"]


def ggv_speeds(vehicle: Vehicle, top_speed: float | None = None) -> np.ndarray:
    """OpenVEHICLE's GGV speeds 0:2:v_max with v_max appended, m/s (eager NumPy).

    v_max is `top_speed` (m/s), by default the rev-limited top speed as in OpenVEHICLE; plots pass the reachable
    (drag-limited) top speed, beyond which the map describes speeds the car never reaches.
    """
    v_max = float(rev_limited_top_speed(vehicle) if top_speed is None else top_speed)
    return np.append(SPEED_STEP * np.arange(int(np.floor(v_max / SPEED_STEP)) + 1), v_max)


def ggv(vehicle: Vehicle, speeds=None, n_points: int = 45, openlap_order: bool = True) -> GGV:
    """The GGV map of `vehicle`.

    Args:
      vehicle: The car.
      speeds: Speeds, m/s, shape (n_v,); default `ggv_speeds(vehicle)` (then not traceable, the count depends
        on the rev limit).
      n_points: Ellipse points N per branch, from ay = +ay_max to -ay_max.
      openlap_order: Keep OpenVEHICLE's stored layout, in which the braking half pairs ax at angle k + 1 with
        ay at angle N - k (k = 1..N-1), so each braking ax sits one ellipse step away from its own ay. With
        False the braking half runs from -ay_max back towards +ay_max with each ax beside its own ay, which
        traces the true closed envelope (for plots).

    Returns:
      The map; ax includes drag and rolling resistance, all in m/s^2.
    """
    speed = jnp.asarray(ggv_speeds(vehicle) if speeds is None else speeds)
    speed = speed.astype(jnp.result_type(speed, vehicle.engine_torque, float))
    table = tractive_table(vehicle)
    f = friction(vehicle, 1.0)
    m = vehicle.mass
    loads = point_loads(vehicle, speed, FLAT)
    ay_max = lateral_limit(f, loads, 1.0, m, include_banking=False)[:, None]
    traction = traction_limit(f, loads, m, drive_factors(vehicle))[:, None]
    braking = braking_limit(f, loads, m)[:, None]
    power = (engine_force(vehicle, table, speed) / m)[:, None]
    drag = (loads.drag + loads.rolling)[:, None] / m

    angle = jnp.linspace(0.0, jnp.pi, n_points, dtype=speed.dtype)
    ay = ay_max * jnp.cos(angle)
    ellipse = friction_ellipse(ay, ay_max)
    ax_acc = jnp.minimum(traction * ellipse, power) + drag
    ax_dec = braking * ellipse + drag
    if openlap_order:
        ax_tail, ay_tail = ax_dec[:, 1:], ay[:, ::-1][:, :-1]
    else:
        ax_tail, ay_tail = ax_dec[:, ::-1][:, 1:], ay[:, ::-1][:, 1:]
    return GGV(speed, jnp.concatenate([ax_acc, ax_tail], axis=1), jnp.concatenate([ay, ay_tail], axis=1))
