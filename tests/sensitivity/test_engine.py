"""The sensitivity engine on functions with known answers: derivatives, batched sweeps, bounded minimisation."""

import jax.numpy as jnp
import numpy as np
import pytest

import sensitivity


def quadratic(theta, c):
    """A scalar and a vector output of a scalar `x` and a vector `y` (known derivatives)."""
    x, y = theta["x"], theta["y"]
    return jnp.stack([(x - c) ** 2 + jnp.sum(y**2 * jnp.arange(1.0, 3.0)), jnp.sin(x) * y[0]])


def quadratic_jacobian(x, y, c):
    return {"x": np.array([2 * (x - c), np.cos(x) * y[0]]), "y": np.array([[2 * y[0], 4 * y[1]], [np.sin(x), 0.0]])}


THETA = {"x": jnp.asarray(0.3), "y": jnp.asarray([0.2, -0.5])}


@pytest.mark.parametrize("mode", ["forward", "reverse", "auto"])
def test_value_and_jacobian_are_exact(mode):
    y, jac, used = sensitivity.value_and_jacobian(quadratic, THETA, 2.0, mode=mode)
    assert used == ("forward" if mode == "auto" else mode)
    np.testing.assert_allclose(y, quadratic(THETA, 2.0), rtol=1e-15)
    for name, expected in quadratic_jacobian(0.3, np.array([0.2, -0.5]), 2.0).items():
        np.testing.assert_allclose(jac[name], expected, rtol=1e-13, atol=1e-15)


def test_mode_by_inputs_per_output():
    assert sensitivity.choose_mode(8, 1) == "forward"
    assert sensitivity.choose_mode(9, 1) == "reverse"
    assert sensitivity.choose_mode(30, 4) == "forward"
    with pytest.raises(ValueError, match="mode"):
        sensitivity.value_and_jacobian(quadratic, THETA, 2.0, mode="sideways")


def test_central_differences_elasticities_and_effects():
    fd = sensitivity.central_differences(quadratic, THETA, 2.0)
    for name, expected in quadratic_jacobian(0.3, np.array([0.2, -0.5]), 2.0).items():
        np.testing.assert_allclose(fd[name], expected, rtol=1e-8, atol=1e-9)
    grads = {"x": np.asarray(-3.4), "y": np.array([0.4, -2.0])}
    value = 4.0
    elasticity = sensitivity.elasticities(value, THETA, grads)
    np.testing.assert_allclose(elasticity["y"], np.array([0.2, -0.5]) / value * grads["y"])
    effect = sensitivity.typical_effects(grads, {"x": 0.1, "y": 0.5})
    np.testing.assert_allclose(effect["y"], [0.2, -1.0])


def edge(theta, c):
    """x^2 up to x = c, failing (inf) beyond: a parameter at the edge of its range."""
    return jnp.where(theta["x"] > c, jnp.inf, theta["x"] ** 2)


def test_differences_at_the_edge_of_the_range_are_one_sided():
    theta = {"x": jnp.asarray(0.3)}
    np.testing.assert_allclose(sensitivity.central_differences(edge, theta, 0.3)["x"], 0.6, rtol=1e-5)
    np.testing.assert_allclose(sensitivity.central_differences(edge, theta, 1.0)["x"], 0.6, rtol=1e-9)
    assert np.isnan(sensitivity.central_differences(edge, theta, -1.0)["x"])  # fails on both sides


def test_cases_grid_is_c_order_and_zip_needs_equal_lengths():
    batch, shape = sensitivity.cases({"a": [1.0, 2.0], "b": [10.0, 20.0, 30.0]})
    assert shape == (2, 3)
    np.testing.assert_array_equal(batch["a"], [1, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(batch["b"], [10, 20, 30, 10, 20, 30])
    batch, shape = sensitivity.cases({"a": [1.0, 2.0], "v": [[1.0, 2.0], [3.0, 4.0]]}, grid=False)
    assert shape == (2,) and batch["v"].shape == (2, 2)
    with pytest.raises(ValueError, match="equal lengths"):
        sensitivity.cases({"a": [1.0, 2.0], "b": [1.0]}, grid=False)
    with pytest.raises(ValueError, match="non-empty"):
        sensitivity.cases({"a": []})


def failing(theta, c):
    """Finite except where x < 0 (inf) or x > 10 (NaN)."""
    x = theta["x"]
    return jnp.where(x < 0, jnp.inf, jnp.where(x > 10, jnp.nan, x * c + theta["y"][0]))


@pytest.mark.parametrize("chunk", [3, 1024])
def test_map_batch_equals_a_loop_and_flags_failures(chunk):
    batch = {"x": np.array([1.0, -1.0, 2.0, 11.0, 3.0, 4.0, 5.0]), "y": np.arange(14.0).reshape(7, 2)}
    out = sensitivity.map_batch(failing, batch, 3.0, chunk_size=chunk)
    loop = np.array([float(failing({"x": x, "y": y}, 3.0)) for x, y in zip(batch["x"], batch["y"])])
    np.testing.assert_array_equal(out.ok, np.isfinite(loop))
    np.testing.assert_allclose(out.values[out.ok], loop[out.ok], rtol=1e-15)
    assert out.values.shape == (7,)


def bowl(theta, c):
    """Minimum at (x, y) = (c, 0.3): outside the box in y, so the answer is y on its bound; inf for x > 2.5."""
    value = (theta["x"] - c) ** 2 + 10 * (theta["y"] - 0.3) ** 2 + 0.1 * theta["z"]
    return jnp.where(theta["x"] > 2.5, jnp.inf, value)


BOX = {"x": (-1.0, 3.0), "y": (0.5, 2.0)}


@pytest.mark.parametrize("method", ["adam", "lbfgs"])
def test_minimise_finds_the_bounded_minimum_with_a_tie(method):
    box = sensitivity.check_box({"x": 0.0, "y": 0.0}, BOX)
    ties = (sensitivity.tie("z", "x", "ratio", {"z": 2.0, "x": 1.0}),)  # z = 2 x
    starts = {"x": np.array([0.0, -0.5, 2.4]), "y": np.array([1.0, 1.9, 0.6])}
    found = sensitivity.minimise(bowl, starts, 2.0, box, ties=ties, method=method, steps=300)
    # d/dx [(x - 2)^2 + 0.2 x] = 0 at x = 1.9; y on its lower bound 0.5
    assert float(found.params["x"]) == pytest.approx(1.9, abs=2e-3)
    assert float(found.params["y"]) == pytest.approx(0.5, abs=1e-3)
    assert float(found.params["z"]) == pytest.approx(2 * float(found.params["x"]), rel=1e-12)
    assert found.value == pytest.approx(0.01 + 0.4 + 0.38, abs=1e-5)
    h = found.history
    assert h.value.shape == h.grad_norm.shape == (found.steps + 1, 3)
    for name, (low, high) in BOX.items():
        assert np.all(h.params[name] >= low) and np.all(h.params[name] <= high)
    assert not np.any(np.isnan(h.value)) and not np.any(np.isnan(h.grad_norm))


def flat(theta, c):
    return c + 0.0 * theta["x"]


@pytest.mark.parametrize("method", ["adam", "lbfgs"])
def test_minimise_in_a_flat_region_gives_no_nan(method):
    box = sensitivity.check_box({"x": 0.0}, {"x": (0.0, 1.0)})
    found = sensitivity.minimise(flat, {"x": np.array([0.5, 0.0])}, 7.0, box, method=method, steps=20)
    assert found.value == 7.0 and found.converged.all() and found.steps == 0
    assert np.all(np.isfinite(found.history.params["x"]))
    inset = 0.0 if method == "adam" else sensitivity.INSET  # a reparametrised start moves off the bound
    np.testing.assert_allclose(found.start_params["x"], [0.5, inset], rtol=1e-12)


def cliff(theta, c):
    """A bowl at x = c that fails (inf) beyond x = 0.8, as a lap fails where the car cannot finish."""
    x = theta["x"]
    return jnp.where(x > 0.8, jnp.inf, (x - c) ** 2)


def test_a_start_where_the_objective_fails_stops_unconverged():
    # The first start sits where f fails (its gradient is 0, which is no optimum); the second converges.
    box = sensitivity.check_box({"x": 0.0}, {"x": (0.0, 1.0)})
    found = sensitivity.minimise(cliff, {"x": np.array([0.9, 0.2])}, 0.5, box, steps=200)
    assert found.converged.tolist() == [False, True]
    assert np.isinf(found.start_values[0]) and found.start == 1
    assert float(found.params["x"]) == pytest.approx(0.5, abs=5e-3)
    nowhere = sensitivity.minimise(cliff, {"x": np.array([0.9])}, 0.5, box, steps=200)
    assert np.isinf(nowhere.value) and not nowhere.converged.any()


def test_bad_boxes_and_ties_are_value_errors():
    with pytest.raises(ValueError, match="needs bounds"):
        sensitivity.check_box({"x": 0.0}, {})
    with pytest.raises(ValueError, match="low < high"):
        sensitivity.check_box({"x": 0.0}, {"x": (1.0, 1.0)})
    with pytest.raises(ValueError, match="ratio is undefined"):
        sensitivity.tie("z", "x", "ratio", {"z": 1.0, "x": 0.0})


def test_wrap_replaces_every_compiled_call():
    """A `Wrap` (jaxlap's CLI passes one that loads saved traces) stands in for each compiled function, and its
    uncompiled twin gives the same answers."""
    seen = []

    def wrap(name, fn, compiled, options, compiler_options):
        seen.append((name, options[0]))
        return lambda *args: fn(*args)

    y, jac, _ = sensitivity.value_and_jacobian(quadratic, THETA, 2.0, mode="forward", wrap=wrap)
    y0, jac0, _ = sensitivity.value_and_jacobian(quadratic, THETA, 2.0, mode="forward")
    np.testing.assert_allclose(y, y0, rtol=1e-15)
    np.testing.assert_allclose(jac["y"], jac0["y"], rtol=1e-15)
    batch = {"x": np.linspace(0.0, 1.0, 3), "y": np.zeros((3, 2))}
    swept = sensitivity.map_batch(quadratic, batch, 2.0, wrap=wrap).values
    np.testing.assert_allclose(swept, sensitivity.map_batch(quadratic, batch, 2.0).values, rtol=1e-15)
    box = sensitivity.check_box({"x": 0.0, "y": 0.0}, BOX)
    run = {"ties": (sensitivity.tie("z", "x", "ratio", {"z": 2.0, "x": 1.0}),), "steps": 5}
    starts = {"x": np.array([0.0]), "y": np.array([1.0])}
    found = sensitivity.minimise(bowl, starts, 2.0, box, wrap=wrap, **run)
    assert found.value == pytest.approx(sensitivity.minimise(bowl, starts, 2.0, box, **run).value, rel=1e-14)
    name = f"{__name__}.quadratic"
    assert seen == [("jacobian", name), ("sweep_chunk", name), ("optimiser_step", f"{__name__}.bowl")]
