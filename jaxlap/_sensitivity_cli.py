"""The `jaxlap sensitivity`, `jaxlap sweep` and `jaxlap optimise` commands (registered by `jaxlap.cli`)."""

import json
import warnings
from pathlib import Path

import numpy as np

import sensitivity

from . import cli
from ._api import FRICTION_MODELS, friction_model, logged_settings
from ._optimise import POLISH_STEPS
from ._params import param_value, parameter_info
from ._sensitivity import elements, finite_difference_check, sensitivities
from ._sweep import DIAGRAM_OUTPUTS, OUTPUTS, sweep
from ._ymd import DIAGRAM_SPEED


def _lap_options(args) -> dict:
    """The lap options of the command line (as `jaxlap lap`)."""
    return {"openlap_compat": args.openlap_compat, "friction": args.friction, "smoothing": args.smoothing}


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


def _jsonable(x):
    x = np.asarray(x, float)
    return float(x) if x.ndim == 0 else x.tolist()


def _table(sens, fd=None) -> list[list[str]]:
    """Rows of the sensitivity table, ranked by typical effect."""
    rows = []
    for name in sens.ranked():
        for label, i in elements(name, sens.value[name]):
            g = float(sens[name][i])
            row = [
                label,
                f"{float(sens.value[name][i]):.6g}",
                sens.units[name],
                f"{g:+.6e}",
                f"{float(sens.elasticity[name][i]):+.4f}",
                f"{float(sens.typical_step[name][i]):g}",
                f"{float(sens.typical_effect[name][i]) * 1e3:+.3f}",
            ]
            if fd is not None:
                d = float(fd[name][i])
                rel = abs(g - d) / max(abs(d), 1e-300) if (g or d) else 0.0
                row += [f"{d:+.6e}", f"{rel:.1e}"]
            rows.append(row)
    return rows


_HEADER = ["parameter", "value", "unit", "dT/dp [s/unit]", "elasticity", "typical step", "effect [ms]"]
_FD_HEADER = ["FD dT/dp", "rel. diff"]


def _format(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))) for r in rows]
    return "\n".join(lines)


def _markdown(rows: list[list[str]], header: list[str]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _write_report(sens, car, track, rows, header, out: Path) -> list[Path]:
    from .plots.sensitivity import plot_ranked, plot_sectors

    out.mkdir(parents=True, exist_ok=True)
    ranked, sectors = (
        plot_ranked(sens, out / "sensitivity_ranked.png"),
        plot_sectors(sens, out / "sensitivity_sectors.png"),
    )
    per_sector = [
        [name]
        + [
            f"{float(np.sum(sens.sectors[name][j] * sens.typical_step[name])) * 1e3:+.3f}"
            for j in range(len(sens.sector_times))
        ]
        + [f"{sens.total_effect(name) * 1e3:+.3f}"]
        for name in sens.ranked()
    ]
    sector_header = ["parameter"] + [f"sector {j + 1} [ms]" for j in range(len(sens.sector_times))] + ["lap [ms]"]
    times = ", ".join(f"{t:.3f}" for t in sens.sector_times)
    logged = logged_settings(track.info)
    curvature = (
        f" (logged data: curvature from {logged['log_mode']}, smoothed over {logged['filter_dt_s']:g} s)"
        if logged
        else ""
    )
    text = "\n\n".join(
        [
            f"# Lap-time sensitivities: {car.name} @ {track.name}",
            f"Lap time {sens.lap_time:.3f} s (sectors {times} s); mesh {float(track.mesh_size):g} m{curvature}; "
            f"derivatives by {sens.mode}-mode automatic differentiation (float64). Effect = dT/dp x typical step, "
            "negative is faster: a linear estimate, exact for small steps (a step across a gear change or a "
            "torque-curve kink can differ; `jaxlap sweep` gives the real change). A vector's row steps every element "
            "at once.",
            "## What is worth most lap time",
            f"![ranked]({ranked.name})",
            _markdown(rows, header),
            "## Per-sector breakdown (typical step)",
            f"![sectors]({sectors.name})",
            _markdown(per_sector, sector_header),
        ]
    )
    report = out / "sensitivity_report.md"
    report.write_text(text + "\n")
    return [report, ranked, sectors]


def cmd_sensitivity(args) -> int:
    cli._enable_x64()

    with warnings.catch_warnings(record=True) as caught:  # printed as they come, and kept for --json
        warnings.simplefilter("always")
        car, track = cli._load_car(args), cli._load_track(args)
        sens = sensitivities(car, track, _names(args.wrt), **_lap_options(args))
        fd = finite_difference_check(car, track, list(sens), **_lap_options(args)) if args.fd_check else None
    notes = cli.warning_lines(caught)
    cli.print_warnings(notes)
    header = _HEADER + (_FD_HEADER if fd is not None else [])
    rows = _table(sens, fd)
    written = _write_report(sens, car, track, rows, header, Path(args.out)) if args.out else []
    if args.json:  # the JSON alone on stdout (the report, if asked, is written all the same)
        document = {
            "lap_time_s": sens.lap_time,
            "gradients": {k: _jsonable(v) for k, v in sens.items()},
            "units": sens.units,
            "elasticities": {k: _jsonable(v) for k, v in sens.elasticity.items()},
        }
        if fd is not None:
            document["finite_differences"] = {k: _jsonable(v) for k, v in fd.items()}
        document["warnings"] = notes
        print(json.dumps(document, indent=2))
        return 0
    print(f"{car.name} @ {track.name}: lap {sens.lap_time:.3f} s, derivatives by {sens.mode} mode")
    print(_format(rows, header))
    for path in written:
        print(f"  wrote {path}")
    return 0


def _parse_axis(text: str) -> tuple[str, np.ndarray]:
    """NAME=START:STOP:N (N evenly spaced values, ends included) or NAME=V1,V2,..."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ValueError(f"--param expects NAME=START:STOP:N or NAME=V1,V2,..., got {text!r}")
    try:
        if ":" in spec:
            start, stop, n = spec.split(":")
            start, stop, n = float(start), float(stop), int(n)
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise ValueError(f"--param {name}: {spec!r} is not START:STOP:N or V1,V2,...") from None
    if ":" not in spec:
        return name, values
    if n < 1:
        raise ValueError(
            f"--param {name}: {spec!r} has N = {n}; N is the number of values, >= 2 (or 1 with START = STOP)"
        )
    if n == 1 and start != stop:
        raise ValueError(
            f"--param {name}: {spec!r} has N = 1, which would sweep START alone and ignore STOP; give N >= 2, "
            f"or one value as {name}={start:g}"
        )
    return name, np.linspace(start, stop, n)


def _case_label(result, index: tuple[int, ...]) -> str:
    """The axis values of one case with their units, e.g. ``cl=-2.5, mass=250 kg``."""
    labels = []
    for i, (k, v) in enumerate(result.axes.items()):
        value = np.asarray(v)[index[0] if not result.grid else index[i]]
        unit = result.units[k] if result.units[k] not in ("", "-") else ""
        shown = f"{float(value):g}" if np.ndim(value) == 0 else np.array2string(value, precision=4)
        labels.append(f"{k}={shown}{' ' + unit if unit else ''}")
    return ", ".join(labels)


SHOWN_FAILURES = 5  # failed cases a sweep names (the CSV's ok column has every one)


def _print_failed_cases(result) -> None:
    """The first failed cases by their axis values, and how to see why one fails."""
    failed = list(zip(*np.nonzero(~np.asarray(result.ok))))
    if not failed:
        return
    shown = "; ".join(_case_label(result, index) for index in failed[:SHOWN_FAILURES])
    more = (
        f" and {len(failed) - SHOWN_FAILURES} more (the ok column of --out's sweep.csv)"
        if len(failed) > SHOWN_FAILURES
        else ""
    )
    print(f"  failed        {shown}{more}")
    print("                (jaxlap lap with --set NAME=VALUE for a parameter axis says why a case fails)")


def _check_files_free(out: Path, names: list[str]) -> None:
    """ValueError before any work where an output file's name is taken by a folder."""
    for name in names:
        if (out / name).is_dir():
            raise ValueError(f"{out / name} is a folder; it would be overwritten by a file: remove or rename it")


def cmd_sweep(args) -> int:
    cli._enable_x64()
    axes = {}
    for name, values in map(_parse_axis, args.param):
        if name in axes:
            raise ValueError(f"--param {name} given more than once")
        axes[name] = values
    outputs = args.output or ["lap_time"]
    diagram = {"steer_max_deg": args.steer_max, "slip_max_deg": args.slip_max, "resolution": args.resolution}
    options = {"--ymd-speed": args.ymd_speed, "--steer-max": args.steer_max, "--slip-max": args.slip_max,
               "--resolution": args.resolution}  # fmt: skip
    given = [option for option, value in options.items() if value is not None]
    if given and not any(name in DIAGRAM_OUTPUTS for name in outputs):
        raise ValueError(
            f"{', '.join(given)}: the yaw moment diagram's settings, for the outputs {', '.join(DIAGRAM_OUTPUTS)} "
            "(--output), which this sweep does not ask for"
        )
    if args.out:
        _check_files_free(Path(args.out), ["sweep.csv", "sweep.npz"])
    car = cli._load_car(args)
    track = cli._load_track(args) if "lap_time" in outputs else None
    result = sweep(
        car,
        track,
        axes,
        outputs=outputs,
        grid=not args.zip,
        sectors=args.sectors,
        ymd_speed=DIAGRAM_SPEED if args.ymd_speed is None else args.ymd_speed,
        ymd_options={k: v for k, v in diagram.items() if v is not None},
        **_lap_options(args),
    )
    where = f" @ {track.name} (mesh {float(track.mesh_size):g} m)" if track is not None else ""
    cases = result.ok.size
    friction = f"; friction: {FRICTION_MODELS[friction_model(car, args.friction)]}" if track is not None else ""
    print(f"{car.name}{where}: {cases} case{'s' * (cases != 1)}, {int((~result.ok).sum())} failed{friction}")
    _print_failed_cases(result)
    for name, values in result.outputs.items():
        finite = np.isfinite(values)
        if name == "lap_time":
            baseline = result.baseline_lap_time
            print(f"  baseline lap  {baseline:.3f} s" if np.isfinite(baseline) else "  baseline lap  failed")
            if not finite.any():
                print("  no case completed the lap")
                continue
            best = np.unravel_index(np.argmin(np.where(finite, values, np.inf)), values.shape)
            percent = float(result.percent_of_baseline[best])
            share = f" ({percent:.3f} % of baseline)" if np.isfinite(percent) else ""
            print(f"  best lap      {float(values[best]):.3f} s{share} at {_case_label(result, best)}")
        elif finite.any():
            low = np.unravel_index(np.argmin(np.where(finite, values, np.inf)), values.shape)
            high = np.unravel_index(np.argmax(np.where(finite, values, -np.inf)), values.shape)
            print(
                f"  {name} [{result.output_units[name]}]: baseline {result.baseline_outputs[name]:.6g}, "
                f"min {float(values[low]):.6g} at {_case_label(result, low)}, "
                f"max {float(values[high]):.6g} at {_case_label(result, high)}"
            )
    if args.out:
        from .plots.sweep import plot_sweep

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        figures = plot_sweep(result, out)
        for path in [result.write_csv(out / "sweep.csv"), result.write_npz(out / "sweep.npz"), *figures]:
            print(f"  wrote {path}")
        if not figures:
            print("  no plots: they show one or two varied axes of a grid, or one zipped axis")
    return 0


def _parse_pairs(items: list[str] | None, option: str, sep: str) -> dict[str, str]:
    pairs = {}
    for item in items or []:
        a, s, b = item.partition(sep)
        if not s or not a.strip() or not b.strip():
            raise ValueError(f"{option} expects A{sep}B, got {item!r}")
        if a.strip() in pairs:
            raise ValueError(f"{option} {a.strip()} given more than once")
        pairs[a.strip()] = b.strip()
    return pairs


def _parse_bounds(items: list[str] | None) -> dict[str, tuple[float, float]]:
    bounds = {}
    for name, spec in _parse_pairs(items, "--bound", "=").items():
        try:
            low, high = (float(x) for x in spec.split(":"))
        except ValueError:
            raise ValueError(f"--bound {name}: {spec!r} is not LOW:HIGH") from None
        bounds[name] = (low, high)
    return bounds


def _finite(x: float) -> float | None:
    """A number for JSON: None (null) where it is not finite (strict JSON has no Infinity)."""
    return float(x) if np.isfinite(x) else None


def _summary(result, car, track, args) -> dict:
    return {
        "vehicle": car.name,
        "vehicle_source": car.source,
        "track": track.name,
        "track_source": track.info.source,
        "mesh_size_m": float(track.mesh_size),
        "friction": friction_model(car, args.friction),  # the lap's, as optimised and as lap_time_s
        "openlap_compat": args.openlap_compat,
        "method": result.method,
        "smoothing_mps": result.smoothing,
        "start_lap_time_s": _finite(result.start_lap_time),
        "lap_time_s": result.lap_time,
        "gain_s": _finite(result.start_lap_time - result.lap_time),
        "units": {k: parameter_info(k).unit for k in result.params},
        "params": {k: _jsonable(v) for k, v in result.params.items()},
        "start_params": {k: _jsonable(np.asarray(param_value(car, k))) for k in result.params},
        "bounds": {k: [_jsonable(b) for b in v] for k, v in result.bounds.items()},
        "at_bound": {k: np.asarray(v).tolist() for k, v in result.at_bound.items()},
        "steps": result.steps,
        "starts": int(result.converged.size),
        "converged": [bool(c) for c in result.converged],
        "best_start": result.best_start,
        "polish": _polish_summary(result.polish),
    }


def _bound_note(result, name: str) -> str:
    """' (at its upper bound)' and the like for an optimised parameter ('' for a tied one or one inside)."""
    side = np.asarray(result.at_bound.get(name, 0))
    if not np.any(side):
        return ""
    if side.ndim == 0:
        return f" (at its {'lower' if side < 0 else 'upper'} bound)"
    return f" (elements {', '.join(str(i) for i in np.flatnonzero(side))} at a bound)"


def _polish_summary(polish) -> dict | None:
    """The exact-model polish in the summary (None when there was none)."""
    if polish is None:
        return None
    return {
        "steps": polish.steps,
        "smoothed_lap_time_s": polish.smoothed_lap_time,
        "kept": polish.kept,
        "converged": [bool(c) for c in polish.converged],
    }


def cmd_optimise(args) -> int:
    cli._enable_x64()
    from ._optimise import optimise

    car, track = cli._load_car(args), cli._load_track(args)
    result = optimise(
        car,
        track,
        _names(args.wrt),
        bounds=_parse_bounds(args.bound),
        method=args.method,
        steps=args.steps,
        starts=args.starts,
        learning_rate=args.learning_rate,
        fixed_ratio=_parse_pairs(args.fixed_ratio, "--fixed-ratio", ":"),
        polish_steps=args.polish_steps,
        bound_mode=args.bound_mode,
        **_lap_options(args),
    )
    summary = _summary(result, car, track, args)
    smoothed = f", optimised with smoothing {result.smoothing:g} m/s" if result.smoothing else ""
    print(f"{car.name} @ {track.name}: {result.method}, {result.steps} steps, {summary['starts']} start(s){smoothed}")
    gain = f" ({summary['gain_s'] * 1e3:+.1f} ms gain)" if summary["gain_s"] is not None else " (the start fails)"
    print(f"  lap time  {result.start_lap_time:.4f} s -> {result.lap_time:.4f} s{gain}")
    converged = np.asarray(result.converged)
    if not converged.any():
        print(f"  no start converged within {args.steps} steps: this is where the steps ran out; raise --steps")
    elif not converged.all():
        print(f"  {int(converged.sum())} of {converged.size} starts converged within {args.steps} steps")
    if result.polish:
        kept = "kept" if result.polish.kept else "not kept: the smoothed optimum was faster"
        print(
            f"  exact-model polish: {result.polish.steps} steps, smoothed optimum {result.polish.smoothed_lap_time:.4f}"
            f" s on the exact model ({kept})"
        )
    wrt = _names(args.wrt)
    order = [n for n in wrt if n in result.params] + [n for n in result.params if n not in wrt]  # free, then tied
    for name in order:
        start, end = np.asarray(param_value(car, name)), np.round(np.asarray(result.params[name]), 6)
        unit = parameter_info(name).unit
        print(f"  {name:24s} {start} -> {end}{'' if unit == '-' else ' ' + unit}{_bound_note(result, name)}")
    if any(np.any(side != 0) for side in result.at_bound.values()):
        print("  a parameter at a bound may gain more beyond it: widen --bound if its range allows")
    if args.out:
        from .io.templates import tyre_file_paths, write_vehicle_workbook
        from .plots.sensitivity import plot_convergence

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "optimise_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        workbook = write_vehicle_workbook(out / "optimised_vehicle.xlsx", result.car)
        # The workbook's tyre rows name the tyre models written beside it: copy them with it.
        tyres = list(tyre_file_paths(result.car, workbook).values())
        paths = [
            workbook,
            *tyres,
            plot_convergence(result, out / "optimise_convergence.png"),
            out / "optimise_summary.json",
        ]
        for path in paths:
            print(f"  wrote {path}")
        print(f"  its lap time again: jaxlap lap {_reproduce(workbook, track, summary)}")
    return 0


def _reproduce(workbook: Path, track, summary: dict) -> str:
    """The `jaxlap lap` arguments that give the optimised car's lap time again (the lap options it was optimised
    with: a workbook's default friction may differ)."""
    arguments = [str(workbook), track.info.source, f"--friction {summary['friction']}"]
    arguments.append(f"--mesh-size {summary['mesh_size_m']:g}")
    if summary["openlap_compat"]:
        arguments.append("--openlap-compat")
    return " ".join(f"'{a}'" if " " in a and not a.startswith("--") else a for a in arguments)


def _add_common(p) -> None:
    cli._add_vehicle(p)
    p.add_argument("track", nargs="?", default=str(cli.examples.track), help="track file (default: bundled track)")
    cli._add_track_options(p)
    p.add_argument("--openlap-compat", action="store_true", help="OpenLAP's exact model (see 'jaxlap lap -h')")
    p.add_argument("--friction", choices=["auto", "workbook", "tyre"], default="auto", help="as in 'jaxlap lap'")
    cli._add_smoothing(p)


def add_commands(sub) -> None:
    """Register the three commands on the `jaxlap` sub-parser."""
    p = sub.add_parser(
        "sensitivity",
        help="lap-time derivatives of parameters: what is worth most lap time",
        **cli._doc(
            "Derivatives of the lap and sector times with respect to car parameters (exact, by automatic\n"
            "differentiation): dT/dp, elasticity p/T dT/dp and the effect of a typical step, ranked.",
            "jaxlap sensitivity",
            "jaxlap sensitivity car.xlsx track.xlsx --wrt mass,cl,cd,final_drive --fd-check --out report",
            "jaxlap sensitivity --wrt mass,gear_ratios --json",
        ),
    )
    _add_common(p)
    p.add_argument("--wrt", help="comma-separated parameter names (default: every parameter that changes the lap)")
    p.add_argument("--fd-check", action="store_true", help="add central finite differences to the table")
    p.add_argument(
        "--out",
        type=cli.output_folder,
        help="write sensitivity_report.md with a ranked bar chart and the per-sector breakdown",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print only lap_time_s, gradients (s per unit), units (of the parameters), elasticities, warnings and, "
        "with --fd-check, finite_differences",
    )
    p.set_defaults(func=cmd_sensitivity)

    p = sub.add_parser(
        "sweep",
        help="lap time or YMD outputs over a grid of parameter values (vectorised, sharded over the devices)",
        **cli._doc(
            "Lap times (or yaw moment diagram outputs) over every combination of parameter values (or zipped lists),\n"
            "vectorised and sharded over the devices. Axes: canonical parameters (SI units), aero_efficiency\n"
            "(|CL/CD|, changing CD) and cl_area (|CL| x area, m^2). Outputs: lap_time [s], max_lat_acc [m/s^2] and\n"
            "trim_dN_dbeta [N*m/rad] of the yaw moment diagram at --ymd-speed, steady_mu [-] (as 'jaxlap ymd').\n"
            "Multi-core CPU: XLA_FLAGS=--xla_force_host_platform_device_count=N.",
            "jaxlap sweep --param final_drive=2.5:4.5:41 --out sweep",
            "jaxlap sweep --param cl=-3.5:-1.5:41 --param aero_efficiency=2:4:41 --sectors --out sweep",
            "jaxlap sweep --param cg_height=0.2:0.35:16 --output steady_mu --output max_lat_acc --out sweep",
        ),
    )
    _add_common(p)
    p.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=START:STOP:N",
        help="an axis (repeatable), or NAME=V1,V2,...",
    )
    p.add_argument("--zip", action="store_true", help="zip the axes (equal lengths) instead of every combination")
    p.add_argument("--sectors", action="store_true", help="also sweep the sector times")
    p.add_argument(
        "--output",
        action="append",
        choices=list(OUTPUTS),
        help="an output to sweep (repeatable; default lap_time); the YMD ones need a car with tyre models",
    )
    p.add_argument("--ymd-speed", type=float, help=f"YMD speed, m/s (default {DIAGRAM_SPEED:g})")
    p.add_argument("--steer-max", type=float, help="YMD road-wheel steer range +-, deg (as 'jaxlap ymd')")
    p.add_argument("--slip-max", type=float, help="YMD body slip range +-, deg (as 'jaxlap ymd')")
    p.add_argument("--resolution", type=int, help="YMD points per angle (as 'jaxlap ymd')")
    p.add_argument(
        "--out",
        type=cli.output_folder,
        help="write sweep.csv, sweep.npz and line / contour / surface plots of each output here",
    )
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "optimise",
        help="minimise the lap time over parameters within bounds",
        **cli._doc(
            "Gradient-based setup optimisation (optax Adam or L-BFGS) within box bounds, from several starts.\n"
            "A parameter without --bound may move 10 typical steps either way (within its allowed range; CL keeps\n"
            "its sign: downforce stays downforce).",
            "jaxlap optimise --wrt final_drive --bound final_drive=2.5:4.5 --starts 4",
            "jaxlap optimise --wrt final_drive,cl --bound final_drive=2.5:4.5 --fixed-ratio cd:cl --out opt",
        ),
    )
    _add_common(p)
    p.add_argument("--wrt", required=True, help="comma-separated parameter names to optimise")
    p.add_argument(
        "--bound",
        action="append",
        metavar="NAME=LOW:HIGH",
        help="bounds in SI units (repeatable; a vector parameter's apply to each of its elements)",
    )
    p.add_argument("--method", choices=["adam", "lbfgs"], default="adam", help="optimiser (default adam)")
    p.add_argument(
        "--bound-mode",
        choices=["project", "reparametrise"],
        help="how the box bounds hold: project onto the box after each step (Adam's default), or move in a "
        "sigmoid map of the box (L-BFGS's default)",
    )
    p.add_argument("--steps", type=int, default=200, help="step limit per start (default 200)")
    p.add_argument("--starts", type=int, default=4, help="number of starts (default 4)")
    p.add_argument(
        "--learning-rate",
        type=float,
        help=f"Adam's first step in box widths (default {sensitivity.ADAM_LEARNING_RATE}); not with --method lbfgs",
    )
    p.add_argument("--fixed-ratio", action="append", metavar="DEP:FREE", help="keep DEP/FREE fixed, e.g. cd:cl")
    p.add_argument(
        "--polish-steps",
        type=int,
        help="with --smoothing: step limit of the exact-model polish from the smoothed optimum "
        f"(default {POLISH_STEPS}; 0: none); the faster of the two on the exact model is the result",
    )
    p.add_argument(
        "--out",
        type=cli.output_folder,
        help="write optimised_vehicle.xlsx (with its tyre files beside it, for a car with tyre models), "
        "optimise_convergence.png and optimise_summary.json",
    )
    p.set_defaults(func=cmd_optimise)
