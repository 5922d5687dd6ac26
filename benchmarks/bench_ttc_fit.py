"""Benchmark: fitting the two shared synthetic TTC runs end to end (`tyre.fit_ttc`), and the pure-lateral MF 6.1 stage
against SciPy's trust-region least squares on the same rows, start values and bounds.

End to end = read both runs, segment, per-bin fits, the staged MF 6.1 fit, the coefficient grid, including JAX
compilation (a fresh process, as `jaxlap tyre fit` runs). The warm figure repeats the fit in the same process
(everything compiled). The reference: the Fy0 stage of the MF 6.1 fit solved by `scipy.optimize.least_squares`
(soft-L1 loss, bounds, 2-point finite-difference Jacobian) on the NumPy transcription of the Magic Formula in
`bench_tyre.py`, versus jaxlap's compiled Levenberg–Marquardt with forward-mode JAX Jacobians on the same rows.

Usage: python benchmarks/bench_ttc_fit.py [--shared DIR] [--out results.json]
"""

import argparse
import json
import os
import pathlib
import platform
import time

T0 = time.perf_counter()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
from bench_tyre import numpy_fx_fy  # noqa: E402

import tyre  # noqa: E402
from tyre import _mf_fit  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]


def timed(fn, *args):
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


def scipy_stage(model, start, bounds, rows):
    """The Fy0 stage with SciPy: TRF, soft-L1, bounds, finite-difference Jacobian, NumPy Magic Formula."""
    from scipy.optimize import least_squares

    names = list(start)
    p = {k: float(v) for k, v in model.params.items()}
    used = rows["weight"]
    data = {k: rows[k][used] for k in ("fz", "alpha", "gamma", "pressure", "target", "scale")}

    def residual(theta):
        q = p | dict(zip(names, theta))
        fy = numpy_fx_fy(q, data["fz"], 0.0, data["alpha"], data["gamma"], data["pressure"])[1]
        return (fy - data["target"]) / data["scale"]

    lower = [bounds[n][0] for n in names]
    upper = [bounds[n][1] for n in names]
    x0 = np.clip([start[n] for n in names], lower, upper)
    result = least_squares(residual, x0, bounds=(lower, upper), loss="soft_l1", max_nfev=400)
    return dict(zip(names, result.x)), 2 * result.cost, result.nfev


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", default=str(REPO.parent / "shared"), help="the shared reference folder")
    parser.add_argument("--out", help="write the results as JSON")
    args = parser.parse_args()
    folder = pathlib.Path(args.shared) / "data" / "tyres" / "synthetic_ttc_format"
    runs = [folder / "B0000run1.dat", folder / "B0000run2.mat"]

    fit, cold = timed(tyre.fit_ttc, runs)
    end_to_end = time.perf_counter() - T0  # including the imports
    _, warm = timed(tyre.fit_ttc, runs)
    reads = [timed(tyre.read_ttc, r)[1] for r in runs]

    # The Fy0 stage alone, jaxlap (compiled, warm) vs SciPy, from the same start values.
    lateral, cornering = fit.lateral, [f.bin for f in fit.lateral]
    base = _mf_fit._base_model(
        float(fit.model["FNOMIN"]),
        float(fit.model["NOMPRES"]),
        float(fit.model["UNLOADED_RADIUS"]),
        0.0,
        float(fit.model["LONGVL"]),
        {k: (0.0, 1.0) for k in ("fz", "kappa", "alpha", "gamma", "pressure")},
    )
    terms = _mf_fit._lateral_terms(lateral, float(fit.model["FNOMIN"]), float(fit.model["NOMPRES"]))
    start, bounds = _mf_fit._select(terms, _mf_fit._levels_of(cornering))
    base = tyre.replace(base, **{k: np.float64(v) for k, v in start.items()})
    rows = _mf_fit._rows(cornering, {"fy": "fy0"}, pure_lateral=True)
    (jax_model, jax_stage), jax_time = timed(_mf_fit._fit_stage, base, start, bounds, rows, cornering)  # compiled
    (ref_x, ref_cost, nfev), scipy_time = timed(scipy_stage, base, start, bounds, rows)
    ref_rms = jax_stage.rms["fy0"]  # compare the fitted curves at the data
    used = rows["weight"]
    q = {k: float(v) for k, v in jax_model.params.items()}
    fy_jax = numpy_fx_fy(q, rows["fz"][used], 0.0, rows["alpha"][used], rows["gamma"][used], rows["pressure"][used])[1]
    fy_ref = numpy_fx_fy(
        q | ref_x, rows["fz"][used], 0.0, rows["alpha"][used], rows["gamma"][used], rows["pressure"][used]
    )[1]
    scipy_rms = float(np.sqrt(np.mean((fy_ref - rows["target"][used]) ** 2)))

    results = {
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "jax": jax.__version__,
            "load_average": os.getloadavg()[0],
        },
        "end_to_end_s (fresh process: imports, read, segment, fits, grid, compilation)": end_to_end,
        "fit_ttc_cold_s": cold,
        "fit_ttc_warm_s": warm,
        "read_s": reads,
        "fy0_stage": {
            "rows": int(used.sum()),
            "coefficients": len(start),
            "jaxlap_lm_s (compiled)": jax_time,
            "scipy_trf_s": scipy_time,
            "scipy_function_evaluations": nfev,
            "rms_N": {"jaxlap": ref_rms, "scipy": scipy_rms},
            "max_curve_difference_N": float(np.max(np.abs(fy_jax - fy_ref))),
        },
        "stages": {s.name: {"rms": s.rms, "r2": s.r2, "n": s.n} for s in fit.mf.stages},
    }
    print(json.dumps(results, indent=1))
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
