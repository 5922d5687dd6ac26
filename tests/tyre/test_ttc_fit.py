"""Magic Formula fitting: the LM solver against SciPy, per-bin fits and the full MF 6.1 fit recovering known tyres."""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tyre
from jaxlap import examples

from .ttc_runs import SWEEP, evaluate, sweep_run, write_dat

_grid_forces = jax.jit(tyre.grid_forces)
ALPHA = np.radians(np.linspace(-30, 30, SWEEP))
KAPPA = np.linspace(-0.6, 0.6, SWEEP)


T = np.linspace(0, 4, 80)
SCALE = 0.05


def _residual(x, t, y):
    return (x[0] * jnp.exp(-x[1] * t) + x[2] - y) / SCALE


# One compiled solver for both LM tests (same residual, shapes and options).
_solve = jax.jit(functools.partial(tyre.least_squares, _residual))


def test_lm_matches_scipy_soft_l1_with_outliers():
    scipy_opt = pytest.importorskip("scipy.optimize")
    rng = np.random.default_rng(3)
    y = 2.0 * np.exp(-1.3 * T) + 0.5 + rng.normal(0, 0.02, T.size)
    y[::9] += 1.0  # outliers
    lower, upper = jnp.array([0.0, 0.0, -1.0]), jnp.array([10.0, 10.0, 1.0])
    got = _solve(jnp.array([1.0, 0.5, 0.0]), lower, upper, T, y, active=jnp.ones(3, bool))
    ref = scipy_opt.least_squares(
        lambda x: _residual(x, T, y), [1.0, 0.5, 0.0], loss="soft_l1", bounds=(lower, upper), xtol=1e-12, ftol=1e-12
    )
    np.testing.assert_allclose(got.x, ref.x, rtol=1e-5)
    assert float(got.cost) == pytest.approx(2 * ref.cost, rel=1e-8)  # SciPy's cost is ½ Σ ρ
    assert abs(float(got.x[1]) - 1.3) < 0.05  # the outliers barely move the robust fit


def test_lm_bounds_and_fixed_parameters():
    y = 2.0 * np.exp(-1.3 * T) + 0.5
    lower, upper = jnp.array([0.0, 0.0, -1.0]), jnp.array([10.0, 1.0, 1.0])  # the true rate 1.3 is out of bounds
    got = _solve(jnp.array([1.0, 0.5, 0.4]), lower, upper, T, y, active=jnp.array([True, True, False]))
    assert float(got.x[1]) == pytest.approx(1.0)  # at its bound
    assert float(got.x[2]) == 0.4  # fixed
    assert float(got.cost) < float(got.initial_cost)


@pytest.fixture(scope="module")
def truth():
    return tyre.load_tir(examples.tyre)


@pytest.fixture(scope="module")
def small_fit(truth, tmp_path_factory):
    """A full fit of two small hand-made runs (2 loads x 2 inclinations cornering, 2 loads drive/brake); the
    cornering run has outliers (every 50th FY sample 300 N off) that the robust loss must ignore."""
    folder = tmp_path_factory.mktemp("runs")
    loads = (300.0, 900.0)
    corner = sweep_run(truth, "cornering", loads, gammas=(0.0, math.radians(3)), amplitude=math.radians(20), seed=1)
    corner["FY"] = corner["FY"] + np.where(np.arange(len(corner["FY"])) % 50 == 0, 300.0, 0.0)
    drive = sweep_run(truth, "drive/brake", loads, alphas=(0.0, math.radians(4)), amplitude=0.3, seed=2)
    runs = [write_dat(folder / "B9run1.dat", corner), write_dat(folder / "B9run2.dat", drive)]
    return tyre.fit_ttc(runs), runs


def test_per_bin_fits_recover_peak_and_stiffness(truth, small_fit):
    fit, _ = small_fit
    assert len(fit.lateral) == 4 and len(fit.longitudinal) == 2
    for fits, lateral in ((fit.lateral, True), (fit.longitudinal, False)):
        slip = ALPHA if lateral else KAPPA
        fz, gamma = [f.bin.fz for f in fits], [f.bin.gamma for f in fits]
        ref = evaluate(truth, fz, 0.0 if lateral else slip, slip if lateral else 0.0, gamma)
        for i, f in enumerate(fits):
            _check_bin(f, slip, ref["fy0" if lateral else "fx0"][i], ref["kya" if lateral else "kxk"][i, 0], lateral)


def test_per_bin_aligning_moment_fits(truth, small_fit):
    fit, _ = small_fit
    assert len(fit.aligning) == 4 and all(f.channel == "mz" for f in fit.aligning)
    alpha = np.radians(np.linspace(-20, 20, SWEEP))  # the swept range of the hand-made runs
    fz, gamma = [f.bin.fz for f in fit.aligning], [f.bin.gamma for f in fit.aligning]
    ref = evaluate(truth, fz, 0.0, alpha, gamma)["mz"]
    for f, mz in zip(fit.aligning, ref):
        got = f.predict(alpha)
        assert got.max() == pytest.approx(mz.max(), rel=0.03) and got.min() == pytest.approx(mz.min(), rel=0.03)
        assert f.r2 > 0.99


def _check_bin(f, slip, force, stiffness, lateral):
    got = f.predict(slip)
    assert got.max() == pytest.approx(force.max(), rel=0.01)
    assert got.min() == pytest.approx(force.min(), rel=0.01)
    assert f.values["kya" if lateral else "kxk"] == pytest.approx(stiffness, rel=0.02)
    if lateral:  # median residual: the outliers are in the RMS
        assert np.median(np.abs(got_at_data(f))) < 6.0
    else:
        assert f.rms < 6.0 and f.r2 > 0.999  # noise sigma 4 N


def got_at_data(f):
    """Residuals of a bin fit at its own samples, N."""
    return f.predict(f.bin.slip, f.bin.data["fz"]) - f.bin.data[f.channel]


def test_grid_nodes_hold_the_per_bin_fits(small_fit):
    fit, _ = small_fit
    assert fit.grid_from_bins["lateral"].all()
    fz, gamma = (np.array([getattr(f.bin, k) for f in fit.lateral])[:, None] for k in ("fz", "gamma"))
    g = _grid_forces(fit.grid, fz, 0.0, ALPHA[None, :], gamma, fit.lateral[0].bin.pressure)
    for i, f in enumerate(fit.lateral):
        np.testing.assert_allclose(np.asarray(g.fy0[i]), f.predict(ALPHA), rtol=1e-9, atol=1e-6)


def test_full_fit_round_trips_through_tir_and_grid_files(small_fit, tmp_path):
    fit, _ = small_fit
    path = tyre.save_tir(fit.model, tmp_path / "fitted.tir")
    back = tyre.load_tir(path)
    for key, value in fit.model.params.items():
        assert float(back[key]) == float(value), key
    a, b = evaluate(fit.model, 500.0, KAPPA, 0.1, 0.02), evaluate(back, 500.0, KAPPA, 0.1, 0.02)
    np.testing.assert_array_equal(a["fy"], b["fy"])
    np.testing.assert_array_equal(a["fx"], b["fx"])
    grid = tyre.load_grid(tyre.save_grid(fit.grid, tmp_path / "grid.npz"))
    np.testing.assert_array_equal(np.asarray(grid.values["muy"]), np.asarray(fit.grid.values["muy"]))
    assert [s.name for s in fit.mf.stages] == ["Fy0", "Mz0", "Fx0", "combined"]
    # The file's tested load is the largest load the rig applied, not a margin above it.
    applied = max(float(np.max(b.data["fz"])) for s in fit.segmentations for b in s.bins)
    assert tyre.tested_range(back, "FZ", "VERTICAL_FORCE_RANGE")[1] == pytest.approx(applied, rel=1e-5)


def test_combined_fit_reproduces_combined_slip(truth, small_fit):
    fit, _ = small_fit
    kappa = np.linspace(-0.3, 0.3, SWEEP)
    ref = evaluate(truth, [300.0, 900.0], kappa, math.radians(4), 0.0)
    got = evaluate(fit.model, [300.0, 900.0], kappa, math.radians(4), 0.0)
    for key in ("fx", "fy"):
        peak = np.abs(ref[key]).max(axis=1, keepdims=True)
        assert (np.abs(got[key] - ref[key]) < 0.03 * peak).all(), key


def test_friction_parameters_from_slip_ratio_data(truth, small_fit):
    fit, _ = small_fit
    mu = fit.friction()
    rating = mu["load_rating_N"]
    ref = evaluate(truth, [rating, rating + 100.0], 0.0, 0.0, 0.0)
    mux, muy = ref["mux"][:, 0], ref["muy"][:, 0]
    assert mu["mu_x"] == pytest.approx(mux[0], rel=0.01)
    assert mu["mu_y"] == pytest.approx(muy[0], rel=0.01)
    assert mu["mu_x_sensitivity"] == pytest.approx((mux[0] - mux[1]) / 100.0, rel=0.2)
    assert mu["mu_y_sensitivity"] == pytest.approx((muy[0] - muy[1]) / 100.0, rel=0.2)


def test_no_cornering_data_is_an_error(truth, tmp_path):
    drive = sweep_run(truth, "drive/brake", (500.0,), seed=4)
    with pytest.raises(ValueError, match="no cornering sweeps found in B8run2.dat"):
        tyre.fit_ttc([write_dat(tmp_path / "B8run2.dat", drive)])


def test_one_run_given_twice_is_named(truth, tmp_path):
    drive = sweep_run(truth, "drive/brake", (500.0,), seed=4)
    (tmp_path / "copy").mkdir()
    runs = [write_dat(tmp_path / "B8run2.dat", drive), write_dat(tmp_path / "copy" / "B8run2.dat", drive)]
    with pytest.warns(UserWarning, match=r"B8run2.dat and B8run2.dat look like one run given twice \(\d+ samples"):
        with pytest.raises(ValueError, match="no cornering sweeps"):  # found after the warning, quickly
            tyre.fit_ttc(runs)


# --- recovery of the generating tyre from the shared synthetic TTC runs -------------------------------------------


@pytest.fixture(scope="module")
def shared_fit(shared):
    folder = shared / "data" / "tyres" / "synthetic_ttc_format"
    generating = tyre.load_tir(shared / "data" / "tyres" / "mfeval_samples" / "FSAE_Defaults.tir")  # test only
    return tyre.fit_ttc([folder / "B0000run1.dat", folder / "B0000run2.mat"]), generating


def _peaks(model, fz, gamma, pressure, speed, lateral):
    if lateral:
        f = evaluate(model, fz, 0.0, ALPHA, gamma, pressure, speed)
        force, stiffness = f["fy0"], f["kya"][:, 0]
    else:
        f = evaluate(model, fz, KAPPA, 0.0, gamma, pressure, speed)
        force, stiffness = f["fx0"], f["kxk"][:, 0]
    return force.max(axis=1), force.min(axis=1), stiffness


@pytest.mark.parametrize("lateral", [True, False], ids=["Fy", "Fx"])
def test_recovers_generating_tyre_at_every_tested_load(shared_fit, lateral):
    fit, generating = shared_fit
    fits = fit.lateral if lateral else fit.longitudinal
    fz = [f.bin.fz for f in fits]
    gamma = [f.bin.gamma for f in fits]
    p, v = fits[0].bin.pressure, fits[0].bin.speed
    assert min(fz) < 230 and max(fz) > 1100 and len(fits) == (15 if lateral else 3)
    want = _peaks(generating, fz, gamma, p, v, lateral)
    got = _peaks(fit.model, fz, gamma, p, v, lateral)
    for name, w, g in zip(("positive peak", "negative peak", "slip stiffness"), want, got):
        tol = 0.03 if name == "slip stiffness" else 0.01
        np.testing.assert_allclose(g, w, rtol=tol, err_msg=f"{'Fy' if lateral else 'Fx'} {name} at Fz {fz}")


def test_a_bin_fit_left_at_a_bound_is_named(shared_fit):
    # At the lightest load the negative-slip curvature runs into its bound E <= 1 (the QA found it at 222 N, IA 0).
    from jaxlap._tyre_fit_report import format_fit_report

    fit, _ = shared_fit
    bounded = [f for f in fit.lateral if f.at_bounds]
    assert any(f.bin.fz < 230 and "ey_neg" in f.at_bounds for f in bounded)
    assert all(f.values[n] == pytest.approx(1.0) for f in bounded for n in f.at_bounds if n.startswith("ey"))
    text = format_fit_report(fit)
    assert "at bound: ey_neg" in text and "the bin's data do not fix them" in text


def test_shared_fit_statistics_and_grid(shared_fit):
    fit, generating = shared_fit
    stages = {s.name: s for s in fit.mf.stages}
    assert stages["Fy0"].rms["fy0"] < 13.0 and stages["Fy0"].r2["fy0"] > 0.9999  # noise about 11 N (8 N + SA noise)
    assert stages["Fx0"].rms["fx0"] < 12.0 and stages["Mz0"].r2["mz"] > 0.999
    assert len(stages["Fy0"].per_bin) == 15
    assert fit.grid.gamma.shape == (3,) and fit.grid.fz.shape == (5,) and fit.grid.pressure.shape == (1,)
    assert fit.grid_from_bins["lateral"].all() and fit.grid_from_bins["longitudinal"].sum() == 3
    # The grid's per-bin nodes: cornering stiffness within 3 %, peak within 2.5 % (one sweep per node, the
    # peak lies beyond the ±12 deg tested, so a single bin pins μ less well than the pooled MF 6.1 fit).
    g = _grid_forces(fit.grid, fit.grid.fz[:, None], 0.0, ALPHA[None, :], 0.0, fit.grid.pressure[0])
    ref = evaluate(generating, fit.grid.fz, 0.0, ALPHA, 0.0, float(fit.grid.pressure[0]))
    np.testing.assert_allclose(np.asarray(g.kya)[:, 0], ref["kya"][:, 0], rtol=0.03)
    np.testing.assert_allclose(np.asarray(g.fy0).max(axis=1), ref["fy0"].max(axis=1), rtol=0.025)
    assert jax.tree.leaves(fit.grid)  # a valid pytree for the four-wheel model


def test_pressure_dependence_is_fitted(tmp_path):
    """MFeval's MF 6.1 sample (a car tyre with pressure terms): 3 loads x 2 pressures, cornering only."""
    truth = tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")
    loads, pressures = (3000.0, 6000.0, 9000.0), (220e3, 300e3)
    corner = sweep_run(truth, "cornering", loads, pressures=pressures, noise=20.0, seed=7)
    fit = tyre.fit_ttc([write_dat(tmp_path / "B7run1.dat", corner)])
    assert fit.grid.pressure.shape == (2,) and fit.grid.fz.shape == (3,) and not fit.longitudinal
    assert fit.friction()["mu_x"] is None
    assert {"PPY1", "PPY2", "PPY3"} <= set(fit.mf.stages[0].coefficients)
    for p in pressures:
        ref, got = evaluate(truth, loads, 0.0, ALPHA, 0.0, p), evaluate(fit.model, loads, 0.0, ALPHA, 0.0, p)
        np.testing.assert_allclose(got["fy0"].max(axis=1), ref["fy0"].max(axis=1), rtol=0.01)
        np.testing.assert_allclose(got["kya"][:, 0], ref["kya"][:, 0], rtol=0.02)
        # No drive/brake data: the Fx peak follows the Fy peak (mu_x = mu_y), what a lap with this tyre reads.
        np.testing.assert_allclose(got["mux"], got["muy"], rtol=1e-12)


def test_one_load_keeps_the_load_dependence_neutral(truth, tmp_path):
    """One tested load cannot separate PKY1 from PKY2: PKY2 stays neutral, so the cornering stiffness keeps its
    sign (negative, ISO-W) at the loads of a car instead of turning over just above the tested load."""
    corner = sweep_run(truth, "cornering", (250.0,), gammas=(0.0, 0.035), seed=11)
    fit = tyre.fit_ttc([write_dat(tmp_path / "B9run1.dat", corner)])
    assert float(fit.model["PKY2"]) == 2.0 and "PKY2" not in fit.mf.stages[0].coefficients
    stiffness = evaluate(fit.model, [250.0, 800.0, 1500.0], 0.0, ALPHA, 0.0)["kya"][:, 0]
    assert (stiffness < 0).all()
    np.testing.assert_allclose(stiffness[0], evaluate(truth, 250.0, 0.0, ALPHA, 0.0)["kya"][0, 0], rtol=0.03)


def test_lateral_force_of_the_wrong_sign_is_named(truth, tmp_path):
    """FY already in ISO-W signs in a TTC file (read as SAE, so flipped twice) fits a positive cornering stiffness."""
    corner = sweep_run(truth, "cornering", (400.0, 800.0), seed=12)
    corner["FY"] = -corner["FY"]
    with pytest.warns(UserWarning, match="the fitted tyre: the cornering stiffness at FNOMIN is not negative"):
        tyre.fit_ttc([write_dat(tmp_path / "B9run2.dat", corner)])
