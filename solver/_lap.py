"""The lap: cornering envelope, forward and backward passes, lap and sector times, channels."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._checks import LapStatus, inputs_valid
from ._envelope import cornering_envelope
from ._forces import aero_coefficients, brake_pressure_per_force
from ._mesh import Mesh
from ._numerics import G
from ._passes import PointInputs, pass_channels, run_passes
from ._powertrain import (
    driveline_efficiency,
    engine_state,
    rev_limited_top_speed,
    table_interp,
    tractive_table,
)
from ._vehicle import Vehicle


class LapSolution(NamedTuple):
    """The solver's raw result (all JAX arrays, vmap-able).

    Attributes:
      lap_time: Lap time, s.
      sector_times: Time per sector, each boundary segment counted in the sector it starts in (they add up to
        the lap time), s, shape (n_sectors,).
      sector_times_openlap: OpenLAP's sector times (max - min of the cumulative time inside each sector), s.
      status: A `LapStatus`: ok, or why the lap failed.
      failed_at: Mesh index where the speed first drops to zero or a drag-compensation loop did not
        converge; -1 when there is none.
      channels: Per-point channels, name -> array (see `CHANNEL_UNITS`); empty with `channels=False`. Forces
        along the car are signed, negative where they resist it (aero drag, rolling resistance, an uphill grade):
        m * long_acc is their sum with the tractive force at full throttle; OpenLAP's signs otherwise.
      top_speed: The rev-limited top speed of the top gear (the cap of both passes), m/s.
    """

    lap_time: jnp.ndarray
    sector_times: jnp.ndarray
    sector_times_openlap: jnp.ndarray
    status: LapStatus
    failed_at: jnp.ndarray
    channels: dict
    top_speed: jnp.ndarray

    @property
    def ok(self) -> jnp.ndarray:
        """True when the lap completed."""
        return self.status == LapStatus.ok


CHANNEL_UNITS = {
    "distance": "m",
    "time": "s",
    "speed": "m/s",
    "speed_envelope": "m/s",
    "long_acc": "m/s^2",
    "lat_acc": "m/s^2",
    "sum_acc": "m/s^2",
    "throttle": "-",
    "brake": "-",
    "brake_pressure": "Pa",
    "brake_force": "N",
    "pedal_force": "N",
    "gear": "-",
    "engine_speed": "rpm",
    "engine_torque": "N*m",
    "engine_power": "W",
    "wheel_torque": "N*m",
    "tractive_force": "N",
    "aero_drag_force": "N",
    "aero_lift_force": "N",
    "rolling_resistance_force": "N",
    "weight_normal_force": "N",
    "grade_force": "N",
    "yaw_rate": "rad/s",
    "steering_angle": "deg",
    "road_wheel_angle": "deg",
    "body_slip_angle": "deg",
    "fuel_used": "kg",
    "energy_used": "J",
    "curvature": "1/m",
    "elevation": "m",
    "from_forward_pass": "-",
    "power_limited_corner": "-",
}


def _strict_minima(v, rtol: float = 1e-12):
    """Envelope apexes: strict local minima (first sample of a flat valley), never the end points.

    Values within `rtol` (relative) of each other count as equal, so round-off noise along a constant-radius
    corner does not create or move apexes.
    """
    n = v.shape[0]
    tol = rtol * jnp.abs(v)
    falls_in = jnp.concatenate([jnp.zeros((1,), bool), v[1:] < v[:-1] - tol[1:]])
    # Does the next *different* value lie above each point? Each change from point k to k + 1 gets the key
    # 2 k + (it rises); a reverse running minimum of the keys finds the first change at or after every point
    # (vectorised, where a scan over the plateaus steps point by point), and its parity says whether it rises.
    changes = jnp.abs(v[1:] - v[:-1]) > tol[:-1]
    key = jnp.where(changes, 2 * jnp.arange(n - 1) + (v[1:] > v[:-1]), 2 * n)
    rises = jnp.concatenate([jax.lax.cummin(key, reverse=True) % 2 == 1, jnp.zeros((1,), bool)])
    idx = jnp.arange(n)
    return falls_in & rises & (idx > 0) & (idx < n - 1)


def _mesh_inputs(track: Mesh, v_max, apex, backward: bool) -> PointInputs:
    """Per-point inputs of a pass, in mesh order: `v_max_next` is the envelope at the point the pass visits next
    (the next point onwards, or the previous one going `backward`; past the end of an open track, the end point
    itself). The segment length is that of the point the step starts from, in both directions (OpenLAP's backward
    pass also uses dx(j) to step from j to j-1).
    """
    if track.closed:
        v_next = jnp.roll(v_max, 1 if backward else -1)
    else:
        v_next = jnp.concatenate([v_max[:1], v_max[:-1]] if backward else [v_max[1:], v_max[-1:]])
    return PointInputs(track.dx, track.curvature, track.road, track.grip, v_max, v_next, apex)


def solve_lap(
    vehicle: Vehicle,
    track: Mesh,
    *,
    n_sectors: int = 1,
    flat_apex: bool = True,
    openlap_compat: bool = False,
    smoothing: float = 0.0,
    channels: bool = True,
) -> LapSolution:
    """Solve a quasi-steady-state point-mass lap (OpenLAP's model) with two `lax.scan` passes.

    Args:
      vehicle: The car (every number a leaf).
      track: The meshed track.
      n_sectors: Number of sectors (static; sector numbers are 1..n_sectors).
      flat_apex: Reproduce OpenLAP's flat three-point apex (the point after and before an envelope apex keeps the
        apex speed). Default True for compatibility.
      openlap_compat: Keep OpenLAP's corner speeds that ignore power (its quirk 10); False caps the cornering
        envelope at the speed the car can sustain (static).
      smoothing: Road-speed width (m/s, static) over which the powertrain's corners are rounded: the gear
        choice, the torque curve's points, the rev limiter where the car shifts (`solver.best_gear`) and the
        tractive table's linear pieces (`tractive_table`); 0 (default) is the exact model, and the lap
        converges to it as smoothing -> 0. For optimising over ratios.
      channels: Evaluate the per-point channels (static). False leaves `channels` empty: the lap and sector
        times cost the same to run (XLA drops unused channels anyway) but less to trace, differentiate and
        compile.

    Returns:
      A `LapSolution`. A lap that fails (see `LapStatus`) gets an infinite lap time; nothing raises, so a
      batch of laps flags its failures instead of stopping.
    """
    n = track.n_points
    valid = inputs_valid(vehicle, track)
    table = tractive_table(vehicle, smoothing)
    top_speed = rev_limited_top_speed(vehicle)
    env = cornering_envelope(vehicle, track, table, top_speed, openlap_compat=openlap_compat)
    v_max = env.speed
    apex = _strict_minima(v_max)
    if track.closed:
        # Both passes start at the slowest envelope point, whose speed is the envelope speed; indices wrap.
        fwd_start = bwd_start = jnp.argmin(v_max)
        v_fwd_start = v_max[fwd_start]
    else:
        # Standing start at the first point; the braking pass starts from the envelope at the last point.
        fwd_start, bwd_start = 0, n - 1
        v_fwd_start = jnp.zeros((), v_max.dtype)

    fwd_inputs = _mesh_inputs(track, v_max, apex, backward=False)
    bwd_inputs = _mesh_inputs(track, v_max, apex, backward=True)
    both = jax.tree.map(lambda f, b: jnp.stack([f, b]), fwd_inputs, bwd_inputs)
    v_fwd, v_bwd = jnp.unstack(
        run_passes(vehicle, table, top_speed, both, [fwd_start, bwd_start], [v_fwd_start, v_max[bwd_start]], flat_apex)
    )
    from_forward = v_fwd <= v_bwd  # the point-wise minimum; ties go forward
    v = jnp.where(from_forward, v_fwd, v_bwd)

    # Time: rectangle rule on each segment's start speed (OpenLAP); an open track's first point is at rest.
    moving = jnp.isfinite(v) & (v > 0)
    if not track.closed:
        moving = moving.at[0].set(True)  # the standing start
    status = LapStatus.where(
        ~valid,
        LapStatus.invalid_input,
        LapStatus.where(
            ~jnp.all(env.converged),
            LapStatus.drag_not_converged,
            LapStatus.where(jnp.all(moving), LapStatus.ok, LapStatus.cannot_complete),
        ),
    )
    failed_at = jnp.where(
        ~jnp.all(env.converged), jnp.argmin(env.converged), jnp.where(jnp.all(moving), -1, jnp.argmin(moving))
    )
    ok = status == LapStatus.ok
    v_safe = jnp.where(v > 0, v, 1.0)
    seg = jnp.where(v > 0, track.dx / v_safe, jnp.inf)
    if not track.closed:
        seg = seg.at[0].set(seg[1])
    time = jnp.cumsum(seg)
    lap_time = jnp.where(ok, time[-1], jnp.inf)
    sector = track.sector - 1
    sector_times = jax.ops.segment_sum(seg, sector, num_segments=n_sectors)
    big = jnp.asarray(jnp.inf, time.dtype)
    t_max = jax.ops.segment_max(jnp.where(ok, time, big), sector, num_segments=n_sectors)
    t_min = jax.ops.segment_min(jnp.where(ok, time, big), sector, num_segments=n_sectors)
    sector_times_openlap = t_max - t_min
    per_point = {}
    if channels:
        fwd = pass_channels(vehicle, table, top_speed, fwd_inputs, v_fwd, 1)
        bwd = pass_channels(vehicle, table, top_speed, bwd_inputs, v_bwd, -1)
        sol = jax.tree.map(lambda a, b: jnp.where(from_forward, a, b), fwd, bwd)
        # OpenLAP records no acceleration at an apex, and the envelope's throttle/brake there.
        at_apex = apex & (v >= v_max)
        ax = jnp.where(at_apex, 0.0, sol.ax)
        throttle = jnp.where(at_apex, env.throttle, sol.throttle)
        brake_pressure = jnp.where(at_apex, env.brake_pressure, sol.brake_pressure)
        per_point = _channels(vehicle, track, table, v, v_max, ax, sol.ay, throttle, brake_pressure, time)
        per_point["from_forward_pass"] = from_forward
        per_point["power_limited_corner"] = env.power_limited
    return LapSolution(lap_time, sector_times, sector_times_openlap, status, failed_at, per_point, top_speed)


def _channels(vehicle, track, table, v, v_max, ax, ay, throttle, brake_pressure, time):
    """OpenLAP's post-processing: forces, engine state, steering, yaw rate and fuel along the lap."""
    m = vehicle.mass
    cl_half, cd_half = aero_coefficients(vehicle)
    weight_normal = -m * G * track.road.cos_bank * track.road.cos_grade
    lift = cl_half * v**2
    drag = cd_half * v**2
    rolling = vehicle.rolling_resistance * jnp.abs(weight_normal + lift)
    beta = brake_pressure_per_force(vehicle)
    brake_force = brake_pressure / beta
    phi = jnp.pi * vehicle.master_cylinder_diameter**2 / 4 / vehicle.pedal_ratio * 2
    # Steering (OpenLAP's linear bicycle model): C [delta; beta] = [m v^2 r + m g sin(bank); 0].
    a = (1 - vehicle.front_mass_fraction) * vehicle.wheelbase
    b = -vehicle.front_mass_fraction * vehicle.wheelbase
    cf, cr = vehicle.front_cornering_stiffness, vehicle.rear_cornering_stiffness
    c11, c12, c21, c22 = 2 * cf, 2 * (cf + cr), 2 * cf * a, 2 * (cf * a + cr * b)
    rhs = m * v**2 * track.curvature + m * G * track.road.sin_bank
    det = c11 * c22 - c12 * c21
    delta_slip = c22 * rhs / det
    body_slip = -c21 * rhs / det
    road_wheel = delta_slip + jnp.arctan(vehicle.wheelbase * track.curvature)
    omega, torque, power = engine_state(vehicle, table)
    engine_speed = table_interp(table, omega, v, extrapolate=True)
    engine_torque = throttle * table_interp(table, torque, v, extrapolate=True)
    engine_power = throttle * table_interp(table, power, v, extrapolate=True)
    tractive = throttle * vehicle.power_factor * table_interp(table, table.force, v, extrapolate=True)
    wheel_torque = tractive * vehicle.tyre_radius
    nearest = jnp.clip(jnp.searchsorted(table.speed, v), 1, table.speed.shape[0] - 1)
    left_closer = (v - table.speed[nearest - 1]) <= (table.speed[nearest] - v)
    gear = jnp.where(left_closer, table.gear[nearest - 1], table.gear[nearest])
    energy = jnp.cumsum(tractive * track.dx / driveline_efficiency(vehicle))
    fuel = energy / (vehicle.thermal_efficiency * vehicle.fuel_lhv)
    return {
        "distance": track.distance,
        "time": time,
        "speed": v,
        "speed_envelope": v_max,
        "long_acc": ax,
        "lat_acc": ay,
        "sum_acc": jnp.sqrt(ax**2 + ay**2),
        "throttle": throttle,
        "brake": (brake_pressure > 0).astype(v.dtype),
        "brake_pressure": brake_pressure,
        "brake_force": brake_force,
        "pedal_force": brake_pressure * phi,
        "gear": gear,
        "engine_speed": engine_speed * 60 / (2 * jnp.pi),
        "engine_torque": engine_torque,
        "engine_power": engine_power,
        "wheel_torque": wheel_torque,
        "tractive_force": tractive,
        "aero_drag_force": drag,
        "aero_lift_force": lift,
        "rolling_resistance_force": rolling,
        "weight_normal_force": weight_normal,
        "grade_force": -m * G * track.road.sin_grade,
        "yaw_rate": v * track.curvature,
        "steering_angle": jnp.degrees(road_wheel) * vehicle.steering_rack_ratio,
        "road_wheel_angle": jnp.degrees(road_wheel),
        "body_slip_angle": jnp.degrees(body_slip),
        "fuel_used": fuel,
        "energy_used": energy,
        "curvature": track.curvature,
        "elevation": track.elevation,
    }
