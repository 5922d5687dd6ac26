"""`jaxlap tyre fit`: small hand-made TTC runs in, a .tir, a grid, a report and the car's mu out."""

import math

import numpy as np
import pytest

import tyre
from jaxlap import examples
from jaxlap.cli import main
from tests.tyre.ttc_runs import US_FACTORS, sweep_run, to_us, write_dat


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ttc")
    truth = tyre.load_tir(examples.tyre)
    corner = sweep_run(truth, "cornering", (300.0, 900.0), gammas=(0.0, math.radians(3)), seed=5)
    drive = sweep_run(truth, "drive/brake", (300.0, 900.0), alphas=(0.0, math.radians(4)), seed=6)
    units, us_corner = to_us(corner)
    return [write_dat(folder / "A9run1.dat", us_corner, units=units), write_dat(folder / "B9run2.dat", drive)]


def test_tyre_fit_writes_tir_grid_and_report(runs, tmp_path, capsys):
    out, grid, report = tmp_path / "fit.tir", tmp_path / "grid.npz", tmp_path / "report"
    assert main(["tyre", "fit", *map(str, runs), "--out", str(out), "--grid", str(grid), "--report", str(report)]) == 0
    text = capsys.readouterr().out
    assert "A9run1.dat: cornering run" in text and "B9run2.dat: drive/brake run" in text
    assert "mu_x = " in text and "mu_y = " in text and "Magic Formula 6.1 fit" in text
    assert "Per-bin aligning moment fits" in text
    model = tyre.load_tir(out)
    assert model.version == 61 and float(model["PDY1"]) == pytest.approx(3.0, rel=0.1)  # read from US-unit data
    g = tyre.load_grid(grid)
    assert g.fz.shape == (2,) and g.gamma.shape == (2,) and g.has_longitudinal
    names = {p.name for p in report.iterdir()}
    assert {"fit_report.txt", "fit_summary.json", "fit_fy.png", "fit_fx.png", "fit_trends.png"} <= names
    assert {"fit_mz.png", "fit_combined.png", "fit_residuals.png"} <= names


def test_us_unit_helper_is_consistent():
    cols = {"FZ": np.array([-100.0]), "P": np.array([83.0])}
    units, us = to_us(cols)
    assert us["FZ"][0] * US_FACTORS["FZ"] == pytest.approx(-100.0) and units == ["lb", "psi"]


def test_tyre_fit_bad_file_is_one_line_error(tmp_path, capsys):
    bad = tmp_path / "B1run1.dat"
    bad.write_text("desc\nET\tSA\tIA\tP\tFX\tFY\tFZ\nsec\tdeg\tdeg\tkPa\tN\tN\tN\n0\t1\t0\t83\t0\tx\t-500\n")
    assert main(["tyre", "fit", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "line 4, channel FY: 'x' is not a number" in err and err.count("\n") == 1


def test_tyre_fit_skip_before_drops_warm_up(runs, capsys):
    assert main(["tyre", "fit", str(runs[0]), "--skip-before", "1e6"]) == 2
    err = capsys.readouterr().err
    assert (
        "no cornering sweeps found in A9run1.dat" in err
        and "(after skipping the samples before ET 1e+06 s: too strict?)" in err
    )


def test_tyre_fit_output_names_are_checked_before_the_fit(runs, tmp_path, capsys):
    taken = tmp_path / "notes.txt"
    taken.write_text("mine")
    for option, value, message in [
        (
            "--grid",
            str(tmp_path / "g.csv"),
            "argument --grid: " + str(tmp_path / "g.csv") + ": expected a file name ending in .npz or .json",
        ),
        (
            "--out",
            str(tmp_path / "fit.txt"),
            "argument --out: " + str(tmp_path / "fit.txt") + ": expected a file name ending in .tir",
        ),
        ("--report", str(taken), f"argument --report: {taken} is a file; expected a folder"),
    ]:
        with pytest.raises(SystemExit) as info:
            main(["tyre", "fit", str(runs[0]), option, value])
        assert info.value.code == 2 and message in capsys.readouterr().err


def test_tyre_plot_names_a_grid_given_for_a_tir(tmp_path, capsys):
    assert main(["tyre", "plot", str(tmp_path / "grid.npz")]) == 2
    assert "'jaxlap tyre plot' takes a .tir file, not a coefficient grid" in capsys.readouterr().err


def test_fitted_friction_sets_the_cars_parameters():
    # A fit's friction by the car's names and units: the FSAE tyre's PDY1 = 3 and PDY2 = -0.5 at FNOMIN 1000 N.
    import types

    import jaxlap
    from jaxlap._tyre_fit_report import format_friction
    from solver import G

    model = tyre.load_tir(examples.tyre)
    fit = types.SimpleNamespace(friction=lambda: tyre.friction_parameters(model, has_longitudinal=False))
    values = jaxlap.fitted_friction(fit)
    assert set(values) == {"mu_y", "mu_y_load_rating", "mu_y_sensitivity"}  # no slip-ratio data: mu_x left alone
    assert values["mu_y"] == pytest.approx(3.0) and values["mu_y_sensitivity"] == pytest.approx(0.5 / 1000.0)
    assert values["mu_y_load_rating"] == pytest.approx(1000.0 / G)  # kg, as OpenLAP's row
    car = jaxlap.with_params(jaxlap.load_vehicle(examples.vehicle), **values)
    assert float(car.mu_y) == pytest.approx(3.0)
    text = format_friction(fit.friction())
    assert f"mu_y_load_rating = {1000.0 / G:.2f} kg" in text and "mu_x: no slip-ratio data" in text


def test_a_fit_that_is_no_tyre_model_writes_no_file(tmp_path, capsys):
    """Loads in kN labelled N: the reader warns, and the fit, which explains almost none of the lateral force, is
    an error instead of a .tir of nonsense coefficients."""
    truth = tyre.load_tir(examples.tyre)
    corner = sweep_run(truth, "cornering", (300.0, 900.0), seed=5)
    path = write_dat(tmp_path / "K1run1.dat", {**corner, "FZ": corner["FZ"] / 1000})
    out = tmp_path / "fit.tir"
    assert main(["tyre", "fit", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "kN" in err  # the reader's warning
    assert "jaxlap: error: the fitted tyre explains little of the measured lateral force (R2 0.0" in err
    assert err.count("explains little") == 1 and "no file written" in err and not out.exists()


def test_a_pressure_channel_in_another_unit_is_named(tmp_path, capsys):
    """Bar written into a kPa channel: the fit stops naming the channel, not a .tir key."""
    truth = tyre.load_tir(examples.tyre)
    corner = sweep_run(truth, "cornering", (300.0, 900.0), seed=5)
    path = write_dat(tmp_path / "P1run1.dat", {**corner, "P": corner["P"] / 100})
    assert main(["tyre", "fit", str(path)]) == 2
    err = capsys.readouterr().err
    assert "jaxlap: error: the runs' middle pressure is 0." in err and "check the unit of their channel P" in err
