"""The `jaxlap` command line: lap, drag, vehicle, track, new, tyre, ymd, sensitivity, sweep, optimise."""

import argparse
import dataclasses
import functools
import json
import os
import sys
import warnings
from pathlib import Path

from . import __version__, examples
from ._ymd import DIAGRAM_SLIP_MAX_DEG, DIAGRAM_SPEED, DIAGRAM_STEER_MAX_DEG
from .io.logged_data import FILTER_DT
from .io.track import MESH_SIZE

EPILOG = "Run 'jaxlap COMMAND -h' for a command's options. Units: SI unless a column or option says otherwise."


def cache_dir() -> Path | None:
    """Folder of JAX's persistent compilation cache for the CLI: ``$JAXLAP_CACHE_DIR`` (empty: no cache), else
    ``$XDG_CACHE_HOME/jaxlap``, else ``~/.cache/jaxlap``; inside it, one subfolder per jaxlib version and host
    CPU, so a home folder shared between machines never loads code compiled for another processor."""
    if "JAXLAP_CACHE_DIR" in os.environ:
        if not os.environ["JAXLAP_CACHE_DIR"]:
            return None
        root = Path(os.environ["JAXLAP_CACHE_DIR"])
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "jaxlap"
    return root / _host_key()


def _host_key() -> str:
    """``jaxlib-<version>-<machine>-<hash of the CPU model and feature flags>``."""
    import hashlib
    import platform
    from importlib.metadata import version

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu += "".join(line for line in fh if line.startswith(("model name", "flags")))
    except OSError:
        pass
    digest = hashlib.sha256(cpu.encode()).hexdigest()[:12]
    return f"jaxlib-{version('jaxlib')}-{platform.machine()}-{digest}"


def _enable_x64() -> None:
    """float64 for every command, and the persistent caches: JAX's of compiled code and `_traced`'s of traced
    laps (a second run skips compiling and tracing)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    folder = cache_dir()
    if folder is not None and not jax.config.jax_compilation_cache_dir:  # a cache set by the caller wins
        jax.config.update("jax_compilation_cache_dir", str(folder))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        from . import _traced

        _traced.set_folder(folder / "traced")


def changes_text(changes: dict) -> str:
    """The --set changes of a command as printed: 'mass=280.0, cl=-2.5 (--set, SI units)'."""
    return ", ".join(f"{k}={v}" for k, v in changes.items()) + " (--set, SI units)"


def _parse_set(items: list[str]) -> dict:
    """NAME=VALUE pairs; a comma-separated VALUE is a vector (e.g. gear_ratios=2.6,2.1,1.8)."""
    from ._params import parameter_info

    changes = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        parameter_info(name)  # an unknown name (drive, name) lists the valid ones
        if name in changes:
            raise ValueError(f"--set {name} is given twice ({changes[name]} and {text}); give it once")
        try:
            values = [float(x) for x in text.split(",")]
        except ValueError:
            raise ValueError(f"--set {name}: {text!r} is not a number (or comma-separated numbers)") from None
        changes[name] = values[0] if len(values) == 1 else values
    return changes


def output_folder(text: str) -> Path:
    """An output folder argument: any path but an existing file, created here, before the command computes
    anything (a folder that cannot be made would lose its results at the end)."""
    from .io._cells import output_folder as checked_folder

    try:
        return checked_folder(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def output_file(*suffixes: str):
    """An output file argument type: a path ending in one of `suffixes` that is not a folder (checked before the
    command computes anything, which creates the file's folder if missing)."""

    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: expected a file name ending in {' or '.join(suffixes)}")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a folder; expected a file name")
        return path

    return parse


def _load_car(args):
    """The vehicle with the command's `--set` changes; a change that takes its tyre models outside their tested
    loads or pressures gets the reader's warning (`tested_range_warnings`)."""
    from ._api import load_vehicle
    from ._params import with_params
    from ._ymd import tested_range_warnings

    car = load_vehicle(args.vehicle)
    changed = with_params(car, **_parse_set(getattr(args, "set", None) or []))
    if changed is not car and changed.has_tyre_models:
        read = set(tested_range_warnings(car))  # the reader warned of these
        for note in tested_range_warnings(changed):
            if note not in read:
                warnings.warn(f"{args.vehicle} with --set: {note}", stacklevel=2)
    return changed


def _load_track(args):
    from ._api import load_track

    return load_track(args.track, mesh_size=args.mesh_size, log_mode=args.log_mode, filter_dt=args.filter_dt)


def _format_lap(result, mesh_size: float) -> str:
    from solver import G

    k = result.kpis
    lines = [
        f"{result.car} @ {result.track}",
        f"  lap time            {result.lap_time:10.3f} s",
        f"  mesh size           {mesh_size:10.3g} m"
        + ("" if mesh_size == 1 else "   (OpenLAP used 1 m: --mesh-size 1 to compare)"),
        f"  friction            {result.settings['friction_model']}: mu_x {result.settings['mu_x']:.3f}, "
        f"mu_y {result.settings['mu_y']:.3f}",
    ]
    if "vehicle_changes" in result.settings:
        lines.append(f"  vehicle changes     {changes_text(result.settings['vehicle_changes'])}")
    if "log_mode" in result.settings:
        lines.append(
            f"  logged curvature    from {result.settings['log_mode']}, smoothed over "
            f"{result.settings['filter_dt_s']:g} s (--log-mode, --filter-dt)"
        )
    lines += ["  sector   time [s]   OpenLAP-style [s]"]
    for i, (t, t_ol) in enumerate(zip(result.sector_times, result.sector_times_openlap), 1):
        lines.append(f"  {i:6d} {t:10.3f} {t_ol:12.3f}")
    lines += [
        f"  speed min/mean/max  {k['speed_min_mps'] * 3.6:6.1f} / {k['speed_mean_mps'] * 3.6:6.1f} / "
        f"{k['speed_max_mps'] * 3.6:6.1f} km/h",
        f"  max lateral acc     {abs(k['lat_acc_max_mps2']) / G:6.2f} g",
        f"  max long. acc/dec   {k['long_acc_max_mps2'] / G:6.2f} / {k['long_acc_min_mps2'] / G:6.2f} g",
        f"  in corners          {k['percent_in_corners']:6.1f} %   (curvature != 0, OpenLAP's definition)",
        f"  accelerating        {k['percent_in_accel']:6.1f} %   full throttle {k['percent_in_full_throttle']:6.1f} %",
        f"  braking             {k['percent_in_decel']:6.1f} %   coasting {k['percent_in_coast']:6.1f} %",
        f"  gear shifts         {k['gear_shifts']:6d}",
        f"  energy used         {k['energy_used_J'] / 1e3:8.1f} kJ (at the engine)",
        f"  fuel used           {k['fuel_used_kg']:10.4f} kg",
    ]
    return "\n".join(lines)


def cmd_lap(args) -> int:
    _enable_x64()
    from ._api import simulate

    with warnings.catch_warnings(record=True) as caught:  # the readers' notes go into the summary too
        car = _load_car(args)
        track = _load_track(args)
    read = tuple(warning_lines(caught))
    try:
        result = simulate(
            car, track, openlap_compat=args.openlap_compat, friction=args.friction, smoothing=args.smoothing
        )
    except ValueError:  # a failed lap: the readers' notes may say why (a steep grade, a unit)
        print_warnings(read)
        raise
    changes = _parse_set(args.set or [])  # checked by _load_car
    settings = {**result.settings, "vehicle_changes": changes} if changes else result.settings
    result = dataclasses.replace(result, warnings=read + result.warnings, settings=settings)
    print_warnings(result.warnings)
    if args.json:
        print(json.dumps(result.summary(), indent=2))
        if args.out:
            _write_lap(result, car, track, args.out)
        return 0
    print(_format_lap(result, float(track.mesh_size)))
    if args.out:
        for path in _write_lap(result, car, track, args.out):
            print(f"  wrote {path}")
    return 0


def _write_lap(result, car, track, out):
    from .plots.lap import plot_lap

    return result.write(out) + plot_lap(result, car, track, out)


def cmd_drag(args) -> int:
    _enable_x64()
    from ._vehicle_report import straight_line_text, vehicle_report

    car = _load_car(args)
    r = vehicle_report(car, args.friction)
    print(f"Straight-line test (OpenDRAG model): {car.name}")
    print(f"  0-100 km/h               {straight_line_text(r['time_0_100_kph_s'], '8.3f', 's')}")
    print(f"  75 m from rest           {straight_line_text(r['time_75m_s'], '8.3f', 's')}")
    reached = None if r["top_speed_reached_mps"] is None else r["top_speed_reached_mps"] * 3.6
    print(f"  top speed reached        {straight_line_text(reached, '8.1f', 'km/h')}")
    print(f"  drag-limited top speed   {r['drag_limited_top_speed_mps'] * 3.6:8.1f} km/h")
    print(f"  rev-limited top speed    {r['rev_limited_top_speed_mps'] * 3.6:8.1f} km/h")
    braking = straight_line_text(r["braking_distance_m"], "8.1f", "m")
    print(f"  braking to rest          {braking} from the top speed reached")
    print(f"  grip                     {r['grip']}")
    if args.set:
        print(f"  vehicle changes          {changes_text(_parse_set(args.set))}")
    return 0


def _save_and_plot(obj, args, plot) -> None:
    """The shared tail of `jaxlap vehicle` and `jaxlap track`: --save the built object, --out its plots."""
    if args.save:
        from .io.saved import save

        print(f"  saved {save(obj, args.save)}")
    if args.out:
        for path in plot(obj, args.out):
            print(f"  wrote {path}")


def cmd_vehicle(args) -> int:
    _enable_x64()
    from ._vehicle_report import format_vehicle_report, vehicle_report
    from .plots.vehicle import plot_vehicle

    car = _load_car(args)
    print(format_vehicle_report(vehicle_report(car, args.friction)))
    if args.set:
        print(f"  vehicle changes         {changes_text(_parse_set(args.set))}")
    _save_and_plot(car, args, functools.partial(plot_vehicle, friction=args.friction))
    return 0


def cmd_track(args) -> int:
    _enable_x64()
    from ._track_report import format_track_report, track_report
    from .plots.track import plot_track

    track = _load_track(args)
    print(format_track_report(track_report(track)))
    _save_and_plot(track, args, plot_track)
    return 0


def cmd_new(args) -> int:
    from .io.templates import write_track_workbook, write_vehicle_workbook

    path = Path(args.path)
    if path.suffix.lower() != ".xlsx":
        raise ValueError(f"{path}: a workbook needs the suffix .xlsx (OpenLAP and Excel read it by that)")
    if path.exists() and not args.force:
        raise ValueError(f"{path} exists; use --force to overwrite")
    written = write_vehicle_workbook(path) if args.kind == "vehicle" else write_track_workbook(path)
    print(f"wrote blank {args.kind} workbook {written}")
    return 0


def cmd_tyre(args) -> int:
    _enable_x64()
    import tyre

    from ._tyre_report import format_tyre_report, tyre_report
    from .plots.tyre import plot_tyre

    if Path(args.file).suffix.lower() in (".npz", ".json"):
        raise ValueError(f"{args.file}: 'jaxlap tyre plot' takes a .tir file, not a coefficient grid or a saved car")
    model = tyre.load_tir(args.file, fittyp=args.fittyp)
    print(format_tyre_report(tyre_report(model)))
    for path in plot_tyre(model, args.out):
        print(f"wrote {path}")
    return 0


def cmd_tyre_fit(args) -> int:
    _enable_x64()
    import tyre

    from ._tyre_fit_report import format_fit_report, write_fit_report

    options = tyre.SegmentOptions(skip_before_s=args.skip_before, min_tread_temperature=args.min_tread_temperature)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = tyre.fit_ttc(args.runs, options)
    problem = fit.problem()
    print_warnings([note for note in warning_lines(caught) if note != problem])  # that one is the error
    print(format_fit_report(fit))
    if problem:
        raise ValueError(f"{problem}; no file written")
    for path in (args.out, args.grid):
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
    if args.out:
        print(f"wrote {tyre.save_tir(fit.model, args.out)}")
    if args.grid:
        print(f"wrote {tyre.save_grid(fit.grid, args.grid)}")
    if args.report:
        for path in write_fit_report(fit, args.report):
            print(f"wrote {path}")
    return 0


def cmd_ymd(args) -> int:
    _enable_x64()
    from ._ymd import diagram_summary, format_summary, steady_mu, write_diagram, yaw_moment_diagram

    with warnings.catch_warnings(record=True) as caught:  # printed, and kept in the JSON and ymd.json
        warnings.simplefilter("always")
        car = _load_car(args)
        diagram = yaw_moment_diagram(car, args.speed, args.steer_max, args.slip_max, args.resolution)
        try:
            steady = steady_mu(car)
        except ValueError as error:  # the diagram stands on its own: show it, and say why there is no steady mu
            steady = None
            warnings.warn(f"no steady-state mu: {error}", stacklevel=1)
    notes = warning_lines(caught)
    print_warnings(notes)
    summary = diagram_summary(diagram, steady) | {"warnings": notes}
    print(json.dumps(summary, indent=1) if args.json else format_summary(summary))
    if args.out:
        from .plots.ymd import plot_ymd

        for path in write_diagram(diagram, summary, args.out) + plot_ymd(diagram, args.out, steady):
            print(f"  wrote {path}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _add_figure_friction(p) -> None:
    """--friction of the straight-line test and the car's figures: the workbook's rows unless asked."""
    p.add_argument(
        "--friction",
        choices=["workbook", "tyre", "auto"],
        default="workbook",
        help="grip of the straight-line test and the figures: OpenLAP's friction rows (workbook, the default: "
        "OpenDRAG's model), the steady-state mu of the car's tyre models as its lap uses it (tyre), or tyre when "
        "the car has tyre models (auto)",
    )


def _add_vehicle(p, with_set=True):
    p.add_argument(
        "vehicle",
        nargs="?",
        default=str(examples.vehicle),
        help="OpenLAP vehicle workbook (.xlsx) or saved car (.npz/.json); default: the bundled FSAE car",
    )
    if with_set:
        p.add_argument(
            "--set",
            action="append",
            metavar="NAME=VALUE",
            help="change a parameter by canonical name in SI units (repeatable), e.g. --set mass=270",
        )


def _add_smoothing(p):
    p.add_argument(
        "--smoothing",
        type=float,
        default=0.0,
        help="round the powertrain's corners (gear choice, torque-curve points, rev limiter) over this width of "
        "road speed, m/s (default 0, the exact model; e.g. 1 for optimising ratios)",
    )


def _add_track_options(p):
    p.add_argument(
        "--mesh-size",
        type=float,
        help=f"mesh spacing in m (default {MESH_SIZE}; OpenLAP used 1); not for a saved track",
    )
    p.add_argument(
        "--log-mode",
        help="curvature source of a logged-data CSV track: latacc (a_y / v^2, the default) or yaw (yaw rate / v); "
        "OpenLAP's 'speed & latacc' and 'speed & yaw' work too; an error for a workbook track",
    )
    p.add_argument(
        "--filter-dt",
        type=float,
        help=f"moving-average window of a logged-data CSV track, s (default {FILTER_DT})",
    )


def _doc(description: str, *example_lines: str) -> dict:
    """add_parser keywords: what a command does, and examples below its options."""
    return dict(
        description=description,
        epilog="examples:\n" + "\n".join(f"  {line}" for line in example_lines),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def _one_line(message) -> str:
    return " ".join(str(message).split())


def warning_lines(caught) -> list[str]:
    """Recorded warnings (`warnings.catch_warnings(record=True)`) as one line each, as the CLI prints them."""
    return [_one_line(w.message) for w in caught]


def print_warnings(notes) -> None:
    """One 'jaxlap: warning:' line per note on stderr."""
    for note in notes:
        print(f"jaxlap: warning: {note}", file=sys.stderr)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """warnings.showwarning for the CLI: one 'jaxlap: warning:' line, no source location."""
    print_warnings([_one_line(message)])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="jaxlap", description="Differentiable lap time simulation (OpenLAP model).", epilog=EPILOG
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "lap",
        help="simulate a lap (default: the bundled FSAE car on the bundled track)",
        **_doc(
            "Simulate a lap of a car on a track (OpenLAP's point-mass model); print the lap and sector times and\n"
            "the speed, acceleration and energy figures, and optionally write the channels and plots.",
            "jaxlap lap",
            "jaxlap lap car.xlsx track.xlsx --mesh-size 1 --out results",
            "jaxlap lap car.xlsx log.csv --log-mode yaw --set mass=270 --set final_drive=3.9 --json",
        ),
    )
    _add_vehicle(p)
    p.add_argument(
        "track",
        nargs="?",
        default=str(examples.track),
        help="OpenTRACK workbook (.xlsx), logged-data CSV (.csv) or saved track (.npz/.json)",
    )
    _add_track_options(p)
    p.add_argument(
        "--out", type=output_folder, help="write summary.json, channels.csv, export_50Hz.csv and PNG plots here"
    )
    p.add_argument("--json", action="store_true", help="print only the summary JSON")
    p.add_argument(
        "--openlap-compat",
        action="store_true",
        help="reproduce OpenLAP exactly, including corner speeds that ignore engine power (its quirk 10)",
    )
    p.add_argument(
        "--friction",
        choices=["auto", "workbook", "tyre"],
        default="auto",
        help="friction model: the steady-state mu of the car's tyre models (tyre), OpenLAP's friction rows "
        "(workbook), or tyre when the car has tyre models (auto, the default)",
    )
    _add_smoothing(p)
    p.set_defaults(func=cmd_lap)

    p = sub.add_parser(
        "drag",
        help="straight-line test: 0-100 km/h, 75 m acceleration, top speed",
        **_doc(
            "Straight-line test of a car (OpenDRAG model): 0-100 km/h, 75 m from rest, top speeds, braking.",
            "jaxlap drag",
            "jaxlap drag car.xlsx --set mass=250",
        ),
    )
    _add_vehicle(p)
    _add_figure_friction(p)
    p.set_defaults(func=cmd_drag)

    p = sub.add_parser(
        "vehicle",
        help="print the built car and plot its powertrain and GGV envelope",
        **_doc(
            "Build a car from a vehicle workbook (or a saved car); print its parameters and performance figures,\n"
            "plot its powertrain and GGV envelope, and optionally save it.",
            "jaxlap vehicle car.xlsx",
            "jaxlap vehicle car.xlsx --out plots --save car.npz",
        ),
    )
    _add_vehicle(p)
    _add_figure_friction(p)
    p.add_argument("--out", type=output_folder, help="write PNG plots here")
    p.add_argument(
        "--save",
        type=output_file(".npz", ".json"),
        help="save the built car (.npz or .json) for reuse without the workbook",
    )
    p.set_defaults(func=cmd_vehicle)

    p = sub.add_parser(
        "track",
        help="print the meshed track and plot its map, curvature and elevation",
        **_doc(
            "Mesh a track (OpenTRACK shape-data workbook or logged-data CSV) as OpenLAP does; print its summary,\n"
            "plot its map, curvature and elevation, and optionally save the mesh.",
            "jaxlap track track.xlsx --mesh-size 1 --out plots",
            "jaxlap track log.csv --log-mode yaw --filter-dt 0.2 --save track.npz",
        ),
    )
    p.add_argument("track", nargs="?", default=str(examples.track), help="track file (default: bundled track)")
    _add_track_options(p)
    p.add_argument("--out", type=output_folder, help="write PNG plots here")
    p.add_argument(
        "--save",
        type=output_file(".npz", ".json"),
        help="save the meshed track (.npz or .json) for reuse without the workbook",
    )
    p.set_defaults(func=cmd_track)

    p = sub.add_parser(
        "new",
        help="write a blank OpenLAP-layout workbook to start from",
        **_doc(
            "Write a blank workbook in OpenLAP's layout to fill in: a vehicle (OpenVEHICLE) or a track\n"
            "(OpenTRACK shape data), with the unit and a one-line help text of each row.",
            "jaxlap new vehicle my_car.xlsx",
            "jaxlap new track my_track.xlsx --force",
        ),
    )
    p.add_argument("kind", choices=["vehicle", "track"], help="which workbook")
    p.add_argument("path", help="the .xlsx file to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=cmd_new)

    p = sub.add_parser(
        "tyre",
        help="tyre tools",
        **_doc("Tyre tools for Magic Formula tyres (.tir files).", "jaxlap tyre plot my_tyre.tir --out plots"),
    )
    tyre_sub = p.add_subparsers(dest="tyre_command", required=True)
    q = tyre_sub.add_parser(
        "plot",
        help="summarise and plot a .tir tyre: Fy(alpha), Fx(kappa), mu(Fz), friction ellipse",
        **_doc(
            "Print a summary of a .tir tyre (peak forces, mu, cornering stiffness, effective radius at three loads)\n"
            "and plot Fy(alpha), Fx(kappa), mu(Fz) and the friction ellipse.",
            "jaxlap tyre plot",
            "jaxlap tyre plot my_tyre.tir --out plots",
            "jaxlap tyre plot mf50_tyre.tir --fittyp 6",
        ),
    )
    q.add_argument("file", nargs="?", default=str(examples.tyre), help=".tir file (default: bundled FSAE tyre)")
    q.add_argument("--out", type=output_folder, default=".", help="output folder (default: current folder)")
    q.add_argument(
        "--fittyp",
        type=int,
        help="evaluate with this FITTYP instead of the file's (6 or 21: MF 5.2, 61, 62: MF 6.1/6.2), e.g. 6 for "
        "an MF-Tyre 5.0 (FITTYP 5) file",
    )
    q.set_defaults(func=cmd_tyre)
    q = tyre_sub.add_parser(
        "fit",
        help="fit Magic Formula tyres to FSAE TTC runs (.dat/.mat): per-bin grid and full MF 6.1 .tir",
        **_doc(
            "Read TTC cornering and drive/brake runs (ASCII .dat or MATLAB .mat, SI or US units, SAE signs),\n"
            "split them into sweeps, bin them by load, inclination, pressure and speed, fit the Magic Formula per bin\n"
            "and as one MF 6.1 model, and print what was found, the fit statistics and the car's mu_x/mu_y.",
            "jaxlap tyre fit B2356run4.dat B2356run8.dat --out tyre.tir",
            "jaxlap tyre fit cornering.mat drivebrake.mat --out tyre.tir --grid grid.npz --report fit_report",
        ),
    )
    q.add_argument("runs", nargs="+", help="TTC run files (.dat or .mat); cornering and/or drive/brake")
    q.add_argument("--out", type=output_file(".tir"), help="write the MF 6.1 fit as this .tir file")
    q.add_argument(
        "--grid",
        type=output_file(".npz", ".json"),
        help="write the per-bin coefficient grid (.npz or .json) for the four-wheel model",
    )
    q.add_argument(
        "--report",
        type=output_folder,
        help="write the fit report (text, JSON statistics, PNG plots) into this folder",
    )
    q.add_argument("--skip-before", type=float, metavar="SECONDS", help="skip samples before this ET (warm-up), s")
    q.add_argument(
        "--min-tread-temperature", type=float, metavar="DEG_C", help="skip samples with a colder centre tread, °C"
    )
    q.set_defaults(func=cmd_tyre_fit)

    p = sub.add_parser(
        "ymd",
        help="yaw moment diagram, stability derivatives and steady-state mu of a car with tyre models",
        **_doc(
            "Solve the four-wheel steady-state model over a road-wheel steer x body-slip grid at one speed (ISO 8855:\n"
            "Ay > 0 left, N > 0 counter-clockwise); print the limit point, the trim and limit stability/control\n"
            "derivatives and the speed-weighted steady-state mu; --out writes the plots and the matrices.",
            "jaxlap ymd",
            "jaxlap ymd car.xlsx --speed 20 --steer-max 15 --resolution 31 --out ymd_plots",
        ),
    )
    _add_vehicle(p)
    p.add_argument("--speed", type=float, default=DIAGRAM_SPEED, help=f"speed, m/s (>= 5; default {DIAGRAM_SPEED:g})")
    p.add_argument(
        "--steer-max",
        type=float,
        default=DIAGRAM_STEER_MAX_DEG,
        help=f"road-wheel steer range +-, deg (default {DIAGRAM_STEER_MAX_DEG:g})",
    )
    p.add_argument(
        "--slip-max",
        type=float,
        default=DIAGRAM_SLIP_MAX_DEG,
        help=f"body slip range +-, deg (default {DIAGRAM_SLIP_MAX_DEG:g})",
    )
    p.add_argument("--resolution", type=int, default=41, help="points per angle (default 41)")
    p.add_argument(
        "--out", type=output_folder, help="write ymd.png, steady_mu.png, the matrices (CSV) and ymd.json here"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_ymd)

    from ._sensitivity_cli import add_commands

    add_commands(sub)  # sensitivity, sweep, optimise
    return parser


def _error_text(err: Exception) -> str:
    """One line for an error: the message; for an OS error the file first and what went wrong, with the missing
    folder named (`[Errno 2] No such file or directory: 'x'` is Python's, not a person's)."""
    if isinstance(err, KeyError) and err.args:
        return str(err.args[0])
    if isinstance(err, OSError) and err.filename is not None and err.strerror:
        path = Path(err.filename)
        if isinstance(err, FileNotFoundError) and not path.parent.exists():
            return f"{path}: the folder {path.parent} does not exist"
        return f"{path}: {err.strerror.lower()}"
    return str(err)


def main(argv=None) -> int:
    """Entry point of the `jaxlap` console script; errors print one line and exit with status 2, warnings print
    one 'jaxlap: warning:' line each."""
    args = build_parser().parse_args(argv)
    previous, warnings.showwarning = warnings.showwarning, _show_warning
    try:
        return args.func(args)
    except BrokenPipeError:  # the output's reader stopped early (`jaxlap lap | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python's flush at exit would fail again
        return 0
    except (ValueError, OSError, KeyError) as err:
        print(f"jaxlap: error: {_error_text(err)}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
