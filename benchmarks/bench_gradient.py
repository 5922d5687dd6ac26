"""Gradient cost: the lap time and its gradients against one lap, central differences and a compiled Numba loop.

Run by hand: `python benchmarks/bench_gradient.py [--shared ../shared] [--no-plain] [--json out.json]`. Uses the
FSAE Car @ 2019 Endurance reference case at 1 m (1825 points) when the shared data is present, else the bundled
example at 1 m; float64. Everything is measured in one process, and the calls are timed in interleaved rounds
(best of all rounds), so the ratios hold on a busy machine even where the absolute times do not.

Rows: one compiled lap (`jaxlap.lap_time`, and with `openlap_compat=True`, the algorithm of the Numba loop);
the Numba loop (`benchmarks/numba_lap.py`); `jax.grad` and `jax.jacfwd` of `jaxlap.lap_time` w.r.t. 5 parameters
(mass, cl, cd, mu_y, final_drive) and `jax.grad` w.r.t. every parameter (vectors included), each with its compile
time (`jaxlap.lap_time`'s derivative in either mode is one reverse-mode gradient, `sensitivity.OnePointGradient`);
`jax.jacfwd` of the lap time of `jaxlap.solve` (forward-mode tangents through the solver, as
`jaxlap.sensitivities` runs them); the same gradients with plain AD through the pass scans (the solver's private
`_PLAIN_SCAN_AD`, the "before"); central differences of the same parameters as one `vmap` of 2 laps per parameter
entry; the cornering envelope alone (value and reverse-mode derivative w.r.t. the 5 parameters); and the lap and
both gradients compiled with `sensitivity.one_point_compiler_options()`, as jaxlap's own calls at one point are
(an eager `lap_time`, an eager `jax.grad` of it, `sensitivities`; their trace column is not a first trace, JAX
reuses what it traced for the rows above). Every other row is compiled at XLA's defaults, as a user's own
`jax.jit` is.
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from jax.flatten_util import ravel_pytree  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import jaxlap  # noqa: E402
import sensitivity  # noqa: E402
import solver  # noqa: E402
import solver._passes as passes  # noqa: E402
from benchmarks import numba_lap  # noqa: E402
from benchmarks.cases import endurance_case  # noqa: E402

FIVE = ("mass", "cl", "cd", "mu_y", "final_drive")
FD_STEP = 1e-6  # relative central-difference step (the tractive table is piecewise linear on a ~1e-3 scale)


def compiled(fn, *args, options=None):
    """(compiled function, trace + lower seconds, XLA compile seconds), compiled with the XLA `options` (None:
    XLA's defaults, as in a user's own `jax.jit`)."""
    t0 = time.perf_counter()
    lowered = jax.jit(fn).lower(*args)
    t1 = time.perf_counter()
    exe = lowered.compile(compiler_options=options)
    return exe, t1 - t0, time.perf_counter() - t1


def best_times(calls: dict, rounds: int, repeats: int) -> dict:
    """Best wall time (s) of each call over interleaved rounds."""
    best = {name: np.inf for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            for _ in range(repeats):
                t0 = time.perf_counter()
                jax.block_until_ready(call())
                best[name] = min(best[name], time.perf_counter() - t0)
    return best


def central_differences(fn, x):
    """Central differences of `fn` at the flat vector `x`, all 2 len(x) laps in one `vmap`."""
    h = FD_STEP * jnp.maximum(jnp.abs(x), 1e-3)
    e = jnp.diag(h)
    values = jax.vmap(fn)(jnp.concatenate([x + e, x - e]))
    return (values[: x.size] - values[x.size :]) / (2 * h)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=str(ROOT.parent / "shared"))
    ap.add_argument("--no-plain", action="store_true", help="skip plain AD through the scans (slow to compile)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json")
    args = ap.parse_args()
    car, track = endurance_case(Path(args.shared))
    params = {k: jnp.asarray(v, jnp.float64) for k, v in jaxlap.params(car).items()}
    x_all, unravel = ravel_pytree(params)
    x_five = jnp.stack([params[n] for n in FIVE])

    # The car and the track are arguments of every compiled function, as in `jaxlap.lap_time(car, track)`: closed
    # over, they would be constants that XLA folds (the tractive table, the road, every unswept number), which
    # makes a lap about 20 % faster than any user's call.
    def lap_five(x, car, track):
        return jaxlap.lap_time(jaxlap.with_params(car, **dict(zip(FIVE, x))), track)

    def lap_all(x, car, track):
        return jaxlap.lap_time(jaxlap.with_params(car, **unravel(x)), track)

    def solved_five(x, car, track):
        car = jaxlap.with_params(car, **dict(zip(FIVE, x)))
        return jaxlap.solve(car, track, channels=False).solution.lap_time

    def lap_openlap(x, car, track):
        return jaxlap.lap_time(jaxlap.with_params(car, **dict(zip(FIVE, x))), track, openlap_compat=True)

    def envelope(x, car, track):
        vehicle = jaxlap.with_params(car, **dict(zip(FIVE, x))).vehicle
        table = solver.tractive_table(vehicle)
        return solver.cornering_envelope(vehicle, track.mesh, table, solver.rev_limited_top_speed(vehicle)).speed

    def envelope_sum(x, car, track):
        return jnp.sum(track.mesh.dx / envelope(x, car, track))

    def differences(lap):
        return lambda x, car, track: central_differences(lambda y: lap(y, car, track), x)

    rows = {}  # name -> (function, argument, trace s, compile s)

    def add(name, fn, x, options=None):
        exe, t_trace, t_compile = compiled(fn, x, car, track, options=options)
        rows[name] = (exe, x, t_trace, t_compile)
        print(f"compiled {name:34s} trace {t_trace:6.2f} s  compile {t_compile:6.2f} s", flush=True)

    # The first gradient compiled in this process is the 5-parameter one (its compile time is the target).
    add("grad, 5 parameters", jax.grad(lap_five), x_five)
    add("lap", lap_five, x_five)
    add("lap, openlap_compat", lap_openlap, x_five)
    add("jacfwd, 5 parameters", jax.jacfwd(lap_five), x_five)
    add("jacfwd of solve, 5 parameters", jax.jacfwd(solved_five), x_five)
    add("grad, every parameter", jax.grad(lap_all), x_all)
    add("central differences, 5 parameters", differences(lap_five), x_five)
    add("central differences, every parameter", differences(lap_all), x_all)
    add("envelope", envelope, x_five)
    add("envelope, vjp (5 parameters)", jax.grad(envelope_sum), x_five)
    # What jaxlap's own calls at one point run (an eager `lap_time`, an eager `jax.grad` of it, `sensitivities`).
    one_point = sensitivity.one_point_compiler_options()
    add("one-point options: lap", lap_five, x_five, one_point)
    add("one-point options: grad, 5 parameters", jax.grad(lap_five), x_five, one_point)
    add("one-point options: grad, every parameter", jax.grad(lap_all), x_all, one_point)
    if not args.no_plain:
        # The flag is read at trace time; clearing the caches makes jaxlap's inner jit trace the passes again.
        passes._PLAIN_SCAN_AD = True
        jax.clear_caches()
        add("plain AD: grad, 5 parameters", jax.grad(lap_five), x_five)
        add("plain AD: jacfwd of solve, 5 parameters", jax.jacfwd(solved_five), x_five)
        add("plain AD: grad, every parameter", jax.grad(lap_all), x_all)
        passes._PLAIN_SCAN_AD = False
        jax.clear_caches()

    numba_args = numba_lap.prepare(car.vehicle, track.mesh)

    def numba_call():
        return numba_lap.lap_time_arrays(*numba_args[:4], *numba_args[4], numba_args[5])

    t0 = time.perf_counter()
    numba_value = numba_call()
    numba_compile = time.perf_counter() - t0  # includes loading Numba's on-disk cache when present

    # Checks: the gradients agree with each other and with central differences; Numba equals the JAX lap.
    grad5 = np.asarray(rows["grad, 5 parameters"][0](x_five, car, track))
    fd5 = np.asarray(rows["central differences, 5 parameters"][0](x_five, car, track))
    fwd5 = np.asarray(rows["jacfwd of solve, 5 parameters"][0](x_five, car, track))
    grad_all = np.asarray(rows["grad, every parameter"][0](x_all, car, track))
    fd_all = np.asarray(rows["central differences, every parameter"][0](x_all, car, track))
    jax_openlap = float(rows["lap, openlap_compat"][0](x_five, car, track))
    scale = float(rows["lap"][0](x_five, car, track)) / np.maximum(np.abs(np.asarray(x_all)), 1e-3)
    finite = np.isfinite(fd_all)
    checks = {
        "grad vs jacfwd of solve, max rel": float(np.max(np.abs(grad5 - fwd5) / np.abs(fwd5))),
        "grad vs central differences (5), max rel": float(np.max(np.abs(grad5 - fd5) / np.abs(fd5))),
        "grad vs central differences (every), max |diff| / (T/|x|)": float(
            np.max((np.abs(grad_all - fd_all) / scale)[finite])
        ),
        "entries without central differences (a step leaves the parameter's range)": int(np.sum(~finite)),
        "Numba vs JAX lap time (openlap_compat), rel": abs(numba_value / jax_openlap - 1),
    }
    if not args.no_plain:
        plain5 = np.asarray(rows["plain AD: grad, 5 parameters"][0](x_five, car, track))
        plain_all = np.asarray(rows["plain AD: grad, every parameter"][0](x_all, car, track))
        checks["rule vs plain AD (5), max rel"] = float(np.max(np.abs(grad5 - plain5) / np.abs(plain5)))
        checks["rule vs plain AD (every), max |diff| / (T/|x|)"] = float(np.max(np.abs(grad_all - plain_all) / scale))

    calls = {name: (lambda exe=exe, x=x: exe(x, car, track)) for name, (exe, x, _, _) in rows.items()}
    numba_name = "Numba loop (openlap_compat algorithm)"
    calls[numba_name] = numba_call
    times = best_times(calls, args.rounds, repeats=10)
    lap = times["lap"]

    print(f"\n{car.name} @ {track.name}, {track.n_points} points, float64")
    print(f"{'':42s} {'trace s':>8s} {'compile s':>9s} {'call ms':>9s} {'x lap':>7s}")
    for name, t in times.items():
        t_trace, t_compile = rows[name][2:] if name in rows else (np.nan, numba_compile)
        print(f"{name:42s} {t_trace:8.2f} {t_compile:9.2f} {t * 1e3:9.3f} {t / lap:7.2f}")
    print(f"\nlap (openlap_compat) / Numba loop: {times['lap, openlap_compat'] / times[numba_name]:.2f}x")
    one_point_lap = times["one-point options: lap"]
    for name in ("grad, 5 parameters", "grad, every parameter"):
        print(f"one-point options: {name} / one-point lap: {times['one-point options: ' + name] / one_point_lap:.2f}x")
    for name, value in checks.items():
        print(f"{name:60s} {value:.2e}")

    if args.json:
        result = {
            "case": f"{car.name} @ {track.name}",
            "n_points": track.n_points,
            "n_parameters": int(x_all.size),
            "rows": {
                name: {
                    "call_ms": t * 1e3,
                    "ratio_to_lap": t / lap,
                    "trace_s": rows[name][2] if name in rows else None,
                    "compile_s": rows[name][3] if name in rows else numba_compile,
                }
                for name, t in times.items()
            },
            "checks": checks,
            "machine": {
                "cpu": platform.processor() or platform.machine(),
                "cores": os.cpu_count(),
                "python": platform.python_version(),
                "jax": jax.__version__,
            },
        }
        Path(args.json).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
