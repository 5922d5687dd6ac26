"""TTC run reader: .dat/.mat layouts, SI and US-customary units, SAE → ISO-W signs, NaN rows, clear errors."""

import math
import warnings

import numpy as np
import pytest

import tyre

ROWS = [
    # ET   V     N     SA    IA   RL    RE    P      FX     FY      FZ      MZ    SL
    [0.00, 40.0, 400, 2.0, 1.0, 25.0, 25.5, 82.0, 100.0, -500.0, -1000.0, 12.0, 0.05],
    [0.01, 40.0, 400, -3.0, 1.0, 25.0, 25.5, 82.0, -50.0, 700.0, -1100.0, -8.0, -0.02],
]
NAMES = ["ET", "V", "N", "SA", "IA", "RL", "RE", "P", "FX", "FY", "FZ", "MZ", "SL"]
SI = ["sec", "kph", "rpm", "deg", "deg", "cm", "cm", "kPa", "N", "N", "N", "N-m", "none"]
US = ["sec", "mph", "rpm", "deg", "deg", "in", "in", "psi", "lb", "lb", "lb", "lb-ft", "none"]


def _dat(tmp_path, names=NAMES, units=SI, rows=ROWS, name="B1run1.dat", extra=""):
    body = "\n".join("\t".join(str(v) for v in r) for r in rows)
    path = tmp_path / name
    path.write_text("description line\n" + "\t".join(names) + "\n" + "\t".join(units) + "\n" + body + "\n" + extra)
    return path


def test_si_units_and_sae_to_iso_signs(tmp_path):
    run = tyre.read_ttc(_dat(tmp_path))
    assert run.description == "description line" and len(run) == 2 and run.dropped_rows == 0
    assert run["speed"][0] == pytest.approx(40 / 3.6)
    assert run["wheel_speed"][0] == pytest.approx(400 * 2 * math.pi / 60)
    assert run["loaded_radius"][0] == pytest.approx(0.25)
    assert run["pressure"][0] == pytest.approx(82e3)
    # SAE -> ISO-W: SA, FY, MZ change sign, FZ becomes positive; IA, FX, SL unchanged.
    np.testing.assert_allclose(run["alpha"], -np.radians([2.0, -3.0]))
    np.testing.assert_allclose(run["gamma"], np.radians([1.0, 1.0]))
    np.testing.assert_allclose(run["fy"], [500.0, -700.0])
    np.testing.assert_allclose(run["fz"], [1000.0, 1100.0])
    np.testing.assert_allclose(run["mz"], [-12.0, 8.0])
    np.testing.assert_allclose(run["fx"], [100.0, -50.0])
    np.testing.assert_allclose(run["kappa"], [0.05, -0.02])


def test_us_customary_units(tmp_path):
    run = tyre.read_ttc(_dat(tmp_path, units=US, name="A1run1.dat"))
    assert run["speed"][0] == pytest.approx(40 * 0.44704)
    assert run["loaded_radius"][0] == pytest.approx(25 * 0.0254)
    assert run["pressure"][0] == pytest.approx(82 * 6894.757, rel=1e-6)
    assert run["fz"][1] == pytest.approx(1100 * 4.448222, rel=1e-6)
    assert run["mz"][0] == pytest.approx(-12 * 1.355818, rel=1e-6)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"P": (12.0, None)}, r"channel P \('kPa'\): a median pressure of 12 kPa is outside the 30-1000 kPa"),
        (
            {"SA": (0.035, None)},
            r"channel SA \('deg'\): slip angles of at most 0.0525 deg cannot give the run's lateral force of 700 N",
        ),
        ({"SA": (2.0, "rad")}, r"channel SA \('rad'\): angles up to 171.9 deg .* degrees labelled as rad\?"),
        ({"IA": (1.0, "rad")}, r"channel IA \('rad'\): angles up to 57.3 deg are beyond"),
        ({"FZ": (0.7, None)}, r"channel FZ \('N'\): a median load of 0\.\d+ N is outside the 50-20000 N .*kN"),
    ],
)
def test_a_channel_implausible_in_its_unit_is_named(tmp_path, change, message):
    """psi written under a kPa label, radians under deg, degrees under rad: read as labelled, with a warning."""
    rows = [list(r) for r in ROWS]
    units = list(SI)
    for name, (scale, unit) in change.items():
        k = NAMES.index(name)
        for r in rows:
            r[k] *= scale / (abs(ROWS[0][k]) if name != "P" else ROWS[0][k])
        units[k] = unit or units[k]
    with pytest.warns(UserWarning, match=message):
        tyre.read_ttc(_dat(tmp_path, units=units, rows=rows))


def test_plausible_runs_read_without_a_warning(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tyre.read_ttc(_dat(tmp_path))
        tyre.read_ttc(_dat(tmp_path, units=US, name="A1run1.dat"))


def test_temperature_units_and_space_in_unit_token(tmp_path):
    names, units = NAMES + ["TSTC", "AMBTMP"], SI + ["deg F", "deg C"]
    rows = [r + [212.0, 20.0] for r in ROWS]
    run = tyre.read_ttc(_dat(tmp_path, names, units, rows))
    assert run["tread_temperature_centre"][0] == pytest.approx(100.0)
    assert run["ambient_temperature"][0] == pytest.approx(20.0)


def test_mat_reads_the_same_numbers(tmp_path):
    scipy_io = pytest.importorskip("scipy.io")
    data = np.array(ROWS)
    mat = {n: data[:, i] for i, n in enumerate(NAMES)}
    mat["channel"] = {"name": np.array(NAMES, dtype=object), "units": np.array(SI, dtype=object)}
    mat["testid"], mat["tireid"] = "Cornering", "test tyre"
    scipy_io.savemat(tmp_path / "B1run1.mat", mat)
    a, b = tyre.read_ttc(_dat(tmp_path)), tyre.read_ttc(tmp_path / "B1run1.mat")
    assert set(a.channels) == set(b.channels)
    for key in a.channels:
        np.testing.assert_allclose(a[key], b[key], err_msg=key)
    assert "Cornering" in b.description


def test_nan_rows_dropped_and_counted(tmp_path):
    rows = [ROWS[0], [0.02] + ["NaN"] + ROWS[1][2:], ROWS[1]]
    run = tyre.read_ttc(_dat(tmp_path, rows=rows))
    assert len(run) == 2 and run.dropped_rows == 1


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(names=NAMES[:-1] + ["XYZ"]), "unknown channel"),
        (dict(units=SI[:-2] + ["furlong", "none"]), "unknown unit 'furlong' of channel MZ"),
        (dict(units=SI[:3] + ["kPa"] + SI[4:]), "channel SA is a angle but its unit 'kPa' is a pressure"),
        (dict(rows=[ROWS[0], ROWS[1][:-1] + ["abc"]]), "line 5, channel SL: 'abc' is not a number"),
        (dict(extra="0.02\t40.0\t400"), "line 6: truncated file: 3 cells, expected 13"),
        (dict(units=[str(v) for v in ROWS[0]], rows=ROWS[1:]), "line 3: numbers where the units line belongs"),
        (
            dict(names=[n for n in NAMES if n != "FY"], rows=[r[:9] + r[10:] for r in ROWS], units=SI[:9] + SI[10:]),
            "required channel(s) ['FY'] missing",
        ),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path, change, message):
    path = _dat(tmp_path, **change)
    with pytest.raises(ValueError) as err:
        tyre.read_ttc(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_no_header_and_wrong_suffix(tmp_path):
    path = tmp_path / "x.dat"
    path.write_text("just\nsome\ntext\n")
    with pytest.raises(ValueError, match="no line of tab-separated TTC channel names"):
        tyre.read_ttc(path)
    with pytest.raises(ValueError, match="must be .dat or .mat"):
        tyre.read_ttc(_dat(tmp_path, name="run.csv"))


def test_shared_runs_dat_and_mat_agree(shared):
    folder = shared / "data" / "tyres" / "synthetic_ttc_format"
    for run in ("B0000run1", "B0000run2"):
        dat, mat = tyre.read_ttc(folder / f"{run}.dat"), tyre.read_ttc(folder / f"{run}.mat")
        assert len(dat) == len(mat) and dat.dropped_rows == 0
        for key, atol in (("fy", 0.006), ("fz", 0.006), ("alpha", math.radians(0.0006)), ("pressure", 6.0)):
            np.testing.assert_allclose(dat[key], mat[key], atol=atol, rtol=0, err_msg=f"{run} {key}")
        assert np.median(dat["fz"]) > 0  # SAE FZ < 0 became ISO-W Fz > 0


def test_older_rounds_without_sl_use_sr_as_slip_ratio(tmp_path):
    names = NAMES[:-1] + ["SR"]
    run = tyre.read_ttc(_dat(tmp_path, names=names))
    np.testing.assert_allclose(run["kappa"], [0.05, -0.02])
    np.testing.assert_allclose(run["slip_ratio_rl"], [0.05, -0.02])
