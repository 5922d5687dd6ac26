"""Benchmark: Magic Formula 6.1 combined-slip forces on a 400 × 41 × 41 (slip × camber × load) grid.

Compares the compiled JAX evaluation (`tyre.forces`, jit) with a NumPy transcription of the same equations
(book 4.E1–4.E30, 4.E50–4.E67) in the same run, checks that both agree, prints a table and writes JSON.

Usage: python benchmarks/bench_tyre.py [--tir FILE] [--out results.json] [--float32] [--repeat N]
"""

import argparse
import json
import os
import pathlib
import platform
import time

import numpy as np


def numpy_fx_fy(p, fz, kappa, alpha, gamma, pressure):
    """NumPy Fx, Fy (combined slip, MF 6.1, α* = α, γ* = γ, Aμ = 1, no turn slip)."""
    sgn = lambda x: np.where(x >= 0, 1.0, -1.0)  # noqa: E731
    cos_atan = lambda x: 1.0 / np.sqrt(1.0 + x * x)  # noqa: E731

    def curve(b, c, e, x):
        bx = b * x
        return c * np.arctan(bx - e * (bx - np.arctan(bx)))

    eps = 1e-6
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    dpi = (pressure - p["NOMPRES"]) / p["NOMPRES"]
    lmux, lmuy = p["LMUX"], p["LMUY"]
    # pure longitudinal
    cx = p["PCX1"] * p["LCX"]
    mux = (p["PDX1"] + p["PDX2"] * dfz) * (1 + p["PPX3"] * dpi + p["PPX4"] * dpi**2) * (1 - p["PDX3"] * gamma**2) * lmux
    dx = mux * fz
    kxk = (
        fz
        * (p["PKX1"] + p["PKX2"] * dfz)
        * np.exp(p["PKX3"] * dfz)
        * (1 + p["PPX1"] * dpi + p["PPX2"] * dpi**2)
        * p["LKX"]
    )
    shx = (p["PHX1"] + p["PHX2"] * dfz) * p["LHX"]
    svx = fz * (p["PVX1"] + p["PVX2"] * dfz) * p["LVX"] * lmux
    kx = kappa + shx
    ex = (p["PEX1"] + p["PEX2"] * dfz + p["PEX3"] * dfz**2) * (1 - p["PEX4"] * np.sign(kx)) * p["LEX"]
    den = cx * dx
    fx0 = dx * np.sin(curve(kxk / (den + eps * sgn(den)), cx, ex, kx)) + svx
    # pure lateral
    muy = (p["PDY1"] + p["PDY2"] * dfz) * (1 + p["PPY3"] * dpi + p["PPY4"] * dpi**2) * (1 - p["PDY3"] * gamma**2) * lmuy
    dy = muy * fz
    cy = p["PCY1"] * p["LCY"]
    kya = (
        p["PKY1"]
        * fz0
        * (1 + p["PPY1"] * dpi)
        * (1 - p["PKY3"] * np.abs(gamma))
        * np.sin(p["PKY4"] * np.arctan((fz / fz0) / ((p["PKY2"] + p["PKY5"] * gamma**2) * (1 + p["PPY2"] * dpi))))
        * p["LKY"]
    )
    svyg = fz * (p["PVY3"] + p["PVY4"] * dfz) * gamma * p["LKYC"] * lmuy
    kyg0 = fz * (p["PKY6"] + p["PKY7"] * dfz) * (1 + p["PPY5"] * dpi) * p["LKYC"]
    shy = (p["PHY1"] + p["PHY2"] * dfz) * p["LHY"] + (kyg0 * gamma - svyg) / (kya + eps * sgn(kya))
    svy = fz * (p["PVY1"] + p["PVY2"] * dfz) * p["LVY"] * lmuy + svyg
    ay = alpha + shy
    ey = (
        (p["PEY1"] + p["PEY2"] * dfz)
        * (1 + p["PEY5"] * gamma**2 - (p["PEY3"] + p["PEY4"] * gamma) * sgn(ay))
        * p["LEY"]
    )
    den = cy * dy
    fy0 = dy * np.sin(curve(kya / (den + eps * sgn(den)), cy, ey, ay)) + svy
    # combined
    bxa = (p["RBX1"] + p["RBX3"] * gamma**2) * cos_atan(p["RBX2"] * kappa) * p["LXAL"]
    exa = p["REX1"] + p["REX2"] * dfz
    gxa = np.cos(curve(bxa, p["RCX1"], exa, alpha + p["RHX1"])) / np.cos(curve(bxa, p["RCX1"], exa, p["RHX1"]))
    byk = (p["RBY1"] + p["RBY4"] * gamma**2) * cos_atan(p["RBY2"] * (alpha - p["RBY3"])) * p["LYKA"]
    eyk = p["REY1"] + p["REY2"] * dfz
    shyk = p["RHY1"] + p["RHY2"] * dfz
    gyk = np.cos(curve(byk, p["RCY1"], eyk, kappa + shyk)) / np.cos(curve(byk, p["RCY1"], eyk, shyk))
    dvyk = muy * fz * (p["RVY1"] + p["RVY2"] * dfz + p["RVY3"] * gamma) * cos_atan(p["RVY4"] * alpha)
    svyk = dvyk * np.sin(p["RVY5"] * np.arctan(p["RVY6"] * kappa)) * p["LVYKA"]
    return gxa * fx0, gyk * fy0 + svyk


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_tir = (
        pathlib.Path(__file__).resolve().parents[2] / "shared/data/tyres/mfeval_samples/MagicFormula61_Parameters.tir"
    )
    parser.add_argument("--tir", default=str(default_tir))
    parser.add_argument("--out", default="bench_tyre.json")
    parser.add_argument("--float32", action="store_true", help="run JAX in float32 (default float64)")
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()

    import jax

    jax.config.update("jax_enable_x64", not args.float32)
    import jax.numpy as jnp

    import tyre

    model = tyre.load_tir(args.tir)
    dtype = jnp.float32 if args.float32 else jnp.float64
    n_slip, n_gamma, n_fz = 400, 41, 41
    slip = np.linspace(-0.3, 0.3, n_slip)[:, None, None]
    gamma = np.deg2rad(np.linspace(-5.0, 5.0, n_gamma))[None, :, None]
    fz = np.linspace(500.0, 1.5 * float(model["FNOMIN"]), n_fz)[None, None, :]
    kappa, alpha = 0.25 * slip, slip  # combined slip along one diagonal: α = s rad, κ = s/4
    pressure = float(model["INFLPRES"])
    jargs = [jnp.asarray(x, dtype) for x in (fz, kappa, alpha, gamma)]
    model = jax.tree.map(lambda x: jnp.asarray(x, dtype), model)

    def fx_fy(m, fz, kappa, alpha, gamma):
        out = tyre.forces(m, fz, kappa, alpha, gamma, pressure)
        return out.fx, out.fy

    def full(m, fz, kappa, alpha, gamma):
        return tyre.forces(m, fz, kappa, alpha, gamma, pressure)

    rows = []
    for label, fn in (("jax jit Fx, Fy", fx_fy), ("jax jit all outputs (incl. Mz, Mx, My, Re)", full)):
        t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(model, *jargs).compile()
        compile_s = time.perf_counter() - t0
        jax.block_until_ready(compiled(model, *jargs))
        run_s = best_of(lambda: jax.block_until_ready(compiled(model, *jargs)), args.repeat)
        rows.append({"method": label, "compile_s": compile_s, "run_s": run_s})
    p = {k: float(v) for k, v in model.params.items()}
    b = [np.broadcast_to(x, (n_slip, n_gamma, n_fz)).astype(np.float64) for x in (fz, kappa, alpha, gamma)]
    np_fx, np_fy = numpy_fx_fy(p, *b, pressure)
    rows.append(
        {
            "method": "numpy Fx, Fy",
            "compile_s": 0.0,
            "run_s": best_of(lambda: numpy_fx_fy(p, *b, pressure), max(3, args.repeat // 3)),
        }
    )
    jfx, jfy = jax.jit(fx_fy)(model, *jargs)
    agree = float(max(np.abs(np.asarray(jfx) - np_fx).max(), np.abs(np.asarray(jfy) - np_fy).max()))

    n = n_slip * n_gamma * n_fz
    print(
        f"Magic Formula 6.1 combined slip, grid {n_slip} x {n_gamma} x {n_fz} = {n} points, "
        f"{jnp.dtype(dtype).name}, max |JAX - NumPy| = {agree:.2e} N"
    )
    print(f"{'method':34s} {'compile [s]':>12s} {'run [ms]':>10s} {'ns/point':>10s}")
    for r in rows:
        print(f"{r['method']:34s} {r['compile_s']:12.3f} {1e3 * r['run_s']:10.2f} {1e9 * r['run_s'] / n:10.1f}")
    result = {
        "benchmark": "tyre.forces 400x41x41",
        "points": n,
        "tir": pathlib.Path(args.tir).name,
        "dtype": jnp.dtype(dtype).name,
        "max_abs_diff_N": agree,
        "rows": rows,
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "platform": platform.platform(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "jax": jax.__version__,
            "numpy": np.__version__,
            "devices": [str(d) for d in jax.devices()],
        },
    }
    try:
        with open("/proc/cpuinfo") as fh:
            names = [line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")]
        if names:
            result["machine"]["cpu"] = names[0]
    except OSError:
        pass
    pathlib.Path(args.out).write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
