"""How a call at one point is compiled: for a short compilation, where a batch is compiled for speed.

A lap, a gradient, a yaw moment diagram or an optimiser step is evaluated once or some hundred times, so on a
CPU its compilation costs more than its runs. XLA:CPU compiles such a call about 1.5-1.8x faster at LLVM
optimisation level 1 with XLA's older loop emitters, and runs it as fast (benchmarks/README.md, "One-point
compilation"). Level 0 compiles faster still, but with the older emitters it gave NaN tangents on ordinary
points of one lap's forward-mode gradient that every other setting computes, so it is not used. A batch (a
sweep chunk) keeps XLA's defaults: the older emitters run a wide batch up to a third slower.
"""

import functools
from collections.abc import Callable

import equinox as eqx
import jax
import jax.extend

#: XLA options of a call at one point on a CPU (XLA `DebugOptions` fields).
ONE_POINT_COMPILER_OPTIONS = {"xla_backend_optimization_level": 1, "xla_cpu_use_fusion_emitters": False}


@functools.cache
def one_point_compiler_options() -> dict:
    """`ONE_POINT_COMPILER_OPTIONS` on a CPU backend whose XLA knows them, else {} (XLA's defaults)."""
    if jax.default_backend() != "cpu":
        return {}
    try:
        jax.jit(lambda x: x + 1).lower(0.0).compile(compiler_options=ONE_POINT_COMPILER_OPTIONS)
    except Exception:  # an XLA without one of the options: its defaults
        return {}
    return dict(ONE_POINT_COMPILER_OPTIONS)


def at_top_level(args) -> bool:
    """True when no JAX transformation traces this call (no traced input and no trace in progress), so a jit
    here is the outermost one: only that one may carry compiler options."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(args)):
        return False
    return type(jax.extend.core.find_top_trace(())).__name__ == "EvalTrace"


class OnePointJit:
    """`eqx.filter_jit(fn)` that, called outside every transformation, compiles with
    `one_point_compiler_options()`; inside one (a user's jit, grad or vmap) the outer compilation decides."""

    def __init__(self, fn: Callable):
        self._fn = fn
        self._nested = eqx.filter_jit(fn)
        self._top = None
        functools.update_wrapper(self, fn)

    def __call__(self, *args, **kwargs):
        if not at_top_level((args, kwargs)):
            return self._nested(*args, **kwargs)
        if self._top is None:
            self._top = eqx.filter_jit(self._fn, compiler_options=one_point_compiler_options())
        return self._top(*args, **kwargs)
