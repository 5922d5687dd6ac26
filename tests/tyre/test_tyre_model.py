"""Magic Formula evaluation: gradients, transforms, properties, grip, conventions, mirroring."""

import dataclasses
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tyre
from jaxlap import examples


@pytest.fixture(scope="module")
def mf61():
    return tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")


@pytest.fixture(scope="module")
def fsae():
    return tyre.load_tir(examples.tyres / "FSAE_Defaults.tir")


@pytest.fixture(scope="module")
def mf52():
    return tyre.load_tir(examples.tyres / "MagicFormula52_Parameters.tir")


@eqx.filter_jit  # compiled once per model: run eagerly, each operation of the jacobians would compile on its own
def _outputs(model, x):
    fz, kappa, alpha, gamma, p = x
    out = tyre.forces(model, fz, kappa, alpha, gamma, p)
    return jnp.stack([out.fx, out.fy, out.mz, out.mx, out.my, out.re, out.mux, out.muy])


_jacobians = eqx.filter_jit(lambda model, x: (jax.jacfwd(_outputs, 1)(model, x), jax.jacrev(_outputs, 1)(model, x)))


@pytest.mark.parametrize("name", ["mf61", "mf52"])
@pytest.mark.parametrize(
    "point",
    [
        (4000.0, 0.0, 0.0, 0.0),
        (4000.0, 0.0, 0.05, 0.0),
        (4000.0, 0.05, 0.0, 0.0),
        (1e-3, 0.0, 0.0, 0.0),
        (0.0, 0.02, 0.03, 0.01),
        (10.0, 0.1, -0.1, -0.05),
    ],
)
def test_input_gradients_finite_and_match_fd(request, name, point):
    model = request.getfixturevalue(name)
    x = jnp.array([*point, 2.3e5])
    jac, jac_rev = _jacobians(model, x)
    assert np.isfinite(np.asarray(jac)).all()
    np.testing.assert_allclose(jac_rev, jac, rtol=1e-9, atol=1e-9)
    if point[0] >= 1.0:  # central differences away from the kinks at α = κ = 0 and the Fz ≥ 0 clamp
        for i, step in enumerate([1e-2, 1e-7, 1e-7, 1e-7, 1.0]):
            if point[min(i, 3)] == 0.0 and i in (1, 2, 3):
                continue
            e = jnp.zeros(5).at[i].set(step)
            fd = (_outputs(model, x + e) - _outputs(model, x - e)) / (2 * step)
            np.testing.assert_allclose(jac[:, i], fd, rtol=1e-5, atol=1e-5 * (1 + np.abs(fd).max()))


def test_coefficient_gradients(mf61):
    def fy(params):
        m = tyre.replace(mf61, **params)
        return tyre.forces(m, 4000.0, 0.0, 0.05, 0.0).fy

    params = {"PDY1": mf61["PDY1"], "PKY1": mf61["PKY1"], "LMUY": mf61["LMUY"]}
    grads = jax.grad(fy)(params)
    for key, g in grads.items():
        h = 1e-6 * max(1.0, abs(float(params[key])))
        fd = (fy({**params, key: params[key] + h}) - fy({**params, key: params[key] - h})) / (2 * h)
        np.testing.assert_allclose(g, fd, rtol=1e-6, err_msg=key)
    full = jax.grad(lambda m: tyre.forces(m, 4000.0, 0.02, 0.0, 0.0).fx)(mf61)
    assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(full))


def test_vmap_jit_and_broadcast(mf61):
    alpha = jnp.linspace(-0.2, 0.2, 7)
    fz = jnp.array([2000.0, 4000.0, 6000.0])
    grid = tyre.forces(mf61, fz[:, None], 0.0, alpha[None, :], 0.0)
    assert grid.fy.shape == (3, 7) and grid.muy.shape == (3, 7)
    jitted = jax.jit(lambda m, a: tyre.forces(m, 4000.0, 0.0, a, 0.0).fy)
    mapped = jax.vmap(lambda a: tyre.forces(mf61, 4000.0, 0.0, a, 0.0).fy)(alpha)
    np.testing.assert_allclose(jitted(mf61, alpha), grid.fy[1], rtol=1e-13)
    np.testing.assert_allclose(mapped, grid.fy[1], rtol=1e-13)
    over_models = jax.vmap(lambda s: tyre.forces(tyre.scale_grip(mf61, s), 4000.0, 0.0, 0.2, 0.0).fy)(
        jnp.array([0.7, 1.0])
    )
    assert over_models.shape == (2,)


def test_cornering_and_slip_stiffness_equal_slope(fsae):
    fz = 900.0
    slope_y = jax.grad(lambda a: tyre.forces(fsae, fz, 0.0, a, 0.0).fy)(0.0)
    slope_x = jax.grad(lambda k: tyre.forces(fsae, fz, k, 0.0, 0.0).fx)(1e-12)
    out = tyre.forces(fsae, fz, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(slope_y, out.kya, rtol=1e-6)
    np.testing.assert_allclose(slope_x, out.kxk, rtol=1e-6)


def test_fsae_defaults_have_no_shifts(fsae):
    for key in (
        "PHX1",
        "PHX2",
        "PVX1",
        "PVX2",
        "PHY1",
        "PHY2",
        "PVY1",
        "PVY2",
        "PEY3",
        "RHX1",
        "RHY1",
        "RHY2",
        "RVY1",
        "RVY2",
        "RVY3",
    ):
        assert float(fsae[key]) == 0.0, key


@settings(max_examples=25, deadline=None)
@given(fz=st.floats(100.0, 3000.0), slip=st.floats(0.0, 0.3), other=st.floats(-0.2, 0.2))
def test_antisymmetry_of_symmetric_tyre(fsae, fz, slip, other):
    pos = tyre.forces(fsae, fz, 0.0, slip, 0.0)
    neg = tyre.forces(fsae, fz, 0.0, -slip, 0.0)
    np.testing.assert_allclose(neg.fy, -pos.fy, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(
        tyre.forces(fsae, fz, -slip, 0.0, 0.0).fx,
        -tyre.forces(fsae, fz, slip, 0.0, 0.0).fx,
        rtol=1e-12,
        atol=1e-9,
    )
    # Combined slip: Fy is odd in α at fixed κ, Fx odd in κ at fixed α.
    np.testing.assert_allclose(
        tyre.forces(fsae, fz, other, -slip, 0.0).fy,
        -tyre.forces(fsae, fz, other, slip, 0.0).fy,
        rtol=1e-10,
        atol=1e-8,
    )


@settings(max_examples=25, deadline=None)
@given(fz=st.floats(100.0, 3000.0), alpha=st.floats(-0.5, 0.5), kappa=st.floats(-0.5, 0.5))
def test_peak_bound_and_weighting(fsae, fz, alpha, kappa):
    out = tyre.forces(fsae, fz, kappa, alpha, 0.0)
    assert abs(float(out.fy0)) <= float(out.muy) * fz * (1 + 1e-12)
    assert abs(float(out.fx0)) <= float(out.mux) * fz * (1 + 1e-12)
    assert abs(float(out.fy)) <= abs(float(out.fy0)) * (1 + 1e-12)  # 0 < Gyκ ≤ 1 with no shifts
    assert abs(float(out.fx)) <= abs(float(out.fx0)) * (1 + 1e-12)


def test_pure_slip_limits(fsae):
    pure = tyre.forces(fsae, 800.0, 0.0, 0.1, 0.0)
    np.testing.assert_allclose(pure.fy, pure.fy0, rtol=1e-14)
    pure = tyre.forces(fsae, 800.0, 0.1, 0.0, 0.0)
    np.testing.assert_allclose(pure.fx, pure.fx0, rtol=1e-14)


@pytest.mark.parametrize("factor", [0.75, 0.5])
def test_grip_factor_scales_mu_not_stiffness(mf61, fsae, factor):
    for model in (mf61, fsae):
        scaled = tyre.scale_grip(model, factor)
        for args in [(3000.0, 0.0, 0.0, 0.02), (6000.0, 0.0, 0.0, -0.03)]:
            a, b = tyre.forces(model, *args), tyre.forces(scaled, *args)
            np.testing.assert_allclose(b.muy, factor * a.muy, rtol=1e-13)
            np.testing.assert_allclose(b.mux, factor * a.mux, rtol=1e-13)
            np.testing.assert_allclose(b.kya, a.kya, rtol=1e-13)
            np.testing.assert_allclose(b.kxk, a.kxk, rtol=1e-13)
    # Symmetric tyre: the analytic peak Dy = μy·Fz scales by the factor, the slope at α = 0 does not.
    alpha = jnp.linspace(0.0, 0.5, 2001)
    a, b = (
        tyre.forces(fsae, 1000.0, 0.0, alpha, 0.0),
        tyre.forces(tyre.scale_grip(fsae, factor), 1000.0, 0.0, alpha, 0.0),
    )
    np.testing.assert_allclose(jnp.abs(b.fy).max(), factor * jnp.abs(a.fy).max(), rtol=1e-6)
    slope = [
        jax.grad(lambda x, m=m: tyre.forces(m, 1000.0, 0.0, x, 0.0).fy)(0.0)
        for m in (fsae, tyre.scale_grip(fsae, factor))
    ]
    np.testing.assert_allclose(slope[1], slope[0], rtol=1e-8)  # equal up to the ε of By = Kyα/(Cy·Dy + ε)
    assert float(fsae["LMUY"]) == 1.0  # load_tir itself applies no grip factor


def test_replace_rejects_unknown(mf61):
    with pytest.raises(KeyError, match="NOPE"):
        tyre.replace(mf61, NOPE=1.0)


def test_conventions_switches_change_numbers(mf61):
    base = tyre.forces(mf61, 4000.0, 0.0, 0.2, 0.05)
    star = tyre.forces(mf61, 4000.0, 0.0, 0.2, 0.05, alpha_star=True)
    book = tyre.forces(tyre.replace(mf61, LMUY=0.8), 4000.0, 0.0, 0.2, 0.05, a_mu=10.0)
    teasit = tyre.forces(mf61, 4000.0, 0.0, 0.0, 0.0, ey_sign="alpha")
    assert float(base.fy) != float(star.fy)
    assert float(book.fy) != float(tyre.forces(tyre.replace(mf61, LMUY=0.8), 4000.0, 0.0, 0.2, 0.05).fy)
    assert np.isfinite(float(teasit.fy))
    with pytest.raises(ValueError, match="ey_sign"):
        tyre.forces(mf61, 4000.0, 0.0, 0.0, 0.0, ey_sign="x")


def test_sae_iso_round_trip():
    sae = {
        "fz": -1500.0,
        "alpha": 0.1,
        "gamma": 0.02,
        "kappa": 0.05,
        "fx": 300.0,
        "fy": -2000.0,
        "mx": 5.0,
        "my": 1.0,
        "mz": 30.0,
    }
    iso = tyre.sae_to_iso(**sae)
    assert float(iso["fz"]) == 1500.0 and float(iso["alpha"]) == -0.1 and float(iso["fy"]) == 2000.0
    assert float(iso["mz"]) == -30.0 and float(iso["my"]) == -1.0
    for key in ("gamma", "kappa", "fx", "mx"):
        assert float(iso[key]) == sae[key]
    back = tyre.iso_to_sae(**iso)
    for key, value in sae.items():
        assert float(back[key]) == value, key
    with pytest.raises(ValueError, match="unknown channel"):
        tyre.sae_to_iso(speed=1.0)


def test_iso_model_reproduces_sae_data_convention(fsae):
    """A positive SAE slip angle gives a negative SAE FY (Calspan), as the ISO model says after conversion."""
    iso = tyre.sae_to_iso(alpha=np.deg2rad(4.0), fz=-1000.0)
    fy_iso = tyre.forces(fsae, iso["fz"], 0.0, iso["alpha"], 0.0).fy
    assert float(tyre.iso_to_sae(fy=fy_iso)["fy"]) < 0


def test_mirror(mf61):
    mirrored = tyre.mirror(mf61)
    assert mirrored.tyreside == "LEFT" and mf61.tyreside == "RIGHT"
    args = (5000.0, 0.05, 0.1, 0.03)
    a, b = tyre.forces(mf61, *args), tyre.forces(mirrored, args[0], args[1], -args[2], -args[3])
    np.testing.assert_allclose(b.fy, -a.fy, rtol=1e-14)
    np.testing.assert_allclose(b.mz, -a.mz, rtol=1e-14)
    np.testing.assert_allclose(b.mx, -a.mx, rtol=1e-14)
    np.testing.assert_allclose([b.fx, b.my, b.re], [a.fx, a.my, a.re], rtol=1e-14)
    assert tyre.mirror(mirrored) == mf61
    ch = tyre.mirror_channels(alpha=0.1, gamma=0.02, fy=100.0, mz=3.0, fx=5.0)
    assert [float(ch[k]) for k in ("alpha", "gamma", "fy", "mz", "fx")] == [-0.1, -0.02, -100.0, -3.0, 5.0]


def test_a_cars_right_hand_tyre_follows_tyreside(mf61):
    # TYRESIDE names the side the data was measured on: a car mirrors a left tyre for its right wheels.
    left, unlabelled = (dataclasses.replace(mf61, tyreside=side) for side in ("LEFT", "UNKNOWN"))
    assert tyre.right_hand(mf61) is mf61 and tyre.right_hand(unlabelled) is unlabelled
    assert tyre.right_hand(left) == tyre.mirror(left) and tyre.right_hand(left).tyreside == "RIGHT"
    # `mirror` changes data and label together: a labelled tyre and its image are the same right-hand tyre.
    assert tyre.right_hand(tyre.mirror(mf61)) == mf61 and tyre.right_hand(tyre.mirror(left)) == tyre.mirror(left)
    assert tyre.right_hand(tyre.mirror(unlabelled)).mirrored
    # What a .tir holds: the unmirrored tyre, labelled with the side that gives the same right-hand tyre.
    assert tyre.as_measured(tyre.mirror(mf61)) == mf61 and tyre.as_measured(left) == left
    assert tyre.as_measured(tyre.mirror(unlabelled)) == left
    # Without its labels a tyre keeps its side as the mirror flag.
    stripped = tyre.without_labels(left)
    assert stripped.mirrored and stripped.tyreside == "UNKNOWN" and stripped.name == ""
    assert not tyre.without_labels(mf61).mirrored and tyre.without_labels(stripped) == stripped


def test_pressure_default_and_mf52_ignores_pressure(mf61, mf52):
    np.testing.assert_allclose(
        tyre.forces(mf61, 4000.0, 0.0, 0.1, 0.0).fy,
        tyre.forces(mf61, 4000.0, 0.0, 0.1, 0.0, mf61["INFLPRES"]).fy,
        rtol=1e-15,
    )
    assert float(tyre.forces(mf61, 4000.0, 0.0, 0.1, 0.0, 2e5).fy) != float(tyre.forces(mf61, 4000.0, 0.0, 0.1, 0.0).fy)
    np.testing.assert_allclose(
        tyre.forces(mf52, 4000.0, 0.0, 0.1, 0.0, 1e5).fy,
        tyre.forces(mf52, 4000.0, 0.0, 0.1, 0.0, 3e5).fy,
        rtol=1e-15,
    )


def test_float32_inputs_stay_finite():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = tyre.load_tir(examples.tyres / "FSAE_Defaults.tir")
    model32 = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), model)
    args = (800.0, 0.05, 0.05, -0.02)
    out = tyre.forces(model32, *(jnp.float32(a) for a in args))
    ref = tyre.forces(model, *args)
    for name in ("fx", "fy", "mz", "mx", "my", "re"):
        got = getattr(out, name)
        assert got.dtype == jnp.float32, name
        np.testing.assert_allclose(got, getattr(ref, name), rtol=1e-5, atol=1e-5, err_msg=name)


def test_speed_decay_of_friction(mf61):
    """LMUV (4.E7): μ falls with the slip speed; 0 (the file's value) changes nothing; gradients stay finite."""
    base = tyre.forces(mf61, 4000.0, 0.1, 0.1, 0.0)
    decaying = tyre.replace(mf61, LMUV=0.5)
    np.testing.assert_array_equal(tyre.forces(tyre.replace(mf61, LMUV=0.0), 4000.0, 0.1, 0.1, 0.0).fy, base.fy)
    slow, fast = (tyre.forces(decaying, 4000.0, 0.1, 0.1, 0.0, vx=v) for v in (1.0, 30.0))
    assert float(fast.muy) < float(slow.muy) < float(base.muy)
    vs = np.hypot(0.1 * 30.0, np.tan(0.1) * 30.0)
    np.testing.assert_allclose(fast.muy, base.muy / (1 + 0.5 * vs / float(mf61["LONGVL"])), rtol=1e-12)
    grad = jax.grad(lambda k: tyre.forces(decaying, 4000.0, k, 0.0, 0.0).fx)(0.0)
    assert np.isfinite(float(grad))


def test_moments_fade_below_fzmin(mf52):
    """Below FZMIN (100 N in the MF 5.2 sample) Mx and My fade continuously to zero at zero load."""
    fzmin = float(mf52["FZMIN"])
    at = tyre.forces(mf52, fzmin, 0.0, 0.05, 0.03)
    just_below = tyre.forces(mf52, fzmin * (1 - 1e-9), 0.0, 0.05, 0.03)
    np.testing.assert_allclose([just_below.mx, just_below.my], [at.mx, at.my], rtol=1e-6)
    zero = tyre.forces(mf52, 0.0, 0.0, 0.05, 0.03)
    assert float(zero.mx) == 0.0 and float(zero.my) == 0.0


def test_epsilon_is_an_option(mf61):
    """ε only matters near zero denominators: 1e-4 (MFeval's documentation) moves Fy at 4 kN by far under 1 N."""
    a = tyre.forces(mf61, 4000.0, 0.02, 0.05, 0.01)
    b = tyre.forces(mf61, 4000.0, 0.02, 0.05, 0.01, eps=1e-4)
    assert float(a.fy) != float(b.fy)
    np.testing.assert_allclose(b.fy, a.fy, atol=1e-2)


@pytest.mark.parametrize("name", ["mf61", "mf52", "fsae"])
def test_lateral_force_equals_free_rolling_forces(request, name):
    """`tyre.lateral_force` is `forces(...).fy` at κ = 0, with its gradients, mirrored, with friction decay and
    the book's α*, γ* (over loads from 0 to 2 Fz0, slip angles of both signs and cambers of both signs)."""
    base = request.getfixturevalue(name)
    fz = jnp.linspace(0.0, 2 * float(base["FNOMIN"]), 5)[:, None, None]
    alpha = jnp.deg2rad(jnp.array([-12.0, -3.0, 0.0, 2.0, 9.0]))[None, :, None]
    gamma = jnp.deg2rad(jnp.array([-3.0, 0.0, 4.0]))
    for model, kw in [(base, {}), (tyre.mirror(base), {}), (tyre.replace(base, LMUV=0.5), {"vx": 12.0}),
                      (base, {"alpha_star": True, "ey_sign": "alpha"})]:  # fmt: skip
        want = tyre.forces(model, fz, 0.0, alpha, gamma, **kw).fy
        np.testing.assert_allclose(tyre.lateral_force(model, fz, alpha, gamma, **kw), want, rtol=1e-14, atol=1e-9)
    point = (900.0, 0.07, 0.02)
    grad = jax.grad(lambda m, a: tyre.lateral_force(m, point[0], a, point[2]), argnums=(0, 1))(base, point[1])
    want = jax.grad(lambda m, a: tyre.forces(m, point[0], 0.0, a, point[2]).fy, argnums=(0, 1))(base, point[1])
    for got, ref in zip(jax.tree.leaves(grad), jax.tree.leaves(want), strict=True):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
