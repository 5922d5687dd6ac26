"""Forward (accelerating) and backward (braking) speed passes as `jax.lax.scan`s over the mesh.

One step is OpenLAP's `vehicle_model_comb`: from the speed at point j, the largest speed reachable at the next
point within the friction ellipse, the engine force and the cornering envelope there. Each pass carries the
lowest speed of all passes that reach a point, which is what OpenLAP's apex-by-apex marching computes with its
final point-wise minimum; `solve_lap` takes the minimum of the two passes. Under `vmap` the cases of a pass step
through the mesh points together (`_common_point_speeds`).
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ._forces import (
    ALL_WHEELS,
    Road,
    brake_pressure_per_force,
    braking_limit,
    drive_factors,
    friction,
    friction_ellipse,
    lateral_limit,
    per_kg,
    point_loads,
    traction_limit,
)
from ._numerics import G, at_points, instantiate, jvp_of_live, maximum, minimum, safe_div, safe_sqrt
from ._powertrain import TractiveTable, engine_force
from ._vehicle import Vehicle


class PointInputs(NamedTuple):
    """Per-point inputs of a pass: segment length (m), curvature (1/m), road, grip factor, envelope speed here
    and at the point the pass visits next (m/s), envelope apex."""

    dx: jnp.ndarray
    curvature: jnp.ndarray
    road: Road
    grip: jnp.ndarray
    v_max: jnp.ndarray
    v_max_next: jnp.ndarray
    apex: jnp.ndarray


class StepOutput(NamedTuple):
    """What a pass records at each point: speed (m/s), longitudinal and lateral acceleration (m/s^2), throttle
    (0..1) and brake pressure (Pa)."""

    speed: jnp.ndarray
    ax: jnp.ndarray
    ay: jnp.ndarray
    throttle: jnp.ndarray
    brake_pressure: jnp.ndarray


class _Limits(NamedTuple):
    """What bounds a step's longitudinal acceleration, m/s^2: the acceleration `needed` to reach the envelope at
    the next point (net of `drag`, the resistance's share), the driven wheels' `traction` and the engine's
    `power` (the throttle branch), and the tyres' `braking` (< 0), each within the friction ellipse left by the
    lateral acceleration `ay`."""

    needed: jnp.ndarray
    drag: jnp.ndarray
    ay: jnp.ndarray
    traction: jnp.ndarray
    power: jnp.ndarray
    braking: jnp.ndarray


def _limits(vehicle: Vehicle, table: TractiveTable, p: PointInputs, v, mode: int) -> _Limits:
    """The `_Limits` of a step from speed `v` (m/s) in the forward (`mode` +1) or backward (-1) pass, which
    forces all-wheel braking/drive factors, as OpenLAP does."""
    m = vehicle.mass
    f = friction(vehicle, p.grip)
    loads = point_loads(vehicle, v, p.road)
    factors = drive_factors(vehicle) if mode == 1 else ALL_WHEELS
    ax_max = mode * (p.v_max_next**2 - v**2) / (2 * p.dx)
    ax_drag = per_kg(loads.resistance, m)
    ay = v**2 * p.curvature + G * p.road.sin_bank
    ellipse = friction_ellipse(ay, lateral_limit(f, loads, jnp.sign(ay), m, include_banking=True))
    return _Limits(
        needed=ax_max - ax_drag,
        drag=ax_drag,
        ay=ay,
        traction=traction_limit(f, loads, m, factors) * ellipse,
        power=per_kg(engine_force(vehicle, table, v), m),
        braking=braking_limit(f, loads, m) * ellipse,
    )


def _next_speed(p: PointInputs, v, ax, mode: int):
    """The speed (m/s) at the point after a segment that starts at `v` (m/s) with acceleration `ax` (m/s^2)."""
    return safe_sqrt(v**2 + 2 * mode * ax * p.dx)


def step(vehicle: Vehicle, table: TractiveTable, top_speed, p: PointInputs, v, mode: int):
    """One OpenLAP march step from speed `v` (m/s) at a point to the next point, in the forward (`mode` +1) or
    the backward (-1) pass. Returns (v_next before clamping, ax, ay, throttle, brake pressure)."""
    lim = _limits(vehicle, table, p, v, mode)
    # Throttle branch.
    demand = minimum(lim.traction, lim.needed)
    share = jnp.clip(safe_div(demand, lim.power), 0.0, 1.0)
    throttle = jnp.where(lim.power > 0, share, jnp.where(demand > 0, 1.0, 0.0))
    ax_throttle = jnp.where(demand > 0, minimum(demand, lim.power), 0.0)  # throttle * power, without its division
    # Brake branch: brake only as much as needed.
    ax_brake = maximum(lim.braking, lim.needed)
    accelerating = lim.needed >= 0
    ax_com = jnp.where(accelerating, ax_throttle, ax_brake)
    throttle = jnp.where(accelerating, throttle, 0.0)
    brake = jnp.where(accelerating, 0.0, jnp.maximum(-ax_brake * vehicle.mass, 0.0) * brake_pressure_per_force(vehicle))
    ax = ax_com + lim.drag
    throttle = jnp.where((throttle > 0) & (v / top_speed >= 0.999), 1.0, throttle)
    return _next_speed(p, v, ax, mode), ax, lim.ay, throttle, brake


def _step_at_limit(vehicle: Vehicle, table: TractiveTable, p: PointInputs, v, mode: int):
    """`step`'s next speed where the car is at a limit (m/s), and True where the step meets its demand instead.

    A step that meets its demand ends at the envelope speed of the next point, which caps it anyway. The others
    end below the cap only at a limit of the car: in the forward pass (`mode` +1) driving at the traction or
    power limit (or rolling where neither pulls), in the backward pass (-1) braking at the tyres' limit. There
    the next speed is `step`'s (the same operations), with a fraction of its operations to differentiate.
    """
    lim = _limits(vehicle, table, p, v, mode)
    if mode == 1:
        ax_com = jnp.where(lim.traction > 0, minimum(lim.traction, lim.power), 0.0)
        meets_demand = (lim.needed < 0) | ((lim.needed <= lim.traction) & (lim.needed <= lim.power))
    else:
        ax_com = lim.braking
        meets_demand = (lim.needed >= 0) | (lim.braking <= lim.needed)
    return _next_speed(p, v, ax_com + lim.drag, mode), meets_demand


def _rotate(a, shift):
    """`jnp.roll(a, shift, axis=-1)` for a traced `shift`, by the same concatenation and dynamic slice. `jnp.roll`
    first tries to read the shift as a Python integer, and the failed try formats an error message that walks
    the whole computation traced so far: about 25 ms a call in a lap's gradient, which rotates 18 times."""
    n = a.shape[-1]
    shift = jnp.remainder(jnp.asarray(shift, jnp.int32), n)
    return jax.lax.dynamic_slice_in_dim(jnp.concatenate([a, a], axis=-1), n - shift, n, axis=-1)


def _pass_order(a, start, backward: bool):
    """`a` (mesh order on its last axis) in the order a pass from point `start` visits the points: onwards
    (wrapping round a closed track) or, `backward`, back from it. A rotation, not a gather."""
    n = a.shape[-1]
    return _rotate(a[..., ::-1], start - n + 1) if backward else _rotate(a, -start)


def _mesh_order(a, start, backward: bool):
    """Inverse of `_pass_order`: a pass's values (pass order) back in mesh order (the backward order is its own
    inverse)."""
    return _pass_order(a, start, backward) if backward else _rotate(a, start)


MODES = (1, -1)  # the forward and the backward pass, in the order `run_passes` stacks them


class _PassParams(NamedTuple):
    """Everything the two passes depend on besides their start speeds (what their tangent rule differentiates):
    the inputs in mesh order, stacked (forward pass, backward pass) on a leading axis, and the point each pass
    starts from, shape (2,). The loops of one pass take `of_pass`'s."""

    vehicle: Vehicle
    table: TractiveTable
    top_speed: jnp.ndarray
    inputs: PointInputs
    start: jnp.ndarray

    def of_pass(self, k: int) -> "_PassParams":
        """The parameters of pass `k` alone (inputs shape (n,), a scalar start)."""
        return self._replace(inputs=jax.tree.map(lambda a: a[k], self.inputs), start=self.start[k])


def _cap(p: PointInputs, flat_apex: bool):
    """Speed cap at the next point (m/s): its envelope speed, and after an apex with `flat_apex` the apex's."""
    return jnp.where(p.apex, jnp.minimum(p.v_max_next, p.v_max), p.v_max_next) if flat_apex else p.v_max_next


def _capped_step(theta: _PassParams, p: PointInputs, v, mode: int, flat_apex: bool):
    """The speed (m/s) a pass carries from a point with inputs `p` at speed `v` to the next point."""
    v_next = step(theta.vehicle, theta.table, theta.top_speed, p, v, mode)[0]
    return jnp.minimum(v_next, _cap(p, flat_apex))


def _scan_speeds(theta: _PassParams, v_start, mode: int, flat_apex: bool):
    """Speed (m/s) at each point of the pass (mesh order), by a `lax.scan` that records nothing else.

    Each step reads its point's inputs from the mesh-order arrays instead of ten arrays rotated into pass order
    first: one compiled lap is about 10 % faster. One recorded output keeps the loop small enough for XLA:CPU
    to compile it as a single kernel; the other channels are evaluated afterwards at all points at once. Under
    `vmap` the cases go through `_common_point_speeds` instead (`_batched_scan`).
    """
    n = theta.inputs.dx.shape[0]

    def body(v, j):
        point = (theta.start + mode * j) % n
        p = jax.tree.map(lambda a: a[point], theta.inputs)
        return _capped_step(theta, p, v, mode, flat_apex), v

    v = jax.lax.scan(body, v_start, jnp.arange(n))[1]
    return _mesh_order(v, theta.start, mode == -1)


def _common_point_speeds(theta: _PassParams, batched: _PassParams, v_start, cases: int, mode: int, flat_apex: bool):
    """`_scan_speeds` of a batch of cases with their own start points (`theta.start`, shape (cases,)), mesh order,
    shape (n, cases).

    Every case steps through the same point at once, so a step reads one row of the point-major inputs instead
    of gathering each case's point (a 1024-car float32 sweep ran about 1.4x as fast on one core). The loop
    starts at the start point of one case and runs on until every case has made its n steps from its own
    start: n + K steps, K the largest distance (in pass order) from that point to a case's start. The point
    chosen is the start that follows the widest gap between the cases' starts round the lap, which makes K
    smallest (0 when every case starts at the same point, as in most sweeps). A case's speed is set to its
    start speed when the loop reaches its start, and its record is written only during its own n steps, so
    each case gets exactly its own pass.
    """
    n = theta.inputs.dx.shape[-1]
    start = theta.start
    ordered = jnp.sort(start)
    gap = jnp.diff(ordered, prepend=ordered[-1] - n)  # from the previous start round the lap to each
    if mode == -1:
        gap = jnp.roll(gap, -1)  # to the next one: a backward pass reaches it last
    widest = jnp.argmax(gap)
    origin, extra = ordered[widest], n - gap[widest]
    offset = (mode * (start - origin)) % n  # steps from the loop's first point to each case's start
    inputs = jax.tree.map(lambda a, b: a.T if b else a, theta.inputs, batched.inputs)  # point-major
    axes = _in_axes(batched)
    car = theta._replace(inputs=None, start=None)
    step_cases = jax.vmap(
        lambda th, p, v: _capped_step(th, p, v, mode, flat_apex),
        in_axes=(axes._replace(inputs=None, start=None), axes.inputs, 0),
    )
    v_start = jnp.broadcast_to(v_start, (cases,))

    def body(state):
        j, v, record = state
        point = (origin + mode * j) % n
        v = jnp.where(j == offset, v_start, v)
        record = record.at[point].set(jnp.where(j < offset + n, v, record[point]))
        p = jax.tree.map(lambda a: a[point], inputs)
        return j + 1, step_cases(car, p, v), record

    record = jnp.zeros((n, cases), v_start.dtype)
    return jax.lax.while_loop(lambda state: state[0] < n + extra, body, (0, v_start, record))[2]


def _in_axes(batched):
    """`vmap` axes of a `custom_vmap` rule's arguments: 0 where `batched` (its flags) is True, else None."""
    return jax.tree.map(lambda b: 0 if b else None, batched)


@functools.cache
def _batched_scan(mode: int, flat_apex: bool):
    """`_scan_speeds` with a `vmap` rule: cases with their own start points step through the points together
    (`_common_point_speeds`); cases that share one start are mapped as usual (their reads are one row already)."""

    @jax.custom_batching.custom_vmap
    def speeds(theta: _PassParams, v_start):
        return _scan_speeds(theta, v_start, mode, flat_apex)

    @speeds.def_vmap
    def _rule(cases, in_batched, theta, v_start):
        batched = in_batched[0]
        if not batched.start:
            scan = functools.partial(_scan_speeds, mode=mode, flat_apex=flat_apex)
            return jax.vmap(scan, in_axes=_in_axes(in_batched))(theta, v_start), True
        return _common_point_speeds(theta, batched, v_start, cases, mode, flat_apex).T, True

    return speeds


def _scan_both(theta: _PassParams, v_start, flat_apex: bool, scan=None):
    """Both passes' speeds, mesh order, shape (2, n), each by its own loop (`scan`, default `_batched_scan`)."""
    scan = scan or (lambda th, v, mode: _batched_scan(mode, flat_apex)(th, v))
    return jnp.stack([scan(theta.of_pass(k), v_start[k], mode) for k, mode in enumerate(MODES)])


@functools.partial(jax.custom_jvp, nondiff_argnums=(2,))
def _speeds(theta: _PassParams, v_start, flat_apex: bool):
    return _scan_both(theta, v_start, flat_apex)


def _speeds_jvp(flat_apex: bool, primals, tangents):
    """Tangents of both passes' speeds as linear recurrences dv[j+1] = a[j] dv[j] + b[j].

    v[j+1] = min(g(v[j], theta), cap[j](theta)): where the step is not capped, a[j] = dg/dv and b[j] = dg/dtheta
    theta_dot, and where it is, a[j] = 0 and b[j] = d cap[j]. A step that meets its demand reaches the cap (round-
    off may leave it a hair below, where the derivative through the demand is that of the cap), so it counts as
    capped, and g is differentiated only where the car is at a limit (`_step_at_limit`, a fraction of the step's
    operations: reverse mode through it was about 4 % of a lap's gradient faster). It is re-evaluated at the
    primal speeds of all points of each pass at once: one `jvp` along the speed gives every a[j], one along the
    parameter tangent every b[j] (both passes in one evaluation, each computing the other's branch too, ran
    forward mode about 15 % faster but reverse mode 2-5 % slower). The step is element-wise, so it runs in mesh
    order and only its outputs are rotated into pass order. At an exact tie of the step and its cap each branch
    gets half (as `jnp.minimum` is differentiated). The recurrences are one `_recurrence_scan`; the rule is linear
    in the tangents, so reverse mode transposes it.
    """
    theta, v_start = primals
    theta_dot, v_start_dot = tangents[0], instantiate(tangents[1], v_start)
    v_mesh = _scan_both(theta, v_start, flat_apex)

    def next_speed(th: _PassParams, speed):
        """(next speed at the car's limit, whether the step meets its demand, cap) from every point of both
        passes at the speeds `speed`, mesh order, m/s."""
        passes = [th.of_pass(k).inputs for k in range(len(MODES))]
        limited, meets_demand = zip(
            *(_step_at_limit(th.vehicle, th.table, p, v, mode) for p, v, mode in zip(passes, speed, MODES))
        )
        return jnp.stack(limited), jnp.stack(meets_demand), _cap(th.inputs, flat_apex)

    points = v_mesh.shape[-1:]
    (reached, meets, cap), (d_reached, _, d_cap) = jvp_of_live(
        lambda th: next_speed(at_points(th, points), v_mesh), theta, theta_dot
    )
    mesh_slope = jax.jvp(lambda speed: next_speed(theta, speed)[0], (v_mesh,), (jnp.ones_like(v_mesh),))[1]
    # Each rotated into pass order on its own: stacked and rotated together, the step's evaluation was fused into
    # the stack, and the gradients ran 5-8 % slower on two cores.
    v, reached, cap, slope, meets, d_reached, d_cap = (
        _per_pass(_pass_order, x, theta.start) for x in (v_mesh, reached, cap, mesh_slope, meets, d_reached, d_cap)
    )
    # v[j + 1] is min(reached[j], cap[j]): below the cap it was not capped; at it, capped or (rarely) a tie.
    capped = jnp.where(v[:, 1:] < cap[:, :-1], 0.0, jnp.where(reached[:, :-1] == cap[:, :-1], 0.5, 1.0))
    capped = jnp.where(meets[:, :-1], 1.0, capped)  # at the cap but for round-off
    a = (1 - capped) * slope[:, :-1]
    b = (1 - capped) * d_reached[:, :-1] + capped * d_cap[:, :-1]
    dv = _recurrence_scan(a.T, b.T, v_start_dot).T
    dv = jnp.concatenate([v_start_dot.astype(dv.dtype)[:, None], dv], axis=1)
    return v_mesh, _per_pass(_mesh_order, dv, theta.start)


_speeds.defjvp(_speeds_jvp, symbolic_zeros=True)


def _per_pass(reorder, a, start):
    """`reorder` (`_pass_order` or `_mesh_order`) applied to each pass's row of `a` (shape (2, ..., n), forward
    pass first), from that pass's `start`."""
    return jnp.stack([reorder(a_k, start[k], mode == -1) for k, (a_k, mode) in enumerate(zip(jnp.unstack(a), MODES))])


def _recurrence_scan(a, b, x0):
    """x[j] = a[j] x[j-1] + b[j] with x[-1] = x0, by a `lax.scan` with a multiply-add body.

    On XLA:CPU this small loop compiles to one kernel; `lax.associative_scan` over the affine maps was measured
    2-3x slower to compile and no faster to run (one pass of the 1825-point endurance mesh, reverse and
    forward mode).
    """
    return jax.lax.scan(lambda x, ab: (ab[0] * x + ab[1],) * 2, jnp.asarray(x0, b.dtype), (a, b))[1]


_PLAIN_SCAN_AD = False  # read at trace time; True differentiates through the scans instead of `_speeds_jvp`


def run_passes(vehicle: Vehicle, table: TractiveTable, top_speed, inputs: PointInputs, start, v_start, flat_apex):
    """The speeds (m/s, mesh order, shape (2, n)) of the forward and the backward pass (`MODES`), each from its
    point `start[k]` at speed `v_start[k]` (m/s) over its `inputs` (mesh order, stacked forward, backward on a
    leading axis).

    The speed carried to the next point is the reachable speed, capped by the envelope there (OpenLAP stops a
    pass that would overshoot; capping instead keeps it a fixed-length scan, and the final minimum is the same).
    With `flat_apex`, the point after an envelope apex keeps the apex speed (OpenLAP's flat three-point apex).
    The speeds come from scans whose derivative is the linear-recurrence rule `_speeds_jvp` (about the cost
    of the passes for any number of tangents).
    """
    theta = _PassParams(vehicle, table, top_speed, inputs, jnp.asarray(start))
    v_start = jnp.asarray(v_start)
    if _PLAIN_SCAN_AD:
        return _scan_both(theta, v_start, flat_apex, lambda th, v, mode: _scan_speeds(th, v, mode, flat_apex))
    return _speeds(theta, v_start, flat_apex)


def pass_channels(vehicle: Vehicle, table: TractiveTable, top_speed, inputs: PointInputs, v, mode: int) -> StepOutput:
    """A pass's channels at its speeds `v` (m/s, mesh order): functions of the speed at the same point, evaluated
    at all points at once."""
    _, ax, ay, throttle, brake = step(vehicle, table, top_speed, inputs, v, mode)
    return StepOutput(v, ax, ay, throttle, brake)
