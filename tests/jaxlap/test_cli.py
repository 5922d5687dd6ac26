"""The `jaxlap` command line on the bundled examples."""

import json
import subprocess
import sys

import pytest

from jaxlap import examples
from jaxlap.cli import main


def test_lap_json_prints_only_json(capsys):
    assert main(["lap", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["lap_time_s"] > 0 and len(summary["sector_times_s"]) == 3
    assert summary["warnings"] == []
    # A reader's or --set's warning goes into the summary as well as to stderr: a saved summary keeps it.
    assert main(["lap", "--json", "--set", "cg_height=280", "--friction", "workbook"]) == 0
    out = capsys.readouterr()
    note = "parameter 'cg_height': 280 m is outside 0.05..1.5 m"
    assert any(note in w for w in json.loads(out.out)["warnings"]) and note in out.err


def test_a_failed_lap_keeps_the_readers_warnings(tmp_path, capsys):
    # A hill the car cannot climb (a typo in the elevation, 300 m over 100 m): the grade warning says why it fails.
    from tests.jaxlap.test_track_reader import write_workbook

    info = ("Hill", "Nowhere", "Town", "Permanent", "Open", "Forward", "Off")
    path = write_workbook(tmp_path / "hill.xlsx", [("Straight", 100, 0)], info=info, elevation=((0, 0), (100, 300)))
    assert main(["lap", "--friction", "workbook", str(examples.vehicle), str(path), "--mesh-size", "1"]) == 2
    err = capsys.readouterr().err
    assert "jaxlap: warning: " in err and "a grade of 300 %" in err
    assert err.index("a grade of 300 %") < err.index("jaxlap: error: ") and "cannot complete the lap" in err


def test_lap_with_set_and_out(tmp_path, capsys):
    assert main(["lap", "--set", "mass=320", "--set", "cl=-2.5", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lap time" in out and "sector" in out
    assert "mesh size                  0.5 m   (OpenLAP used 1 m" in out
    assert "vehicle changes     mass=320.0, cl=-2.5 (--set, SI units)" in out  # the summary says what was run
    assert json.loads((tmp_path / "summary.json").read_text())["settings"]["vehicle_changes"] == {
        "mass": 320.0,
        "cl": -2.5,
    }
    for name in (
        "summary.json",
        "channels.csv",
        "export_50Hz.csv",
        "speed_trace.png",
        "track_speed.png",
        "gg.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name


def test_drag_vehicle_track_new(tmp_path, capsys):
    assert main(["drag"]) == 0
    assert "0-100 km/h" in capsys.readouterr().out
    assert main(["drag", "--set", "mass=280"]) == 0  # what was changed is printed, as by jaxlap lap
    assert "vehicle changes          mass=280.0 (--set, SI units)" in capsys.readouterr().out
    assert main(["vehicle", "--out", str(tmp_path / "v"), "--save", str(tmp_path / "car.npz")]) == 0
    assert "top speed" in capsys.readouterr().out
    assert main(["track", "--out", str(tmp_path / "t"), "--save", str(tmp_path / "track.npz")]) == 0
    with pytest.raises(SystemExit):  # a name NumPy would silently extend to track.txt.npz
        main(["track", "--save", str(tmp_path / "track.txt")])
    assert "expected a file name ending in .npz or .json" in capsys.readouterr().err
    capsys.readouterr()
    assert main(["lap", str(tmp_path / "car.npz"), str(tmp_path / "track.npz"), "--json"]) == 0
    saved = json.loads(capsys.readouterr().out)["lap_time_s"]
    assert main(["lap", str(tmp_path / "car.npz"), str(tmp_path / "track.npz"), "--mesh-size", "2"]) == 2
    assert "a saved track keeps the mesh it was saved with; mesh_size (--mesh-size) applies" in capsys.readouterr().err
    assert main(["lap", "--json"]) == 0
    assert saved == pytest.approx(json.loads(capsys.readouterr().out)["lap_time_s"], rel=1e-12)
    assert main(["new", "vehicle", str(tmp_path / "blank.xlsx")]) == 0
    assert main(["new", "track", str(tmp_path / "blank_track.xlsx")]) == 0
    assert (tmp_path / "blank.xlsx").exists() and (tmp_path / "blank_track.xlsx").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["lap", "missing.xlsx"], "vehicle file missing.xlsx: not found"),
        (["new", "vehicle", "car.txt"], "car.txt: a workbook needs the suffix .xlsx"),
        (["lap", str(examples.vehicle), "missing.xlsx"], "track file missing.xlsx: not found"),
        (["tyre", "plot", "missing.tir"], "tyre file missing.tir: not found"),
        (["lap", str(examples.track)], "a track workbook (sheet 'Shape', no sheet 'Torque Curve'), not a vehicle"),
        (["track", str(examples.vehicle)], "a vehicle workbook (sheet 'Torque Curve', no sheet 'Shape'), not a track"),
        (
            ["lap", str(examples.vehicle.parent / "tyres" / "FSAE_Defaults.tir")],
            "unsupported vehicle file suffix '.tir' (a tyre",
        ),
        (["lap", "--set", "mas=3"], "valid names"),
        (["lap", "--set", "mass=-3"], "must be > 0"),
        (["lap", "--set", "mass=inf"], "parameter 'mass' must be a finite number, > 0 kg, got inf"),
        (["drag", "--set", "drive=AWD"], "unknown parameter 'drive'"),  # not a number to set
        (["drag", "--set", "mass=280", "--set", "mass=290"], "--set mass is given twice (280.0 and 290)"),
        (["lap", "--mesh-size", "-1"], "mesh"),
        (["new", "track", "no-such-folder/t.xlsx"], "no-such-folder/t.xlsx: the folder no-such-folder does not exist"),
    ],
)
def test_errors_are_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jaxlap: error:") and message in err and "Traceback" not in err


def test_tyre_plot_of_the_bundled_tyre(tmp_path, capsys):
    assert main(["tyre", "plot", "--out", str(tmp_path)]) == 0
    assert len(list(tmp_path.glob("*.png"))) == 4
    assert "Tyre: FSAE_Defaults.tir" in capsys.readouterr().out


def test_version_and_every_command_help_has_a_description_and_examples(capsys):
    import jaxlap

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"jaxlap {jaxlap.__version__}"
    for command in (["lap"], ["drag"], ["vehicle"], ["track"], ["new"], ["tyre"], ["tyre", "plot"]):
        with pytest.raises(SystemExit):
            main([*command, "-h"])
        text = capsys.readouterr().out
        usage, description = text.split("\n\n")[:2]
        assert usage.startswith("usage: jaxlap " + " ".join(command)) and len(description) > 30, command
        assert "\nexamples:\n  jaxlap " + command[0] in text, command
    with pytest.raises(SystemExit):
        main(["track", "-h"])
    assert "(default 0.1)" in capsys.readouterr().out  # --filter-dt


def test_warnings_print_one_jaxlap_line(tmp_path, capsys):
    from tests.jaxlap.test_track_reader import INFO, write_workbook

    info = INFO[:4] + ("Open",) + INFO[5:]  # a closed straight would also warn that its ends do not meet
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 50, 0), ("Straight", 50, 200)], info=info)
    assert main(["track", str(path)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"jaxlap: warning: {path}: sheet 'Shape', row 3: Straight with Corner Radius 200.0 m (expected 0); "
        "treated as a straight"
    ]


def test_log_mode_spellings_and_workbook_error(tmp_path, capsys):
    from tests.jaxlap.test_track_reader import circle_log, write_log

    log = write_log(tmp_path / "log.csv", circle_log())
    assert main(["track", str(log), "--log-mode", "yaw"]) == 0
    yaw = capsys.readouterr().out
    assert main(["track", str(log), "--log-mode", "speed & yaw"]) == 0
    assert capsys.readouterr().out == yaw
    assert main(["track", "--log-mode", "yaw"]) == 2
    assert "log_mode 'yaw' applies to logged-data .csv tracks only" in capsys.readouterr().err
    assert main(["track", str(log), "--log-mode", "sideways"]) == 2
    assert "log_mode must be one of 'latacc', 'yaw'" in capsys.readouterr().err


def test_tyre_plot_passes_fittyp(tmp_path, capsys):
    from tests.tyre.test_tyre_tir import _core_file

    path = tmp_path / "mf50.tir"
    path.write_text(_core_file(fittyp=5))
    assert main(["tyre", "plot", str(path)]) == 2
    assert "--fittyp 6" in capsys.readouterr().err
    assert main(["tyre", "plot", str(path), "--fittyp", "7"]) == 2  # passed through: 7 is refused by load_tir
    assert "fittyp=7 is not supported" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", ["xlsx", "csv", "tir"])
def test_unreadable_files_are_one_line_errors(tmp_path, capsys, suffix):
    path = tmp_path / f"broken.{suffix}"
    path.write_bytes(b"PK\x03\x04\x00\x00\x08\x00truncated")
    argv = {"xlsx": ["lap", str(path)], "csv": ["track", str(path)], "tir": ["tyre", "plot", str(path)]}[suffix]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"jaxlap: error: {path}: not a readable .{suffix}") and "\n" not in err


def test_output_to_a_reader_that_stops_early_is_not_an_error():
    """`jaxlap ... | head`: the pipe closes under a command's printing, which ends quietly with status 0."""
    code = (
        "import sys\nimport jaxlap.cli as cli\n"
        "def cmd_new(args):\n    for _ in range(100_000):\n        print('x' * 60)\n    return 0\n"
        "cli.cmd_new = cmd_new\nsys.exit(cli.main(['new', 'vehicle', 'unused.xlsx']))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()  # the reader stops
    assert proc.wait(timeout=120) == 0
    assert proc.stderr.read() == b""


def test_out_takes_a_folder_not_a_file(tmp_path, capsys):
    """Checked before anything is computed (the lap's results would be lost at the end)."""
    taken = tmp_path / "notes.txt"
    taken.write_text("mine")
    with pytest.raises(SystemExit) as info:
        main(["lap", "--out", str(taken)])
    assert info.value.code == 2 and f"argument --out: {taken} is a file; expected a folder" in capsys.readouterr().err
    assert taken.read_text() == "mine"
    with pytest.raises(SystemExit) as info:  # a folder that cannot be made is named before the lap runs
        main(["lap", "--out", str(taken / "plots")])
    assert info.value.code == 2 and f"argument --out: {taken / 'plots'}: cannot create the folder" in (
        capsys.readouterr().err
    )


def test_an_os_error_names_its_file_first():
    from jaxlap.cli import _error_text

    assert _error_text(PermissionError(13, "Permission denied", "/results/run1")) == "/results/run1: permission denied"
    assert _error_text(KeyError("no sheet 'Info'")) == "no sheet 'Info'"
