"""Benchmark: one 41 × 41 yaw moment diagram and the steady-state μ over 10 speeds, values and gradients.

Compares the compiled JAX engine (`ymd.grid`, `ymd.steady_mu`, exact implicit gradients) with a NumPy version of
the same algorithm in the same run (the same four-wheel model with the NumPy Magic Formula of bench_tyre.py,
vectorised over all grid points; the same 32-point bracket, safeguarded Newton and min-error fallback, Newton
derivatives by central differences; the same zero-yaw-moment column roots, steer window and weights; gradients
by central differences over 5 chassis parameters). Also measures how coarse the bracket may be (max |Ay − Ay_400|
against a 400-point bracket). Checks that JAX and NumPy agree, prints a table and writes JSON.

Usage: python benchmarks/bench_ymd.py [--out results.json] [--repeat N] [--float32]
"""

import argparse
import json
import os
import pathlib
import platform
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_tyre import best_of, numpy_fx_fy  # noqa: E402

G = 9.81
CAR = dict(
    mass=280.0, front_mass_fraction=0.47, wheelbase=1.53, cg_height=0.3, track_front=1.22, track_rear=1.18,
    roll_stiffness_front=20000.0, roll_stiffness_rear=17000.0, roll_centre_front=0.03, roll_centre_rear=0.05,
    cl=-3.0, front_aero_fraction=0.45, frontal_area=1.1, air_density=1.2, camber_front=-0.02, camber_rear=-0.01,
    camber_gain_front=0.6, camber_gain_rear=0.5, tyre_pressure_front=83e3, tyre_pressure_rear=83e3,
    tyre_grip_factor=0.75,
)  # fmt: skip
#: Largest |JAX - NumPy| of any case (float64: the gradients' central differences are good to about 1e-7); the
#: run fails above it. float32: the round-off of Ay about 20 m/s^2 and of its gradients.
AGREEMENT, AGREEMENT_FLOAT32 = 1e-6, 1e-2
GRADIENT_PARAMETERS = ("cg_height", "track_front", "roll_stiffness_front", "camber_front", "tyre_grip_factor")
SPEED = 16.0
SPEEDS = np.linspace(6.0, 33.0, 10)


# ---------------------------------------------------------------------------------------------------------------
# NumPy version of the algorithm (friction-mode grip scaling; one tyre on both axles)
# ---------------------------------------------------------------------------------------------------------------
def _np_transfers(c, a, arm, down):
    """Each axle's lateral load transfer (front, rear), N, held to half its load: an axle whose inner wheel lifts
    passes the roll moment it cannot react to the other axle (ymd._model.wheel_loads)."""
    w = c["front_mass_fraction"]
    k_total = c["roll_stiffness_front"] + c["roll_stiffness_rear"]
    tracks = (c["track_front"], c["track_rear"])
    caps, transfers = [], []
    for share, aero, stiffness, rc, track in (
        (w, c["front_aero_fraction"], c["roll_stiffness_front"], c["roll_centre_front"], tracks[0]),
        (1 - w, 1 - c["front_aero_fraction"], c["roll_stiffness_rear"], c["roll_centre_rear"], tracks[1]),
    ):
        caps.append(0.5 * (c["mass"] * G * share + aero * down))
        transfers.append(c["mass"] / track * (arm * stiffness / k_total + share * rc) * a)
    held = [np.clip(t, -cap, cap) for t, cap in zip(transfers, caps)]
    moved = [(transfers[1] - held[1]) * tracks[1] / tracks[0], (transfers[0] - held[0]) * tracks[0] / tracks[1]]
    return [np.clip(t + m, -cap, cap) for t, m, cap in zip(transfers, moved, caps)]


def np_model(c, p, speed, steer, slip, a):
    """Ay_out, N, μ of the four-wheel model; all arguments broadcast (ymd._model.evaluate in NumPy)."""
    w, length = c["front_mass_fraction"], c["wheelbase"]
    down = -0.5 * c["air_density"] * c["cl"] * c["frontal_area"] * speed**2
    arm = c["cg_height"] - (w * c["roll_centre_front"] + (1 - w) * c["roll_centre_rear"])
    k_total = c["roll_stiffness_front"] + c["roll_stiffness_rear"]
    roll = c["mass"] * arm / k_total * a
    yaw_rate = a / (speed * np.cos(slip))
    pg = dict(p, LMUY=p["LMUY"] * c["tyre_grip_factor"], LMUX=p["LMUX"] * c["tyre_grip_factor"])
    fy_total, moment = 0.0, 0.0
    axles = (
        ((1 - w) * length, c["track_front"], w, c["front_aero_fraction"], c["camber_front"], c["camber_gain_front"],
         c["tyre_pressure_front"], steer),
        (-w * length, c["track_rear"], 1 - w, 1 - c["front_aero_fraction"], c["camber_rear"], c["camber_gain_rear"],
         c["tyre_pressure_rear"], 0.0),
    )  # fmt: skip
    transfers = _np_transfers(c, a, arm, down)
    for (x, track, share, aero, camber, gain, pressure, delta), transfer in zip(axles, transfers):
        half_load = 0.5 * (c["mass"] * G * share + aero * down)
        for side, mirror in ((0.5, -1.0), (-0.5, 1.0)):  # left (mirrored), right
            y = side * track
            vx = speed * np.cos(slip) - yaw_rate * y
            vy = speed * np.sin(slip) + yaw_rate * x
            cd, sd = np.cos(delta), np.sin(delta)
            alpha = np.arctan2(vy * cd - vx * sd, vx * cd + vy * sd)
            fz = half_load + mirror * transfer
            gamma = mirror * camber + gain * roll
            _, fy = numpy_fx_fy(pg, fz, 0.0 * fz, mirror * alpha, mirror * gamma, pressure)
            fy = mirror * fy
            fy_total = fy_total + fy * cd
            moment = moment + x * fy * cd + y * fy * sd
    return fy_total / c["mass"], moment, fy_total / (c["mass"] * G + down)


def np_fixed_point(c, p, speed, steer, slip, points=32, steps=6, a_max=40.0):
    """Steady states at broadcast (speed, δ, β): bracket grid, largest-|a| crossing, safeguarded Newton."""
    speed, steer, slip = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (speed, steer, slip)))
    grid = np.linspace(-a_max, a_max, points)
    g = lambda a, s=(...,): np_model(c, p, speed[s], steer[s], slip[s], a)[0] - a  # noqa: E731
    values = g(grid, (..., None))
    change = values[..., :-1] * values[..., 1:] <= 0
    k = np.argmax(np.where(change, np.maximum(np.abs(grid[:-1]), np.abs(grid[1:])), -1.0), axis=-1)
    pick = lambda arr, kk: np.take_along_axis(arr, kk[..., None], -1)[..., 0]  # noqa: E731
    lo, hi, f_lo, f_hi = grid[k], grid[k + 1], pick(values, k), pick(values, k + 1)
    x = np.where(f_hi != f_lo, lo - f_lo * (hi - lo) / np.where(f_hi != f_lo, f_hi - f_lo, 1.0), 0.5 * (lo + hi))
    fx = f_lo
    for _ in range(steps):
        fx = g(x)
        dfx = (g(x + 1e-6) - g(x - 1e-6)) / 2e-6
        keep_lo = np.sign(fx) == np.sign(f_lo)
        lo, f_lo, hi = np.where(keep_lo, x, lo), np.where(keep_lo, fx, f_lo), np.where(keep_lo, hi, x)
        newton = x - fx / np.where(dfx != 0, dfx, np.inf)
        inside = (newton >= np.minimum(lo, hi)) & (newton <= np.maximum(lo, hi))
        x_last, x = x, np.where(inside, newton, 0.5 * (lo + hi))
    k_min = np.argmin(np.abs(values), axis=-1)
    found = change.any(axis=-1)
    a = np.where(found, x_last, grid[k_min] + pick(values, k_min))
    _, n, mu = np_model(c, p, speed, steer, slip, a)
    return a, n, mu, found & (np.abs(np.where(found, fx, 1.0)) <= 1e-3)


def np_ymd_limit(c, p, steer, slip):
    a, _, _, ok = np_fixed_point(c, p, SPEED, steer[:, None], slip[None, :])
    return np.max(np.where(ok, a, -np.inf)), a


def np_steady_mu(c, p, speeds, steer, slip, weighting=16.0, steps=6):
    """ymd.steady_mu in NumPy: column crossings, a joint (Ay, β) Newton with an FD Jacobian, the best column,
    weights."""
    v = speeds[:, None, None]
    a, n, _, ok = np_fixed_point(c, p, v, steer[None, :, None], slip[None, None, :])
    change = (n[..., :-1] * n[..., 1:] <= 0) & ok[..., :-1] & ok[..., 1:]
    k = np.argmax(np.where(change, n[..., 1:] - n[..., :-1], -np.inf), axis=-1)
    pick = lambda arr, kk: np.take_along_axis(arr, kk[..., None], -1)[..., 0]  # noqa: E731
    n_lo, n_hi = pick(n, k), pick(n, k + 1)
    t = np.where(n_lo != n_hi, n_lo / np.where(n_lo != n_hi, n_lo - n_hi, 1.0), 0.5)
    lo, hi = slip[k], slip[k + 1]
    z = np.stack([pick(a, k) + t * (pick(a, k + 1) - pick(a, k)), lo + t * (hi - lo)])
    scale = c["mass"] * c["wheelbase"]
    vv, dd = speeds[:, None], steer[None, :]

    def residual(z):
        ay, yaw, _ = np_model(c, p, vv, dd, z[1], z[0])
        return np.stack([ay - z[0], yaw / scale])

    low = np.stack([np.full_like(lo, -40.0), np.minimum(lo, hi)])
    high = np.stack([np.full_like(lo, 40.0), np.maximum(lo, hi)])
    for _ in range(steps):
        r = residual(z)
        jac = np.stack([(residual(z + e) - residual(z - e)) / 2e-7 for e in np.eye(2)[:, :, None, None] * 1e-7], 1)
        det = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
        det = np.where(det != 0, det, np.inf)
        step = np.stack([jac[1, 1] * r[0] - jac[0, 1] * r[1], -jac[1, 0] * r[0] + jac[0, 0] * r[1]]) / det
        z = np.clip(z - step, low, high)
    r = residual(z)
    found = change.any(-1) & (np.abs(r[0]) <= 1e-3) & (z[1] > low[1]) & (z[1] < high[1])
    mu = np_model(c, p, vv, dd, z[1], z[0])[2]
    best = np.max(np.where(found, mu, -np.inf), axis=-1)  # every steer column (ymd.steady_mu's default)
    best = np.where(np.isfinite(best), best, 0.0)  # a speed without a steady state: weight 0
    weights = weighting / np.maximum(np.abs(speeds - weighting), 1.0) * (np.asarray(best) != 0)
    return float(np.sum(weights * np.asarray(best)) / np.sum(weights)), np.asarray(best)


def np_gradient(fn, c, names, rel=1e-6):
    """Central differences of fn(c) over the named chassis numbers."""
    grad = []
    for name in names:
        h = rel * abs(c[name])
        up, dn = dict(c, **{name: c[name] + h}), dict(c, **{name: c[name] - h})
        grad.append((fn(up) - fn(dn)) / (2 * h))
    return np.asarray(grad)


# ---------------------------------------------------------------------------------------------------------------
def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="bench_ymd.json")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--float32", action="store_true", help="run JAX in float32 (default float64)")
    args = parser.parse_args()

    import jax

    jax.config.update("jax_enable_x64", not args.float32)
    import equinox as eqx
    import jax.numpy as jnp

    import tyre
    import ymd
    from jaxlap import examples

    dtype = jnp.float32 if args.float32 else jnp.float64
    model = tyre.load_tir(examples.tyre)
    chassis = ymd.Chassis(**{k: jnp.asarray(v, dtype) for k, v in CAR.items()}, tyre_front=model, tyre_rear=model)
    chassis = jax.tree.map(lambda x: jnp.asarray(x, dtype) if eqx.is_inexact_array_like(x) else x, chassis)
    p = {k: float(v) for k, v in tyre.right_hand(model).params.items()}  # the car's right-hand tyre, as ymd's
    steer41, slip41 = np.deg2rad(np.linspace(-12, 12, 41)), np.deg2rad(np.linspace(-8, 8, 41))
    steer_mu, slip_mu = np.deg2rad(np.linspace(0, 20, 21)), np.deg2rad(np.linspace(-15, 15, 31))
    j = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    options = ymd.Options()

    def with_values(values):
        return eqx.tree_at(lambda c: tuple(getattr(c, n) for n in GRADIENT_PARAMETERS), chassis, tuple(values))

    def ymd_limit(values, opts=options):
        points = ymd.grid(with_values(values), j(SPEED), j(steer41), j(slip41), opts)
        return jnp.max(jnp.where(points.converged, points.lat_acc, -jnp.inf))

    def steady(values):
        return ymd.steady_mu(with_values(values), j(SPEEDS), j(16.0), j(steer_mu), j(slip_mu), options).mu

    p0 = jnp.stack([j(CAR[n]) for n in GRADIENT_PARAMETERS])
    cases = {
        "YMD 41x41 at 16 m/s (limit Ay)": ymd_limit,
        "grad limit Ay (5 params, reverse)": jax.grad(ymd_limit),
        "steady mu, 10 speeds x 21 x 31": steady,
        "grad steady mu (5 params, reverse)": jax.grad(steady),
    }
    rows, jax_values = [], {}
    for label, fn in cases.items():
        t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(p0).compile()
        compile_s = time.perf_counter() - t0
        jax_values[label] = np.asarray(compiled(p0))
        run_s = best_of(lambda: jax.block_until_ready(compiled(p0)), args.repeat)
        rows.append({"method": f"jax {label}", "compile_s": compile_s, "run_s": run_s})

    np_rows, np_values = [], {}
    np_cases = {
        "YMD 41x41 at 16 m/s (limit Ay)": lambda: np_ymd_limit(CAR, p, steer41, slip41)[0],
        "grad limit Ay (5 params, reverse)": lambda: np_gradient(
            lambda c: np_ymd_limit(c, p, steer41, slip41)[0], CAR, GRADIENT_PARAMETERS
        ),
        "steady mu, 10 speeds x 21 x 31": lambda: np_steady_mu(CAR, p, SPEEDS, steer_mu, slip_mu)[0],
        "grad steady mu (5 params, reverse)": lambda: np_gradient(
            lambda c: np_steady_mu(c, p, SPEEDS, steer_mu, slip_mu)[0], CAR, GRADIENT_PARAMETERS
        ),
    }
    for label, fn in np_cases.items():
        np_values[label] = np.asarray(fn())
        repeat = 1 if "grad" in label else max(2, args.repeat // 2)
        label_np = label.replace("reverse", "central differences")
        np_rows.append({"method": f"numpy {label_np}", "compile_s": 0.0, "run_s": best_of(fn, repeat)})

    # How coarse may the bracket be? Ay on the 41 × 41 grid against a 400-point bracket, at two speeds.
    bracket = []
    for speed in (6.0, SPEED):
        fine = options._replace(bracket_points=400)
        reference = jax.jit(lambda: ymd.grid(chassis, j(speed), j(steer41), j(slip41), fine))()
        for n_points in (8, 12, 16, 24, 32, 64):
            opts = options._replace(bracket_points=n_points)
            fn = jax.jit(lambda: ymd.grid(chassis, j(speed), j(steer41), j(slip41), opts))
            got = fn()
            run_s = best_of(lambda: jax.block_until_ready(fn()), args.repeat)
            both = np.asarray(got.converged & reference.converged)
            err = float(np.max(np.abs(np.asarray(got.lat_acc - reference.lat_acc))[both]))
            bracket.append(
                {
                    "speed_m_s": speed,
                    "bracket_points": n_points,
                    "max_abs_err_m_s2": err,
                    "converged": float(np.mean(np.asarray(got.converged))),
                    "run_s": run_s,
                }
            )

    agreement = {label: float(np.max(np.abs(jax_values[label] - np_values[label]))) for label in cases}
    print(f"ymd benchmark, {jnp.dtype(dtype).name}; max |JAX - NumPy| per case: {agreement}")
    print(f"{'method':62s} {'compile [s]':>12s} {'run [ms]':>10s}")
    for r in rows + np_rows:
        print(f"{r['method']:62s} {r['compile_s']:12.2f} {1e3 * r['run_s']:10.1f}")
    print("bracket points vs a 400-point bracket (41 x 41, steer +-12 deg, slip +-8 deg):")
    for b in bracket:
        print(
            f"  {b['speed_m_s']:4g} m/s, {b['bracket_points']:4d} points: max |dAy| {b['max_abs_err_m_s2']:.1e} m/s^2, "
            f"converged {100 * b['converged']:.1f} %, {1e3 * b['run_s']:.1f} ms"
        )
    result = {
        "benchmark": "ymd 41x41 YMD and steady mu over 10 speeds",
        "dtype": jnp.dtype(dtype).name,
        "values": {k: np.asarray(v).tolist() for k, v in jax_values.items()},
        "max_abs_diff_jax_numpy": agreement,
        "rows": rows + np_rows,
        "bracket": bracket,
        "machine": {
            "platform": platform.platform(),
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
            "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "python": platform.python_version(),
            "jax": jax.__version__,
            "numpy": np.__version__,
        },
    }
    pathlib.Path(args.out).write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    off = {k: v for k, v in agreement.items() if not v <= (AGREEMENT_FLOAT32 if args.float32 else AGREEMENT)}
    if off:  # the reference no longer computes the engine's algorithm: its timings compare nothing
        raise SystemExit(f"JAX and the NumPy reference disagree: {off}")


if __name__ == "__main__":
    main()
