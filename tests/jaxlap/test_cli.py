"""The `jaxlap` command line on the bundled examples."""

import json

import pytest

from jaxlap.cli import main


def test_lap_json_prints_only_json(capsys):
    assert main(["lap", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["lap_time_s"] > 0 and len(summary["sector_times_s"]) == 3


def test_lap_with_set_and_out(tmp_path, capsys):
    assert main(["lap", "--set", "mass=320", "--set", "cl=-2.5", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lap time" in out and "sector" in out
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
    assert main(["vehicle", "--out", str(tmp_path / "v"), "--save", str(tmp_path / "car.npz")]) == 0
    assert "top speed" in capsys.readouterr().out
    assert main(["track", "--out", str(tmp_path / "t"), "--save", str(tmp_path / "track.npz")]) == 0
    capsys.readouterr()
    assert main(["lap", str(tmp_path / "car.npz"), str(tmp_path / "track.npz"), "--json"]) == 0
    saved = json.loads(capsys.readouterr().out)["lap_time_s"]
    assert main(["lap", "--json"]) == 0
    assert saved == pytest.approx(json.loads(capsys.readouterr().out)["lap_time_s"], rel=1e-12)
    assert main(["new", "vehicle", str(tmp_path / "blank.xlsx")]) == 0
    assert main(["new", "track", str(tmp_path / "blank_track.xlsx")]) == 0
    assert (tmp_path / "blank.xlsx").exists() and (tmp_path / "blank_track.xlsx").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["lap", "missing.xlsx"], "missing.xlsx"),
        (["lap", "--set", "mas=3"], "valid names"),
        (["lap", "--set", "mass=-3"], "mass must be > 0"),
        (["lap", "--mesh-size", "-1"], "mesh"),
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
