"""The tyre summary printed by `jaxlap tyre plot`."""

import numpy as np
import pytest

import tyre
from jaxlap import examples
from jaxlap._tyre_report import format_tyre_report, tyre_report


@pytest.fixture(scope="module")
def model():
    return tyre.load_tir(examples.tyre)


def test_report_figures(model):
    report = tyre_report(model)
    assert report["version"] == 61 and report["fnomin_N"] == 1000.0
    for row in report["loads"]:
        fz = row["fz_N"]
        # FSAE_Defaults has no vertical shift at zero camber, so the peak lateral force is mu_y * Fz.
        assert row["peak_fy_N"] == pytest.approx(row["muy"] * fz, rel=1e-4)
        assert 0 < row["peak_fy_alpha_deg"] < 30  # on the positive side, for every tyre alike
        assert -30 < row["peak_fy_negative_alpha_deg"] < 0
        out = tyre.forces(model, fz, 0.0, 0.0, 0.0)
        assert row["cornering_stiffness_N_per_rad"] == pytest.approx(abs(float(out.kya)))
        assert 0 < row["effective_radius_m"] < report["unloaded_radius_m"]
        assert row["rolling_moment_Nm"] < 0  # resists forward rolling (ISO-W)
    muy = [row["muy"] for row in report["loads"]]
    assert muy == sorted(muy, reverse=True)  # load sensitivity


def test_both_sides_of_the_peaks():
    # The symmetric FSAE tyre peaks alike on both sides; MFeval's MF 6.1 sample (conicity, ply steer) does not.
    for row in tyre_report(tyre.load_tir(examples.tyre))["loads"]:
        assert row["peak_fy_negative_N"] == pytest.approx(row["peak_fy_N"], rel=1e-6)
        assert row["peak_fy_negative_alpha_deg"] == pytest.approx(-row["peak_fy_alpha_deg"], abs=0.11)
        assert row["peak_fx_braking_kappa"] < 0 < row["peak_fx_kappa"]
    sample = tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")
    for row in tyre_report(sample)["loads"]:
        fz, alpha, kappa = row["fz_N"], np.deg2rad(row["peak_fy_negative_alpha_deg"]), row["peak_fx_braking_kappa"]
        assert row["peak_fy_negative_N"] == pytest.approx(abs(float(tyre.forces(sample, fz, 0.0, alpha, 0.0).fy)))
        assert row["peak_fx_braking_N"] == pytest.approx(abs(float(tyre.forces(sample, fz, kappa, 0.0, 0.0).fx)))
        assert abs(row["peak_fy_negative_N"] / row["peak_fy_N"] - 1) > 0.02  # a few per cent apart
    text = format_tyre_report(tyre_report(sample))
    assert "the other side, negative slip angles and braking (magnitudes):" in text


def test_format_has_units_and_flags_rising_peaks(model):
    report = tyre_report(model)
    text = format_tyre_report(report)
    assert "Tyre: FSAE_Defaults.tir (Magic Formula 6.1)" in text and "[N/deg]" in text and "kPa" in text
    assert "measured on             a left tyre: a car mirrors it for its right wheels" in text
    unlabelled = format_tyre_report({**report, "tyre_side": "SYMMETRIC"})
    assert "no side (TYRESIDE 'SYMMETRIC'): a car takes it as a right tyre" in unlabelled
    rising = {**report, "loads": [{**report["loads"][0], "peak_fx_braking_at_sweep_end": True}]}
    assert "still rising" in format_tyre_report(rising) and "still rising" not in text
    assert "beyond the tested" not in text  # FSAE_Defaults: ALPMAX 1.5 rad, KPUMAX 1
    narrow = tyre_report(tyre.replace(model, ALPMAX=0.1))  # data up to 5.7 deg: the peak is extrapolated
    assert all(row["peak_fy_beyond_tested"] for row in narrow["loads"])
    assert "*: beyond the tested slip angles" in format_tyre_report(narrow)
    assert np.isfinite([v for row in report["loads"] for v in row.values()]).all()


def test_mf62_is_labelled_62(model):
    mf62 = type(model)(params=model.params, fittyp=62, name="x.tir")
    assert "(Magic Formula 6.2)" in format_tyre_report(tyre_report(mf62))
