"""One-point compilation: XLA options at the top level only, the outer compilation inside any transformation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sensitivity
import sensitivity._compile as compile_module
from sensitivity._compile import at_top_level


def cubic(x, scale):
    return scale * jnp.sum(x**3)


def test_the_options_are_known_to_this_xla():
    """On a CPU the one-point options are used, and this XLA compiles with them (an XLA without them would fall
    back to its defaults, slower to compile)."""
    expected = sensitivity.ONE_POINT_COMPILER_OPTIONS if jax.default_backend() == "cpu" else {}
    assert sensitivity.one_point_compiler_options() == expected
    assert float(sensitivity.OnePointJit(cubic)(np.ones(2), 1.0)) == 2.0
    assert sensitivity.one_point_compiler_options() == expected


def test_an_option_this_xla_does_not_know_falls_back_to_its_defaults(monkeypatch):
    """An unknown option: compiled with XLA's defaults, and later one-point calls get the defaults; any other
    error is raised."""
    monkeypatch.setattr(compile_module, "_refused", False)  # restored after the test
    lowered = jax.jit(cubic).lower(np.ones(2), 1.0)
    compiled = sensitivity.compile_or_default(lowered.compile, {"xla_no_such_option_of_jaxlap": 1})
    assert float(compiled(np.ones(2), 1.0)) == 2.0
    assert sensitivity.one_point_compiler_options() == {}

    def failing(options):
        raise jax.errors.JaxRuntimeError("INVALID_ARGUMENT: something else")

    with pytest.raises(jax.errors.JaxRuntimeError, match="something else"):
        sensitivity.compile_or_default(failing, {"xla_cpu_use_fusion_emitters": False})


def test_top_level_is_told_apart_from_every_transformation():
    """A call runs at the top level when none of its inputs is traced and no jit is traced around it: a concrete
    closure value inside an eager grad or vmap is handed on down to evaluation, one inside a jit is staged."""
    x = np.arange(3.0)
    assert at_top_level((x, 2.0))
    seen = {}

    def record(name):
        def inner(y):
            seen[name] = at_top_level((x,))  # a concrete closure value inside a trace
            seen[name + ", traced"] = at_top_level((y,))
            return y

        return inner

    jax.jit(record("jit"))(1.0)
    jax.grad(record("grad"))(1.0)
    jax.vmap(record("vmap"))(jnp.ones(2))
    jax.jit(jax.grad(record("jit of grad")))(1.0)
    assert seen == {
        "jit": False,
        "jit, traced": False,
        "grad": True,
        "grad, traced": False,
        "vmap": True,
        "vmap, traced": False,
        "jit of grad": False,
        "jit of grad, traced": False,
    }


def test_one_point_jit_works_at_the_top_level_and_under_transformations():
    """Top level: compiled with the options; inside jit (even with concrete arguments), grad and vmap: the
    compiler options are not passed to a nested jit (JAX would refuse them); every value agrees."""
    f = sensitivity.OnePointJit(cubic)
    x = np.array([1.0, 2.0, 3.0])
    top = float(f(x, 2.0))
    assert top == 72.0
    assert float(jax.jit(lambda: f(x, 2.0))()) == top
    assert float(jax.jit(f)(x, 2.0)) == top
    np.testing.assert_allclose(jax.grad(f)(x, 2.0), 6.0 * x**2)
    np.testing.assert_allclose(jax.vmap(f, in_axes=(0, None))(np.stack([x, -x]), 2.0), [72.0, -72.0])


def test_one_point_gradient_gives_every_derivative_of_the_function():
    """Values and derivatives (grad, jacfwd, jvp, under jit and vmap, w.r.t. some inputs only) equal JAX's own
    derivatives of the plain function."""
    f = sensitivity.OnePointGradient(cubic, 1)
    x = np.array([1.0, 2.0, 3.0])
    assert float(f(x, 2.0)) == 72.0
    assert f.__name__ == "cubic"
    expected = 6.0 * x**2
    np.testing.assert_allclose(jax.grad(f)(x, 2.0), expected)
    np.testing.assert_allclose(jax.jacfwd(f)(x, 2.0), expected)
    np.testing.assert_allclose(jax.jit(jax.grad(f), static_argnums=1)(x, 2.0), expected)
    np.testing.assert_allclose(jax.jvp(lambda y: f(y, 2.0), (x,), (np.ones(3),))[1], expected.sum())
    np.testing.assert_allclose(jax.vmap(jax.grad(f), in_axes=(0, None))(np.stack([x, -x]), 2.0), [expected] * 2)

    def of_pair(a, b):
        return jnp.sum(a * b**2)

    g = sensitivity.OnePointGradient(of_pair, 2)
    np.testing.assert_allclose(jax.grad(lambda b: g(x, b))(x), 2 * x**2)  # the first input carries no tangent


def test_one_point_gradient_refuses_a_second_derivative():
    f = sensitivity.OnePointGradient(cubic, 1, name="the cubic")
    with pytest.raises(NotImplementedError, match="the cubic: second derivatives .* are not supported"):
        jax.hessian(f)(np.ones(2), 1.0)
    with pytest.raises(NotImplementedError, match="second derivatives"):
        jax.jvp(jax.grad(lambda x: f(x, 1.0)), (np.ones(2),), (np.ones(2),))


def test_one_point_gradient_compiles_an_eager_gradient_at_the_top_level(monkeypatch):
    """In an eager grad the gradient is compiled with the one-point options; inside a jit the outer compilation
    decides."""
    calls = []
    real = compile_module.one_point_compiler_options
    monkeypatch.setattr(compile_module, "one_point_compiler_options", lambda: calls.append(1) or real())
    f = sensitivity.OnePointGradient(cubic, 1)
    x = np.array([1.0, 2.0])
    jax.jit(jax.grad(f), static_argnums=1)(x, 1.0)
    assert calls == []
    jax.grad(f)(x, 1.0)
    assert calls == [1]
