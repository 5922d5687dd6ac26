"""Coefficient grids over (γ, Fz, p): node reproduction, smoothness, gradients, save/load, grip scaling."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import tyre
from jaxlap import examples

GAMMA = np.deg2rad([-4.0, 0.0, 2.0, 5.0])
FZ = np.array([2000.0, 4000.0, 6752.0, 10000.0])
P = np.array([2.0e5, 2.6e5, 3.5e5])


@pytest.fixture(scope="module")
def mf61():
    return tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")


@pytest.fixture(scope="module")
def grid(mf61):
    return tyre.grid_from_model(mf61, GAMMA, FZ, P)


def test_grid_reproduces_model_at_nodes(mf61, grid):
    g, f, p = np.meshgrid(GAMMA, FZ, P, indexing="ij")
    for alpha in (-0.2, -0.03, 0.0, 0.05, 0.25):
        mf = tyre.forces(mf61, f, 0.0, alpha, g, p)
        gf = tyre.grid_forces(grid, f, 0.0, alpha, g, p)
        np.testing.assert_allclose(gf.fy0, mf.fy0, rtol=1e-12, atol=1e-8)
        np.testing.assert_allclose(gf.muy, mf.muy, rtol=1e-13)
        np.testing.assert_allclose(gf.kya, mf.kya, rtol=1e-13)
    for kappa in (-0.2, -0.01, 0.0, 0.02, 0.3):
        mf = tyre.forces(mf61, f, kappa, 0.0, g, p)
        gf = tyre.grid_forces(grid, f, kappa, 0.0, g, p)
        np.testing.assert_allclose(gf.fx0, mf.fx0, rtol=1e-12, atol=1e-8)
        np.testing.assert_allclose(gf.mux, mf.mux, rtol=1e-13)


def test_grid_close_between_nodes(mf61, grid):
    gamma = np.deg2rad(np.linspace(-4.0, 5.0, 7))[:, None]
    fz = np.linspace(2500.0, 9000.0, 9)[None, :]
    mf = tyre.forces(mf61, fz, 0.0, 0.08, gamma, 2.9e5)
    gf = tyre.grid_forces(grid, fz, 0.0, 0.08, gamma, 2.9e5)
    assert np.abs(np.asarray(gf.fy0 - mf.fy0)).max() < 0.02 * np.abs(np.asarray(mf.fy0)).max()
    np.testing.assert_allclose(gf.muy, mf.muy, rtol=0.01)


def test_grid_is_c1_and_differentiable(grid):
    def fy(fz):
        return tyre.grid_forces(grid, fz, 0.0, 0.05, 0.01, 2.6e5).fy0

    dfy = jax.grad(fy)
    for node in FZ[1:-1]:  # slope continuous across interior nodes
        np.testing.assert_allclose(dfy(node - 1e-7), dfy(node + 1e-7), rtol=1e-5)
    x = 5000.0
    np.testing.assert_allclose(dfy(x), (fy(x + 1e-3) - fy(x - 1e-3)) / 2e-3, rtol=1e-6)
    grads = jax.grad(lambda g, p: tyre.grid_forces(g, 3000.0, 0.0, 0.0, 0.0, p).fy0, argnums=(0, 1))(grid, 2.6e5)
    assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(grads))
    # clamped outside the axes: constant values, zero slope
    assert float(jax.grad(lambda f: tyre.grid_forces(grid, f, 0.0, 0.0, 0.0, 2.6e5).muy)(20000.0)) == 0.0


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_save_load_round_trip(grid, tmp_path, suffix):
    loaded = tyre.load_grid(tyre.save_grid(grid, tmp_path / f"grid{suffix}"))
    for name in ("gamma", "fz", "pressure"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(grid, name))
    assert set(loaded.values) == set(grid.values)
    for key, value in grid.values.items():
        np.testing.assert_array_equal(loaded.values[key], value)
    with pytest.raises(ValueError, match="npz or .json"):
        tyre.save_grid(grid, tmp_path / "grid.csv")
    # A loaded grid is labelled by its file (reports name it); the label does not reach compiled functions.
    assert grid.label == "coefficient grid" and loaded.label == f"coefficient grid grid{suffix}"
    assert tyre.without_labels(loaded).name == ""


@pytest.mark.parametrize(
    "name, content, match",
    [
        ("g.npz", b"PK\x03\x04truncated", r"g\.npz: not a readable coefficient grid file \(BadZipFile"),
        ("g.json", b'{"gamma": [0.0', r"g\.json: not a readable coefficient grid file \(JSONDecodeError"),
        ("g.json", b'{"fz": [1000.0]}', r"g\.json: not a coefficient grid file \(no gamma, pressure axis\)"),
        ("g.json", b'{"gamma": [0], "fz": [2, 1], "pressure": [1]}', r"g\.json: the fz axis must be a strictly"),
        ("g.json", b'{"gamma": [0], "fz": [1], "pressure": [1e5], "muy": [[[1]]]}', r"g\.json: CoefficientGrid needs"),
    ],
)
def test_unreadable_grid_files_name_the_file(tmp_path, name, content, match):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError, match=match):
        tyre.load_grid(path)


def test_grid_from_table_of_fits(grid):
    g, f, p = np.meshgrid(np.asarray(grid.gamma), np.asarray(grid.fz), np.asarray(grid.pressure), indexing="ij")
    order = np.random.default_rng(0).permutation(g.size)
    cols = {k: np.asarray(v).ravel()[order] for k, v in grid.values.items() if k in tyre._grid.LATERAL}
    table = tyre.grid_from_table(g.ravel()[order], f.ravel()[order], p.ravel()[order], **cols)
    assert not table.has_longitudinal
    out = tyre.grid_forces(table, 4000.0, 0.0, 0.1, 0.0, 2.6e5)
    assert out.fx0 is None
    np.testing.assert_allclose(out.fy0, tyre.grid_forces(grid, 4000.0, 0.0, 0.1, 0.0, 2.6e5).fy0, rtol=1e-14)
    with pytest.raises(ValueError, match="complete"):
        tyre.grid_from_table(g.ravel()[1:], f.ravel()[1:], p.ravel()[1:], **{k: v[1:] for k, v in cols.items()})
    with pytest.raises(ValueError, match="lateral"):
        tyre.CoefficientGrid(gamma=grid.gamma, fz=grid.fz, pressure=grid.pressure, values={})


def test_grip_scaling_on_grid_matches_scaled_model(mf61, grid):
    scaled = tyre.scale_grip(grid, 0.75)
    from_model = tyre.grid_from_model(tyre.scale_grip(mf61, 0.75), GAMMA, FZ, P)
    for key in grid.values.keys() - {"shy"}:  # SHy holds SVyγ/Kyα, which the grid cannot separate
        np.testing.assert_allclose(scaled.values[key], from_model.values[key], rtol=1e-12, atol=1e-12, err_msg=key)
    a, b = (
        tyre.grid_forces(grid, 3000.0, 0.0, 0.0, 0.0, 2.6e5),
        tyre.grid_forces(scaled, 3000.0, 0.0, 0.0, 0.0, 2.6e5),
    )
    np.testing.assert_allclose(b.muy, 0.75 * a.muy, rtol=1e-14)
    np.testing.assert_allclose(b.kya, a.kya, rtol=1e-14)


def test_mirrored_grid(mf61):
    left = tyre.mirror(mf61)
    grid = tyre.grid_from_model(left, GAMMA, FZ, P)
    g, f, p = np.meshgrid(GAMMA, FZ, P, indexing="ij")
    np.testing.assert_allclose(
        tyre.grid_forces(grid, f, 0.0, 0.07, g, p).fy0,
        tyre.forces(left, f, 0.0, 0.07, g, p).fy0,
        rtol=1e-12,
        atol=1e-8,
    )


def test_single_pressure_node_and_vmap(mf61):
    grid = tyre.grid_from_model(mf61, GAMMA, FZ)
    assert grid.pressure.shape == (1,)
    fy = jax.vmap(lambda a: tyre.grid_forces(grid, 4000.0, 0.0, a, 0.0, 1e5).fy0)(jnp.linspace(-0.1, 0.1, 5))
    np.testing.assert_allclose(fy, tyre.forces(mf61, 4000.0, 0.0, jnp.linspace(-0.1, 0.1, 5), 0.0).fy0, rtol=1e-12)


def test_unsorted_axes_and_percent_grip_factors_are_refused(mf61):
    # Unsorted loads interpolated in the wrong order gave half the force without a message.
    with pytest.raises(
        ValueError, match=r"CoefficientGrid axis fz must be strictly increasing, got \[4000\.0, 2000\.0\]"
    ):
        tyre.grid_from_model(mf61, GAMMA, [4000.0, 2000.0], P)
    # Units: pressures in kPa gave Fy of the wrong sign, cambers in degrees, a load of 0 N.
    with pytest.raises(ValueError, match=r"CoefficientGrid axis pressure: 200 Pa is not a tyre pressure"):
        tyre.grid_from_model(mf61, GAMMA, FZ, [200.0, 260.0])
    with pytest.raises(ValueError, match=r"CoefficientGrid axis gamma -3 rad \(-171\.9 deg\) is beyond 20 deg"):
        tyre.grid_from_model(mf61, [-3.0, 0.0, 3.0], FZ, P)
    with pytest.raises(ValueError, match=r"CoefficientGrid axis fz must hold loads > 0 N, got \[0\.0, 2000\.0\]"):
        tyre.grid_from_model(mf61, GAMMA, [0.0, 2000.0], P)
    for factor in (-1.0, 0.0, 75.0):
        with pytest.raises(
            ValueError, match=r"scale_grip: factor must be a multiplier of the friction within \(0, 5\]"
        ):
            tyre.scale_grip(mf61, factor)
