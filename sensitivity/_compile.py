"""How a call at one point is compiled: for a short compilation, where a batch is compiled for speed.

A lap, a gradient, a yaw moment diagram or an optimiser step is evaluated once or some hundred times, so on a
CPU its compilation costs more than its runs. XLA:CPU compiles such a call faster with its older loop emitters
and runs it as fast (benchmarks/README.md, "One-point compilation"). LLVM's optimisation levels stay at XLA's
default: with the older emitters, level 1 (a further 15-20 % off the compile time) miscompiled the forward-mode
sensitivity of the tyre-based lap and its sectors to one parameter (mass: 0.0207 instead of 0.0244 s/kg, no
NaN, no error), and level 0 gave NaN tangents in one lap's forward-mode gradient. A batch (a sweep chunk) keeps
XLA's defaults: the older emitters run a wide batch up to a third slower. JAX takes compiler
options on the outermost `jit` only, so a derivative of a one-point call would compile at XLA's defaults;
`OnePointGradient` gives a scalar function a derivative that is itself a one-point call.
"""

import functools
from collections.abc import Callable
from typing import TypeVar

import equinox as eqx
import jax
import jax.extend
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

T = TypeVar("T")

#: XLA options of a call at one point on a CPU (XLA `DebugOptions` fields). Without XLA's tree-reduction rewrite
#: a sum over the mesh is one kernel fused with what it sums, not a windowed reduction and a reduction after it:
#: a lap's gradient has dozens of such sums (one per parameter the step reads), and compiles and runs faster.
ONE_POINT_COMPILER_OPTIONS = {
    "xla_cpu_use_fusion_emitters": False,
    "xla_disable_hlo_passes": "tree_reduction_rewriter",
}


_UNKNOWN_OPTION = "No such compile option"  # the start of XLA's error for an option it does not know
_refused = False  # True once this XLA has refused one of the options


def one_point_compiler_options() -> dict:
    """`ONE_POINT_COMPILER_OPTIONS` on a CPU backend, unless this XLA refused one of them (`compile_or_default`),
    else {} (XLA's defaults)."""
    if jax.default_backend() != "cpu" or _refused:
        return {}
    return dict(ONE_POINT_COMPILER_OPTIONS)


def compile_or_default(compile_with: Callable[[dict | None], T], options: dict | None) -> T:
    """`compile_with(options)`; where this XLA does not know one of the options, `compile_with(None)` (XLA's
    defaults), and later one-point calls get the defaults too. Trying the options on the real call costs
    nothing where they are known; checking them first would cost a compilation (about 45 ms) per process."""
    global _refused
    try:
        return compile_with(options)
    except jax.errors.JaxRuntimeError as error:
        if not options or _UNKNOWN_OPTION not in str(error):
            raise
        _refused = True
        return compile_with(None)


# Transformations that hand a call on to the trace below them where none of its inputs is one of their tracers.
_PASSING_TRACES = frozenset({"JVPTrace", "LinearizeTrace", "JaxprTrace", "BatchTrace"})


def at_top_level(args) -> bool:
    """True when a call with `args` runs at once, as the outermost computation: no input is traced, and every
    transformation in progress (an eager `grad` or `vmap` whose tracers are not among `args`) hands the call on
    down to plain evaluation, with no `jit` being traced around it. A jit called there is an outermost one: only
    that one may carry compiler options."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(args)):
        return False
    trace = jax.extend.core.find_top_trace(())
    while type(trace).__name__ in _PASSING_TRACES:
        trace = getattr(trace, "parent_trace", None)
    return type(trace).__name__ == "EvalTrace"


class OnePointJit:
    """`eqx.filter_jit(fn)` that, called outside every transformation, compiles with
    `one_point_compiler_options()`; inside one (a user's jit, grad or vmap) the outer compilation decides."""

    def __init__(self, fn: Callable):
        self._fn = fn
        self._nested = eqx.filter_jit(fn)
        self._tops = {}
        functools.update_wrapper(self, fn)

    def __call__(self, *args, **kwargs):
        if not at_top_level((args, kwargs)):
            return self._nested(*args, **kwargs)
        return compile_or_default(lambda options: self._top(options)(*args, **kwargs), one_point_compiler_options())

    def _top(self, options: dict | None) -> Callable:
        """The top-level jit with these compiler options (cached per options)."""
        key = tuple(sorted((options or {}).items()))
        if key not in self._tops:
            self._tops[key] = eqx.filter_jit(self._fn, compiler_options=options or None)
        return self._tops[key]


class OnePointGradient:
    """`OnePointJit(fn)` for a scalar function `fn(*args)` whose derivative, in either mode, comes from one
    compiled reverse-mode gradient at the point.

    The first `n_differentiable` arguments are pytrees of arrays, the others static settings; `name` (default
    `fn`'s) names the function in errors. The JVP rule gets the value and the gradient with respect to the leaves
    that carry a tangent in one `OnePointJit` call, and returns the gradient times the tangents: `jax.grad`
    transposes that product, and `jax.jacfwd` of k tangents costs one gradient, not k tangents. In the user's own
    eager `jax.grad` the inputs of that call are concrete, so it compiles at the top level with the one-point
    options; without the rule JAX would compile the pieces of the differentiated `jit` at XLA's defaults (it
    refuses compiler options on a nested jit). Inside a `jit` the rule is traced into the outer computation like
    any other. First derivatives only: a derivative of the gradient (`jax.hessian`) raises `NotImplementedError`,
    since the rules behind a function such as the lap's hold the points they are evaluated at fixed and would
    give a wrong second derivative.
    """

    def __init__(self, fn: Callable, n_differentiable: int, name: str | None = None):
        self._name = name or fn.__name__
        self._value = OnePointJit(fn)
        self._value_and_gradient = jax.custom_jvp(
            OnePointJit(functools.partial(_value_and_gradient, fn)), nondiff_argnums=(1, 2)
        )
        self._value_and_gradient.defjvp(self._second_derivative)
        self._n_differentiable = n_differentiable
        self._scalar = jax.custom_jvp(self._evaluate, nondiff_argnums=(1,))
        self._scalar.defjvp(self._rule, symbolic_zeros=True)
        functools.update_wrapper(self, fn)

    def __call__(self, *args):
        return self._scalar(args[: self._n_differentiable], args[self._n_differentiable :])

    def _evaluate(self, args: tuple, settings: tuple):
        return self._value(*args, *settings)

    def _rule(self, settings: tuple, primals, tangents):
        (args,), (d_args,) = primals, tangents
        d_leaves = jax.tree.structure(args).flatten_up_to(d_args)
        live = tuple(not isinstance(t, SymbolicZero) for t in d_leaves)
        y, gradients = self._value_and_gradient(args, settings, live)
        d_live = (t for t, keep in zip(d_leaves, live) if keep)
        return y, sum((jnp.vdot(g, t) for g, t in zip(gradients, d_live)), jnp.zeros_like(y))

    def _second_derivative(self, settings, live, primals, tangents):
        """A derivative of the gradient: refused with a clear error (see the class)."""
        raise NotImplementedError(
            f"{self._name}: second derivatives (a derivative of its gradient, such as jax.hessian or a jvp of "
            "jax.grad) are not supported; its derivative rules are first-order"
        )


def _value_and_gradient(fn: Callable, args: tuple, settings: tuple, live: tuple):
    """`fn(*args, *settings)` and its gradients with respect to the leaves of `args` that `live` marks (a list, in
    leaf order)."""
    leaves, treedef = jax.tree.flatten(args)

    def of_live(chosen):
        given = iter(chosen)
        return fn(*treedef.unflatten([next(given) if keep else x for x, keep in zip(leaves, live)]), *settings)

    return jax.value_and_grad(of_live)([x for x, keep in zip(leaves, live) if keep])
