"""Lap solver timings: compile time, one compiled lap, vmap over 1/64/1024 cars, gradient cost, vs a NumPy loop.

Run by hand: `python benchmarks/bench_lap.py [--shared ../shared] [--json out.json]`. Uses the FSAE Car @ 2019
Endurance reference case at 1 m (1825 points) when the shared data is present, else the bundled example at 1 m.
"""

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import jaxlap  # noqa: E402
import solver  # noqa: E402
from benchmarks._report import print_and_save  # noqa: E402
from benchmarks.cases import endurance_case  # noqa: E402
from solver._lap import _strict_minima  # noqa: E402
from tests.solver.numpy_lap import lap as numpy_lap  # noqa: E402


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[2] / "shared"))
    ap.add_argument("--json")
    args = ap.parse_args()
    shared = Path(args.shared)
    car, track = endurance_case(shared)
    vehicle, mesh = car.vehicle, track.mesh
    results = {"case": f"{car.name} @ {track.name}", "n_points": track.n_points}

    # The car and the mesh are arguments of every compiled function (closed over, XLA would fold them as constants,
    # which no user's call gets).
    lap = jax.jit(lambda v, mesh: solver.solve_lap(v, mesh).lap_time)
    t0 = time.perf_counter()
    compiled = lap.lower(vehicle, mesh).compile()
    results["compile_s"] = time.perf_counter() - t0
    results["lap_ms"] = best_of(lambda: compiled(vehicle, mesh), 50) * 1e3

    # NumPy loop of the same passes (envelope and table precomputed, as they are vectorised work in both).
    table = solver.tractive_table(vehicle)
    env = solver.cornering_envelope(vehicle, mesh, table, solver.rev_limited_top_speed(vehicle))
    apex = np.asarray(_strict_minima(env.speed))
    args_np = (vehicle, mesh, np.asarray(env.speed), np.asarray(table.speed), np.asarray(table.force), apex)
    results["numpy_loop_ms"] = best_of(lambda: numpy_lap(*args_np), 5) * 1e3

    masses = {b: jnp.linspace(230.0, 270.0, b) for b in (1, 64, 1024)}
    batched = jax.jit(
        jax.vmap(
            lambda m, c, mesh: solver.solve_lap(jaxlap.with_params(c, mass=m).vehicle, mesh).lap_time, (0, None, None)
        )
    )
    for b, m in masses.items():
        batched(m, car, mesh).block_until_ready()
        results[f"vmap_{b}_laps_per_s"] = b / best_of(lambda: batched(m, car, mesh), 5 if b < 1024 else 3)

    grad = jax.jit(jax.grad(lambda c, t: jaxlap.lap_time(c, t)))
    jax.block_until_ready(grad(car, track))
    results["grad_all_params_ms"] = best_of(lambda: grad(car, track), 10) * 1e3
    names = ("cl", "mass", "final_drive")
    fwd = jax.jit(jax.jacfwd(lambda x, c, t: jaxlap.lap_time(jaxlap.with_params(c, **dict(zip(names, x))), t)))
    x0 = jnp.array([float(jaxlap.params(car)[n]) for n in names])
    fwd(x0, car, track).block_until_ready()
    results["jacfwd_3_params_ms"] = best_of(lambda: fwd(x0, car, track), 10) * 1e3

    results["machine"] = {
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "dtype": "float64",
    }
    print_and_save(results, args.json, float_format=".4g")
    print(f"speed-up vs NumPy loop: {results['numpy_loop_ms'] / results['lap_ms']:.1f}x")


if __name__ == "__main__":
    main()
