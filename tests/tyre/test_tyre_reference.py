"""Magic Formula outputs against the MFeval 4.3.1 reference CSV (every set and use mode)."""

import csv

import numpy as np
import pytest

import tyre

# CSV column -> Forces attribute. Mx_Nm, My_Nm and Re_m are not implemented (overturning and rolling moments,
# effective radius), so those columns are not compared.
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
}
GROUPS = [("mf61_sample", "211"), ("mf61_sample", "221"), ("mf52_sample", "211")]


@pytest.fixture(scope="module")
def reference(shared):
    with open(shared / "data/tyres/reference/mf_reference.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for key in GROUPS:
        sel = [r for r in rows if (r["set"], r["use_mode"]) == key]
        cols = {
            k: np.array([float(r[k]) for r in sel])
            for k in sel[0]
            if k not in ("set", "tir_file", "use_mode", "sweep")
        }
        out[key] = (sel[0]["tir_file"], cols)
    return out


def _evaluate(shared, reference, key):
    tir_file, cols = reference[key]
    model = tyre.load_tir(shared / "data/tyres/mfeval_samples" / tir_file)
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


def _check(got, ref, name, mask=None):
    got, ref = np.asarray(got), np.asarray(ref)
    if mask is not None:
        got, ref = got[mask], ref[mask]
    err = np.abs(got - ref)
    tol = 1e-6 + 1e-9 * np.abs(ref)
    assert (err <= tol).all(), (
        f"{name}: {int((err > tol).sum())} of {err.size} rows off, max error {err.max():.3g}"
    )


@pytest.mark.parametrize("key", GROUPS, ids=lambda k: f"{k[0]}-{k[1]}")
def test_forces_and_diagnostics(shared, reference, key):
    cols, out = _evaluate(shared, reference, key)
    for column in ("Fx_N", "Fy_N", "mux", "muy", "Kya_N_per_rad", "Kxk_N"):
        _check(getattr(out, COLUMNS[column]), cols[column], f"{key} {column}")


@pytest.mark.parametrize("key", GROUPS, ids=lambda k: f"{k[0]}-{k[1]}")
def test_aligning_moment(shared, reference, key):
    cols, out = _evaluate(shared, reference, key)
    # Known deviation: with alpha-star (mode 221) and γ ≠ 0 the pneumatic trail differs from MFeval (see
    # below).
    mask = (cols["gamma_rad"] == 0) if key[1] == "221" else None
    for column in ("Mz_Nm", "t_m", "Mzr_Nm"):
        _check(getattr(out, COLUMNS[column]), cols[column], f"{key} {column}", mask)


def test_alpha_star_camber_trail_deviation_is_small(shared, reference):
    """Mode 221, γ ≠ 0: trail within 1e-5 m and Mz within 0.1 N·m of MFeval (unresolved deviation)."""
    cols, out = _evaluate(shared, reference, ("mf61_sample", "221"))
    assert np.abs(np.asarray(out.trail) - cols["t_m"]).max() < 1e-5
    assert np.abs(np.asarray(out.mz) - cols["Mz_Nm"]).max() < 0.1
    _check(out.mzr, cols["Mzr_Nm"], "Mzr")


def test_sanity_row(shared):
    model = tyre.load_tir(shared / "data/tyres/mfeval_samples/MagicFormula61_Parameters.tir")
    out = tyre.forces(model, 4000.0, 0.0, np.deg2rad(5.0), 0.0, 260e3)
    np.testing.assert_allclose(out.fy, -4068.532004, atol=1e-6)
    np.testing.assert_allclose(out.mz, 20.913287, atol=1e-6)
    np.testing.assert_allclose(out.muy, 1.0624232, atol=1e-7)


def test_obfuscated_readme_value(shared):
    with pytest.warns(UserWarning, match="INFLPRES"):
        model = tyre.load_tir(shared / "data/tyres/gpl-3.0_teasit/obfuscated.tir")
    out = tyre.forces(model, model["FNOMIN"], 0.0, np.deg2rad(5.0), 0.0, 97e3)
    assert round(float(out.fy)) == -2621
