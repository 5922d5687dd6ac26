"""Magic Formula outputs against the MFeval 4.3.1 reference CSV: every set, use mode and output column."""

import csv
from pathlib import Path

import numpy as np
import pytest

import tyre
from jaxlap import examples

# CSV column -> Forces attribute: every output column of the CSV.
COLUMNS = {
    "Fx_N": "fx",
    "Fy_N": "fy",
    "Mz_Nm": "mz",
    "mux": "mux",
    "muy": "muy",
    "t_m": "trail",
    "Mzr_Nm": "mzr",
    "Kya_N_per_rad": "kya",
    "Kxk_N": "kxk",
    "Mx_Nm": "mx",
    "My_Nm": "my",
    "Re_m": "re",
}
GROUPS = [("mf61_sample", "211"), ("mf61_sample", "221"), ("mf52_sample", "211")]
SUBSET = Path(__file__).parent / "data/mf_reference_subset.csv"  # every 16th row, bundled (BSD-3-Clause)


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for key in GROUPS:
        sel = [r for r in rows if (r["set"], r["use_mode"]) == key]
        cols = {
            k: np.array([float(r[k]) for r in sel]) for k in sel[0] if k not in ("set", "tir_file", "use_mode", "sweep")
        }
        out[key] = (sel[0]["tir_file"], cols)
    return out


@pytest.fixture(scope="module", params=["bundled subset", "shared full"])
def reference(request):
    """The reference values: the bundled subset always, the full shared CSV where ../shared is present."""
    if request.param == "bundled subset":
        return _read(SUBSET)
    return _read(request.getfixturevalue("shared") / "data/tyres/reference/mf_reference.csv")


def _evaluate(reference, key):
    tir_file, cols = reference[key]
    model = tyre.load_tir(examples.tyres / tir_file)
    pressure = np.where(cols["P_Pa"] == 0, float(model["INFLPRES"]), cols["P_Pa"])  # 0 = "not given"
    out = tyre.forces(
        model,
        cols["Fz_N"],
        cols["kappa"],
        cols["alpha_rad"],
        cols["gamma_rad"],
        pressure,
        cols["Vx_mps"],
        alpha_star=key[1] == "221",
    )
    return cols, out


def _check(got, ref, name, atol=1e-6):
    got, ref = np.asarray(got), np.asarray(ref)
    err = np.abs(got - ref)
    tol = atol + 1e-9 * np.abs(ref)
    assert (err <= tol).all(), f"{name}: {int((err > tol).sum())} of {err.size} rows off, max error {err.max():.3g}"


@pytest.mark.parametrize("key", GROUPS, ids=lambda k: f"{k[0]}-{k[1]}")
def test_forces_and_diagnostics(reference, key):
    cols, out = _evaluate(reference, key)
    for column in ("Fx_N", "Fy_N", "mux", "muy", "Kya_N_per_rad", "Kxk_N"):
        _check(getattr(out, COLUMNS[column]), cols[column], f"{key} {column}")


@pytest.mark.parametrize("key", GROUPS, ids=lambda k: f"{k[0]}-{k[1]}")
def test_aligning_moment(reference, key):
    cols, out = _evaluate(reference, key)
    for column in ("Mz_Nm", "t_m", "Mzr_Nm"):
        _check(getattr(out, COLUMNS[column]), cols[column], f"{key} {column}")


@pytest.mark.parametrize("key", GROUPS, ids=lambda k: f"{k[0]}-{k[1]}")
def test_overturning_rolling_moments_and_effective_radius(reference, key):
    cols, out = _evaluate(reference, key)
    _check(out.mx, cols["Mx_Nm"], f"{key} Mx_Nm")
    _check(out.my, cols["My_Nm"], f"{key} My_Nm")
    _check(out.re, cols["Re_m"], f"{key} Re_m", atol=1e-12)  # metres: relative only


def test_sanity_row():
    model = tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")
    out = tyre.forces(model, 4000.0, 0.0, np.deg2rad(5.0), 0.0, 260e3)
    np.testing.assert_allclose(out.fy, -4068.532004, atol=1e-6)
    np.testing.assert_allclose(out.mz, 20.913287, atol=1e-6)
    np.testing.assert_allclose(out.muy, 1.0624232, atol=1e-7)


def test_obfuscated_readme_value(shared):
    with pytest.warns(UserWarning, match="INFLPRES"):
        model = tyre.load_tir(shared / "data/tyres/gpl-3.0_teasit/obfuscated.tir")
    out = tyre.forces(model, model["FNOMIN"], 0.0, np.deg2rad(5.0), 0.0, 97e3)
    assert round(float(out.fy)) == -2621
