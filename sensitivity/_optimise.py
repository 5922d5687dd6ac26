"""Bounded minimisation of a function of named parameters with optax (Adam or L-BFGS), all starts at once.

Every free parameter lives in a box [low, high]. The optimiser works in box coordinates: u = (p - low) / (high -
low), either projected onto [0, 1] after each step (and clipped inside the objective, so a line search never
leaves the box), or reparametrised as u = sigmoid(z) with z unbounded. Either way no evaluated point is outside
the box. Parameters may be tied to a free one (a fixed ratio or a fixed sum). All starts run in one compiled
step: Adam's in a `vmap`, L-BFGS's one after another (`lax.map`), because under `vmap` every start ran every
branch of the line search until the last start's search stopped (a step of 4 starts cost 23 gradients instead
of 5; `benchmarks/bench_optimiser_step.py`). Each start stops on its own convergence criteria.
"""

import functools
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Literal, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._compile import OnePointJit, one_point_compiler_options
from ._sweep import Wrap, map_batch, qualified_name

if TYPE_CHECKING:  # optax is imported where it is used: `import jaxlap` does not pay for it
    import optax

Method = Literal["adam", "lbfgs"]
#: Reparametrised starts sit at least this far inside the box (in box widths), where the sigmoid still has slope.
INSET = 0.02
#: Adam's first step when none is given, in box widths.
ADAM_LEARNING_RATE = 0.05
BoundMode = Literal["project", "reparametrise"]


class Tie(NamedTuple):
    """A parameter that follows a free one: `dependent = constant * on` (kind "ratio") or `constant - on` ("sum").

    Attributes:
      dependent: Name of the tied parameter (not free).
      on: Name of the free parameter it follows.
      kind: "ratio" or "sum".
      constant: The fixed ratio or sum (a JAX scalar, so changing it does not recompile).
    """

    dependent: str
    on: str
    kind: Literal["ratio", "sum"]
    constant: jax.Array


def tie(dependent: str, on: str, kind: Literal["ratio", "sum"], theta0: Mapping) -> Tie:
    """The tie that holds today's ratio (or sum) of `dependent` and `on` in `theta0` fixed."""
    a, b = jnp.asarray(theta0[dependent]), jnp.asarray(theta0[on])
    if kind == "ratio":
        if not bool(jnp.all(b != 0)):
            raise ValueError(f"fixed ratio {dependent}/{on}: {on} is 0, so the ratio is undefined")
        return Tie(dependent, on, kind, a / b)
    if kind == "sum":
        return Tie(dependent, on, kind, a + b)
    raise ValueError(f"a tie is a 'ratio' or a 'sum', got {kind!r}")


def apply_ties(theta: Mapping, ties: tuple[Tie, ...]) -> dict:
    """`theta` with every tied parameter computed from the free one it follows."""
    out = dict(theta)
    for t in ties:
        out[t.dependent] = t.constant * out[t.on] if t.kind == "ratio" else t.constant - out[t.on]
    return out


class History(NamedTuple):
    """One row per step, one column per start.

    Attributes:
      value: Objective at each iterate, shape (steps + 1, n_starts) (the start first).
      grad_norm: Largest projected gradient component in box coordinates (objective units per box width).
      params: Name -> free parameter values, shape (n_steps, n_starts, ...).
    """

    value: np.ndarray
    grad_norm: np.ndarray
    params: dict


class Minimum(NamedTuple):
    """The result of `minimise`.

    Attributes:
      params: The best point over all starts and iterates (free and tied parameters).
      value: The objective there.
      start: Index of the start that found it.
      start_params: Best point of each start (free parameters), name -> (n_starts, ...).
      start_values: Objective at each start's best point, shape (n_starts,).
      converged: Per start: met a convergence criterion before the step limit (False for a start stopped where
        the objective failed, i.e. was not finite).
      steps: Steps taken by the longest-running start (0: every start was already converged).
      history: The `History`.
    """

    params: dict
    value: float
    start: int
    start_params: dict
    start_values: np.ndarray
    converged: np.ndarray
    steps: int
    history: History


def check_box(theta0: Mapping, bounds: Mapping) -> dict:
    """Box name -> (low, high) arrays shaped like the parameter, or a ValueError naming the bad bound."""
    box = {}
    for name, value in theta0.items():
        if name not in bounds:
            raise ValueError(f"parameter {name!r} needs bounds (low, high)")
        low, high = (np.broadcast_to(np.asarray(b, float), np.shape(value)) for b in bounds[name])
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
            raise ValueError(f"bounds of {name!r} must be finite with low < high, got {bounds[name]!r}")
        box[name] = (jnp.asarray(low), jnp.asarray(high))
    return box


def _to_box(theta: Mapping, box: Mapping, projected: bool) -> dict:
    """Optimiser coordinates of physical values (inside the box)."""
    out = {}
    for k, v in theta.items():
        low, high = box[k]
        u = (jnp.asarray(v) - low) / (high - low)
        out[k] = jnp.clip(u, 0.0, 1.0) if projected else jax.scipy.special.logit(jnp.clip(u, INSET, 1 - INSET))
    return out


def _from_box(w: Mapping, box: Mapping, projected: bool) -> dict:
    """Physical values of optimiser coordinates (always inside the box)."""
    out = {}
    for k, v in w.items():
        low, high = box[k]
        u = jnp.clip(v, 0.0, 1.0) if projected else jax.nn.sigmoid(v)
        out[k] = low + (high - low) * u
    return out


@functools.lru_cache(maxsize=32)
def _tied(f: Callable) -> Callable:
    """`f` of the free parameters: ties applied first; the context is (ties, f's context)."""

    def g(theta, context):
        ties, inner = context
        return f(apply_ties(theta, ties), inner)

    return g


def check_learning_rate(method: Method, learning_rate: float | None) -> float:
    """Adam's first step (box widths): `learning_rate`, or `ADAM_LEARNING_RATE` where None. L-BFGS takes none (its
    line search sets its steps): a given one is an error, not ignored. Returns 0 for L-BFGS."""
    if method == "lbfgs":
        if learning_rate is not None:
            raise ValueError(
                f"learning_rate {learning_rate} is Adam's step: L-BFGS takes none (its line search sets its steps)"
            )
        return 0.0
    learning_rate = ADAM_LEARNING_RATE if learning_rate is None else learning_rate
    if not learning_rate > 0:
        raise ValueError(f"learning_rate must be > 0 (box widths per step), got {learning_rate}")
    return float(learning_rate)


@functools.lru_cache(maxsize=32)
def _optimizer(method: Method, learning_rate: float, steps: int) -> "optax.GradientTransformation":
    import optax

    if method == "adam":
        return optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.01))
    if method == "lbfgs":
        return optax.lbfgs()
    raise ValueError(f"method must be 'adam' or 'lbfgs', got {method!r}")


def _projected_norm(w, grad, projected: bool):
    """Largest gradient component that can still move the point (none pushing out through an active bound)."""
    parts = []
    for k, g in grad.items():
        if projected:
            blocked = ((w[k] <= 0.0) & (g > 0)) | ((w[k] >= 1.0) & (g < 0))
            g = jnp.where(blocked, 0.0, g)
        parts.append(jnp.max(jnp.abs(g)) if g.size else jnp.zeros(()))
    return jnp.max(jnp.stack(parts))


@functools.lru_cache(maxsize=32)
def _stepper(f: Callable, opt: "optax.GradientTransformation", lbfgs: bool, projected: bool) -> Callable:
    """One compiled optimiser step of every start: (w, state, active, context, box) -> (w, state, value, |g|)."""
    return OnePointJit(_step_function(f, opt, lbfgs, projected))


def _step_function(f: Callable, opt: "optax.GradientTransformation", lbfgs: bool, projected: bool) -> Callable:
    """`_stepper`'s function, not compiled."""
    import optax

    g = _tied(f)

    def step(w, state, active, context, box):
        def objective(w1):
            return g(_from_box(w1, box, projected), context)

        if lbfgs:
            value, grad = optax.value_and_grad_from_state(objective)(w, state=state)
        else:
            value, grad = jax.value_and_grad(objective)(w)
        grad = jax.tree.map(lambda x: jnp.where(jnp.isfinite(x), x, 0.0), grad)
        extra = {"value": value, "grad": grad, "value_fn": objective} if lbfgs else {}
        updates, new_state = opt.update(grad, state, w, **extra)
        new_w = optax.apply_updates(w, updates)
        if projected:
            new_w = jax.tree.map(lambda x: jnp.clip(x, 0.0, 1.0), new_w)
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(new_w)]))
        keep = active & finite
        new_w = jax.tree.map(lambda a, b: jnp.where(keep, a, b), new_w, w)
        new_state = jax.tree.map(lambda a, b: jnp.where(keep, a, b), new_state, state)
        return new_w, new_state, value, _projected_norm(w, grad, projected)

    if lbfgs:  # one start after another (see the module docstring)
        return lambda w, state, active, context, box: jax.lax.map(
            lambda start: step(*start, context, box), (w, state, active)
        )
    return eqx.filter_vmap(step, in_axes=(0, 0, 0, None, None))


@functools.lru_cache(maxsize=32)
def _initialiser(opt: "optax.GradientTransformation") -> Callable:
    """The optimiser state of every start, strongly typed like the states the step returns (no retrace)."""

    def init(w):
        return jax.tree.map(lambda x: jnp.asarray(x, dtype=x.dtype), opt.init(w))

    return eqx.filter_jit(jax.vmap(init))


def screened_starts(
    f: Callable,
    theta0: Mapping,
    context,
    box: Mapping,
    *,
    ties: tuple[Tie, ...] = (),
    n_starts: int,
    n_candidates: int,
    seed: int = 0,
    wrap: Wrap | None = None,
) -> dict:
    """`theta0` and the best `n_starts - 1` of `n_candidates` random points of the box, name -> (n_starts, ...).

    The candidates are drawn uniformly in the box (fixed `seed`) and evaluated in one batched sweep; the best of
    them start the gradient runs, so several starts land in different basins of a rough objective. `wrap` as in
    `minimise`.
    """
    rng = np.random.default_rng(seed)
    n_candidates = max(n_candidates, n_starts - 1)
    candidates = {
        k: np.asarray(low) + (np.asarray(high) - np.asarray(low)) * rng.uniform(size=(n_candidates, *np.shape(low)))
        for k, (low, high) in box.items()
    }
    value = map_batch(f, apply_ties(candidates, ties), context, progress=False, wrap=wrap).values
    order = np.argsort(np.where(np.isfinite(value), value, np.inf), kind="stable")[: n_starts - 1]
    return {k: np.concatenate([np.asarray(theta0[k])[None], candidates[k][order]]) for k in theta0}


def bound_mode_of(method: Method, bound_mode: BoundMode | None) -> BoundMode:
    """`bound_mode`, or the method's default where None: projected for Adam, the sigmoid for L-BFGS (whose line
    search needs a smooth objective)."""
    if bound_mode is not None:
        return bound_mode
    return "project" if method == "adam" else "reparametrise"


def minimise(
    f: Callable,
    starts: Mapping,
    context,
    box: Mapping,
    *,
    ties: tuple[Tie, ...] = (),
    method: Method = "adam",
    steps: int = 200,
    learning_rate: float | None = None,
    bound_mode: BoundMode | None = None,
    gtol: float = 1e-6,
    ftol: float = 1e-9,
    patience: int = 20,
    wrap: Wrap | None = None,
) -> Minimum:
    """Minimise `f(theta, context)` over the box from every start at once.

    Args:
      f: A pure, differentiable JAX function returning a scalar (keep it a module-level function: the compiled
        step is cached per function object).
      starts: Free parameter name -> starting values with a leading start axis (clipped into the box).
      context: Passed unchanged to `f` (not differentiated).
      box: Name -> (low, high) for every free parameter (`check_box`).
      ties: Tied parameters, computed from the free ones before every evaluation.
      method: "adam" (cosine-decayed learning rate) or "lbfgs" (optax's L-BFGS with a zoom line search).
      steps: Step limit per start.
      learning_rate: Adam's initial step, in box widths (default `ADAM_LEARNING_RATE`); L-BFGS takes none (its
        line search sets its steps).
      bound_mode: "project" (default for Adam) or "reparametrise" (sigmoid; default for L-BFGS; a start on a bound
        moves `INSET` box widths inside).
      gtol: Converged when no gradient component that can move the point exceeds this (f units per box width).
      ftol: Converged when the best value has not improved by `ftol * |best|` for `patience` steps.
      wrap: How the compiled step is called (`Wrap`); default the in-process compiled step.

    Returns:
      A `Minimum`. Non-finite values and gradients (a point where `f` fails) never propagate: such gradient
      components count as 0, a step to a non-finite point is not taken, and a start whose iterate fails stops
      there, not converged (its best finite point stays its result; `value` is inf where no start found one).
    """
    bound_mode = bound_mode_of(method, bound_mode)
    if bound_mode not in ("project", "reparametrise"):
        raise ValueError(f"bound_mode must be 'project' or 'reparametrise', got {bound_mode!r}")
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    learning_rate = check_learning_rate(method, learning_rate)
    projected = bound_mode == "project"
    opt = _optimizer(method, float(learning_rate), int(steps))
    step = _stepper(f, opt, method == "lbfgs", projected)
    if wrap is not None:
        plain = _step_function(f, opt, method == "lbfgs", projected)
        options = (qualified_name(f), method, float(learning_rate), int(steps), projected)
        step = wrap("optimiser_step", plain, step, options, one_point_compiler_options())
    w = _to_box({k: jnp.asarray(v) for k, v in starts.items()}, box, projected)
    n_starts = next(iter(w.values())).shape[0]
    state = _initialiser(opt)(w)
    active = np.ones(n_starts, bool)
    best_value = np.full(n_starts, np.inf)
    best_w = jax.tree.map(np.asarray, w)
    stall = np.zeros(n_starts, int)
    failed = np.zeros(n_starts, bool)
    rows_value, rows_norm, rows_w = [], [], []
    taken = 0
    for taken in range(steps + 1):  # the last call only evaluates the final iterate
        moving = active & (taken < steps)
        new_w, state, value, norm = step(w, state, jnp.asarray(moving), (ties, context), box)
        value, norm = np.asarray(value), np.asarray(norm)
        rows_value.append(value)
        rows_norm.append(norm)
        rows_w.append(jax.tree.map(np.asarray, w))
        better = np.isfinite(value) & (value < best_value)
        improved = better & (value < best_value - ftol * np.abs(np.where(np.isfinite(best_value), best_value, 0)))
        best_w = jax.tree.map(lambda a, b: np.where(_col(better, a), a, b), rows_w[-1], best_w)
        best_value = np.where(better, value, best_value)
        stall = np.where(improved, 0, stall + 1)
        failed |= active & ~np.isfinite(value)  # f failed here: its gradient is 0, so no criterion means anything
        active &= ~(failed | (norm <= gtol) | (stall >= patience))
        w = new_w
        if not active.any():
            break
    converged = ~active & ~failed
    best = _from_box(best_w, box, projected)
    i = int(np.argmin(np.where(np.isfinite(best_value), best_value, np.inf)))
    physical = [_from_box(row, box, projected) for row in rows_w]
    history = History(
        np.stack(rows_value),
        np.stack(rows_norm),
        {k: np.stack([np.asarray(p[k]) for p in physical]) for k in starts},
    )
    point = apply_ties({k: v[i] for k, v in best.items()}, ties)
    return Minimum(
        {k: np.asarray(v) for k, v in point.items()},
        float(best_value[i]),
        i,
        {k: np.asarray(v) for k, v in best.items()},
        best_value,
        converged,
        taken,
        history,
    )


def _col(mask: np.ndarray, a: np.ndarray) -> np.ndarray:
    """`mask` (per start) shaped to broadcast against `a` (start axis first)."""
    return np.reshape(mask, mask.shape + (1,) * (np.ndim(a) - 1))
