"""Derivatives of a function of named parameters: value and Jacobian in one compiled call, forward or reverse mode.

The function is `f(theta, context) -> y`: `theta` maps names to arrays (scalars or vectors, SI units), `context`
is anything else the function needs (a car, a track) and is not differentiated; `y` is an array (a scalar or a
vector of outputs, e.g. a lap time followed by sector times).
"""

import functools
from collections.abc import Callable, Mapping
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np

from ._compile import OnePointJit, one_point_compiler_options
from ._sweep import Wrap, map_batch, qualified_name

Theta = Mapping[str, jax.Array]
Mode = Literal["auto", "forward", "reverse"]

#: Forward mode while the inputs are at most this many times the outputs. Forward mode costs one tangent per
#: input, reverse mode one backward pass per output; a backward pass through the lap's scans measured 2-3x a
#: forward tangent (jax-techniques.md), so forward mode stays cheaper up to several inputs per output.
FORWARD_INPUTS_PER_OUTPUT = 8


def input_size(theta: Theta) -> int:
    """Number of scalar inputs in `theta` (a vector parameter counts each element)."""
    return sum(int(np.size(v)) for v in theta.values())


def choose_mode(n_inputs: int, n_outputs: int) -> Literal["forward", "reverse"]:
    """Forward mode (jacfwd) for few inputs per output, reverse mode (jacrev) for many."""
    return "forward" if n_inputs <= FORWARD_INPUTS_PER_OUTPUT * max(n_outputs, 1) else "reverse"


def _jacobian_with_value(f: Callable, theta: Theta, context, mode: Literal["forward", "reverse"]):
    """(y, jacobian) of `f(theta, context)`, not compiled."""

    def with_value(th):
        y = f(th, context)
        return y, y

    jacobian = jax.jacfwd if mode == "forward" else jax.jacrev
    jac, y = jacobian(with_value, has_aux=True)(dict(theta))
    return y, jac


_compiled_jacobian_with_value = OnePointJit(_jacobian_with_value)


def _resolve_mode(mode: Mode, theta: Theta, n_outputs: int) -> Literal["forward", "reverse"]:
    """ "forward" or "reverse": `mode` itself, or for "auto" `choose_mode` by input and output sizes."""
    if mode == "auto":
        return choose_mode(input_size(theta), n_outputs)
    if mode not in ("forward", "reverse"):
        raise ValueError(f"mode must be 'auto', 'forward' or 'reverse', got {mode!r}")
    return mode


def value_and_jacobian(
    f: Callable,
    theta: Theta,
    context=None,
    *,
    mode: Mode = "auto",
    n_outputs: int | None = None,
    wrap: Wrap | None = None,
):
    """The value of `f(theta, context)` and its Jacobian with respect to every entry of `theta`, in one compiled call.

    Args:
      f: A pure JAX function (compiled once per function, shapes and static parts of `context`).
      theta: Name -> array (float64 recommended for reports).
      context: Passed to `f` unchanged and not differentiated.
      mode: "forward" (jacfwd), "reverse" (jacrev) or "auto" (`choose_mode` by input and output sizes).
      n_outputs: The size of `f`'s output, for "auto"; when None, found by tracing `f` once more.
      wrap: How the compiled call is made (`Wrap`); default directly.

    Returns:
      (y, jacobian, mode): `jacobian[name]` has shape `y.shape + theta[name].shape`.
    """
    if mode == "auto" and n_outputs is None:
        n_outputs = int(np.prod(jax.eval_shape(lambda th: f(th, context), dict(theta)).shape))
    mode = _resolve_mode(mode, theta, n_outputs)
    compiled = functools.partial(_compiled_jacobian_with_value, f, mode=mode)
    if wrap is not None:
        plain = functools.partial(_jacobian_with_value, f, mode=mode)
        compiled = wrap("jacobian", plain, compiled, (qualified_name(f), mode), one_point_compiler_options())
    y, jac = compiled(dict(theta), context)
    return y, jac, mode


def fd_steps(theta: Theta, rel_step: float = 1e-6, floor: float = 1e-3) -> dict:
    """Central-difference steps: `rel_step` times the magnitude of each element (at least `floor`), SI units."""
    return {k: rel_step * np.maximum(np.abs(np.asarray(v, float)), floor) for k, v in theta.items()}


def central_differences(f: Callable, theta: Theta, context=None, *, steps: Mapping | None = None) -> dict:
    """Central finite differences of `f` for every element of every entry of `theta`, as one batched sweep.

    Only meaningful in float64 (float32 lap times carry too few digits for any step size). Where one side of a
    step fails (`f` not finite there: a value on the edge of its range, such as a CD of 0), the difference is
    one-sided to the other; NaN where both fail.

    Args:
      steps: Name -> step per element (SI units); default `fd_steps(theta)`.

    Returns:
      Name -> derivative with shape `y.shape + theta[name].shape`, like `value_and_jacobian`.
    """
    steps = fd_steps(theta) if steps is None else steps
    base = {k: jnp.asarray(v) for k, v in theta.items()}
    cases, index = [base], []  # the point itself first, for one-sided differences
    for name, value in base.items():
        h = np.broadcast_to(np.asarray(steps[name], float), value.shape)
        for i in np.ndindex(value.shape):
            for sign in (1.0, -1.0):
                cases.append({**base, name: value.at[i].add(sign * h[i])})
            index.append((name, i, h[i]))
    batch = {k: np.stack([np.asarray(c[k]) for c in cases]) for k in base}
    y = np.asarray(map_batch(f, batch, context, progress=False).values)
    y0, y = y[0], y[1:]
    out = {name: np.zeros(y.shape[1:] + value.shape) for name, value in base.items()}
    for k, (name, i, h) in enumerate(index):
        up, down = y[2 * k], y[2 * k + 1]
        with np.errstate(invalid="ignore"):  # inf - inf in a branch not taken
            central, forward, backward = (up - down) / (2 * h), (up - y0) / h, (y0 - down) / h
        one_sided = np.where(np.isfinite(up), forward, np.where(np.isfinite(down), backward, np.nan))
        out[name][(...,) + i] = np.where(np.isfinite(up) & np.isfinite(down), central, one_sided)
    return out


def elasticities(value, theta: Theta, gradients: Theta) -> dict:
    """Dimensionless sensitivities p / y * dy/dp per element (y a scalar, e.g. the lap time)."""
    y = float(value)
    return {k: np.asarray(theta[k], float) / y * np.asarray(g, float) for k, g in gradients.items()}


def typical_effects(gradients: Theta, typical_steps: Mapping) -> dict:
    """First-order change of y for a typical step of each parameter (per element): dy/dp * step."""
    return {k: np.asarray(g, float) * np.asarray(typical_steps[k], float) for k, g in gradients.items()}
