"""Powertrain smoothing: lap-time bias and the roughness of lap time vs final drive at each `smoothing` (m/s).

For each case, a dense final-drive sweep (200 values, lap time and dT/dfd by `jax.value_and_grad` under
`jax.vmap`) at every setting, the exact model (smoothing 0) being the reference of the same run. Reported per
setting: the lap-time bias at the car's own final drive and its mean |bias| over the sweep; the local minima of
the swept lap time (a point below both neighbours; and the traps: those other than the global one that are
deeper than 0.1 ms, with the deepest) and the sign changes - to + of dT/dfd between neighbours
(minima a gradient method can stop in, including ones narrower than the sweep step); the median disagreement of
the secant slope between neighbours with the mean of their AD slopes (large where the lap time has kinks);
NaN gradients; and the final drive that minimises the smoothed sweep with the exact lap time there, against the
exact sweep's best ("lost" = what optimising the smoothed model costs on the exact one).

Cases: the OpenLAP reference cases (FSAE Car @ 2019 Endurance; Formula 1 @ Spa-Francorchamps) from the shared
data, and the bundled six-gear FSAE example (without tyre models, as in tests/jaxlap/test_optimise.py).

Run by hand: `python benchmarks/bench_smoothing.py [--shared ../shared] [--mesh 1] [--only TEXT] [--json out.json]`.
"""

import argparse
import dataclasses
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402

import jaxlap  # noqa: E402

SETTINGS = (0.0, 0.1, 0.3, 1.0, 3.0)  # m/s
N_SWEEP = 200
DEEP = 1e-4  # s: a local minimum (not the global one) this deep or deeper counts as a trap


def cases(shared: Path, mesh: float):
    """(label, car, track, final-drive range) of each case."""
    out = []
    if shared.is_dir():
        data = shared / "data/openlap"
        out.append(
            (
                "FSAE Car @ 2019 Endurance (1 gear)",
                jaxlap.load_vehicle(data / "caltech-fsae/FSAE Car.xlsx"),
                jaxlap.load_track(data / "caltech-fsae/2019_Endurance.xlsx", mesh_size=mesh),
                (2.0, 4.5),
            )
        )
        out.append(
            (
                "Formula 1 @ Spa-Francorchamps (7 gears)",
                jaxlap.load_vehicle(data / "Formula 1.xlsx"),
                jaxlap.load_track(data / "Spa-Francorchamps.xlsx", mesh_size=mesh),
                (5.5, 8.5),
            )
        )
    example = dataclasses.replace(jaxlap.load_vehicle(jaxlap.examples.vehicle), tyre_front=None, tyre_rear=None)
    out.append(
        (
            "bundled FSAE example (6 gears)",
            example,
            jaxlap.load_track(jaxlap.examples.track, mesh_size=mesh),
            (2.4, 4.4),
        )
    )
    return out


def depth(lap, k: int) -> float:
    """How far (s) the sweep must climb from its local minimum `k` before it can fall below it, on the easier side
    (the global minimum's depth is that to the sweep's ends)."""
    sides = []
    for step in (-1, 1):
        j, top = k, lap[k]
        while 0 <= j + step < lap.size and lap[j + step] >= lap[k]:
            j += step
            top = max(top, lap[j])
        sides.append(top - lap[k])
    return float(min(sides))


def roughness(fd, lap, grad) -> dict:
    """Local minima (all, and those deeper than `DEEP`, the global one excepted), - to + sign changes of the
    gradient and the secant-vs-AD disagreement of a sweep."""
    at = np.nonzero((lap[1:-1] < lap[:-2]) & (lap[1:-1] < lap[2:]))[0] + 1
    minima = int(at.size)
    traps = [depth(lap, k) for k in at if k != np.argmin(lap)]
    sign_changes = int(np.sum((grad[:-1] < 0) & (grad[1:] > 0)))
    secant = np.diff(lap) / np.diff(fd)
    mid = 0.5 * (grad[1:] + grad[:-1])
    return {
        "local_minima": minima,
        "deep_traps": int(sum(d > DEEP for d in traps)),
        "deepest_trap_ms": max(traps, default=0.0) * 1e3,
        "grad_sign_changes": sign_changes,
        "secant_vs_ad_median": float(np.median(np.abs(secant - mid) / np.maximum(np.abs(mid), 1e-12))),
        "nan_gradients": int(np.count_nonzero(~np.isfinite(grad))),
    }


def run_case(label, car, track, fd_range) -> dict:
    fd = np.linspace(*fd_range, N_SWEEP)
    base_fd = float(car.final_drive)
    rows, exact = [], None
    for s in SETTINGS:

        def lap(x, smoothing=s):
            return jaxlap.lap_time(jaxlap.with_params(car, final_drive=x), track, smoothing=smoothing)

        swept = jax.jit(jax.vmap(jax.value_and_grad(lap)))
        start = time.perf_counter()
        laps, grads = map(np.asarray, swept(fd))
        base = float(lap(base_fd))
        seconds = time.perf_counter() - start
        if exact is None:
            exact = {"laps": laps, "base": base}
        best = int(np.argmin(laps))
        row = {
            "smoothing_mps": s,
            "bias_at_car_ms": (base - exact["base"]) * 1e3,
            "mean_abs_bias_ms": float(np.mean(np.abs(laps - exact["laps"]))) * 1e3,
            **roughness(fd, laps, grads),
            "best_fd": float(fd[best]),
            "exact_lap_at_best_s": float(exact["laps"][best]),
            "lost_ms": float(exact["laps"][best] - exact["laps"].min()) * 1e3,
            "seconds": seconds,
        }
        rows.append(row)
        print(
            f"  s={s:4.2f} m/s  bias {row['bias_at_car_ms']:+8.2f} ms (mean |bias| {row['mean_abs_bias_ms']:7.2f} ms)"
            f"  minima {row['local_minima']:2d} (traps > 0.1 ms {row['deep_traps']}, deepest"
            f" {row['deepest_trap_ms']:.3f} ms)  dT/dfd -+ {row['grad_sign_changes']:2d}"
            f"  secant-vs-AD {row['secant_vs_ad_median']:.2%}  NaN {row['nan_gradients']}"
            f"  best fd {row['best_fd']:.3f} (exact lap +{row['lost_ms']:.2f} ms)  [{seconds:.0f} s]",
            flush=True,
        )
    return {
        "case": label,
        "n_points": track.n_points,
        "final_drive": base_fd,
        "fd_range": list(fd_range),
        "exact_lap_at_car_s": exact["base"],
        "rows": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", default=str(ROOT.parent / "shared"))
    parser.add_argument("--mesh", type=float, default=1.0, help="mesh size, m (default 1, OpenLAP's)")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--only", default="", help="run only the cases whose label contains this text")
    args = parser.parse_args()
    machine = {
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "date": datetime.date.today().isoformat(),
        "mesh_m": args.mesh,
    }
    print(json.dumps(machine))
    results = []
    for label, car, track, fd_range in cases(Path(args.shared), args.mesh):
        if args.only not in label:
            continue
        print(f"{label}: {track.n_points} points, final drive {float(car.final_drive):g}, sweep {fd_range}")
        results.append(run_case(label, car, track, fd_range))
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
