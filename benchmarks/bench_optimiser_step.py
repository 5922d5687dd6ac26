"""Cost of one optimiser step against one gradient: Adam and optax's L-BFGS (zoom line search), starts in a vmap.

Run by hand: `python benchmarks/bench_optimiser_step.py [--shared ../shared] [--starts 4] [--json out.json]`.
Same case as `bench_gradient.py` (float64), optimising `final_drive`. Measured in one process, in interleaved
rounds (best of all rounds):
  * the value and gradient of the lap time of every start (`jax.vmap` of `jax.value_and_grad`);
  * one step of `sensitivity.minimise`'s compiled step with Adam (starts in a vmap) and with L-BFGS (starts one
    after another), after 5 steps so the L-BFGS memory is filled.
An L-BFGS step runs a line search, so it costs several gradients; the ratio says how many.
"""

import argparse
import os
import platform
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import sensitivity  # noqa: E402
import sensitivity._optimise as engine  # noqa: E402
from benchmarks._report import print_and_save  # noqa: E402
from benchmarks.bench_gradient import best_times  # noqa: E402
from benchmarks.cases import endurance_case  # noqa: E402
from jaxlap._sweep import lap_context, lap_times  # noqa: E402


def step_function(method: str, starts: dict, context, box: dict):
    """A no-argument call of one compiled optimiser step from a state 5 steps in."""
    projected = method == "adam"
    opt = engine._optimizer(method, 0.05, 100)
    step = engine._stepper(lap_times, opt, method == "lbfgs", projected)
    w = engine._to_box(starts, box, projected)
    state = engine._initialiser(opt)(w)
    active = jnp.ones(next(iter(w.values())).shape[0], bool)
    for _ in range(5):
        w, state, _, _ = step(w, state, active, ((), context), box)
    return lambda: step(w, state, active, ((), context), box)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=str(ROOT.parent / "shared"))
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json")
    args = ap.parse_args()
    car, track = endurance_case(Path(args.shared))
    context = lap_context(car, track, sectors=False)
    theta = {"final_drive": np.linspace(2.8, 4.2, args.starts)}
    box = sensitivity.check_box({"final_drive": 3.0}, {"final_drive": (2.5, 4.5)})
    gradient = eqx.filter_jit(jax.vmap(jax.value_and_grad(lap_times), in_axes=(0, None)))
    calls = {
        "gradient": lambda: gradient({k: jnp.asarray(v) for k, v in theta.items()}, context),
        "adam_step": step_function("adam", theta, context, box),
        "lbfgs_step": step_function("lbfgs", theta, context, box),
    }
    for fn in calls.values():
        jax.block_until_ready(fn())  # compile
    ms = {name: t * 1e3 for name, t in best_times(calls, rounds=args.rounds, repeats=10).items()}
    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "starts": args.starts,
        "n_points": track.n_points,
        **{f"{name}_ms": value for name, value in ms.items()},
        "adam_step_per_gradient": ms["adam_step"] / ms["gradient"],
        "lbfgs_step_per_gradient": ms["lbfgs_step"] / ms["gradient"],
    }
    print_and_save(results, args.json)


if __name__ == "__main__":
    main()
