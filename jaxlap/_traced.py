"""Traced functions saved to disk with `jax.export`, so that a new process skips Python tracing.

JAX's persistent compilation cache saves the compiled code, but every process still traces and lowers the
function first: for the four-wheel model's nested fixed points that takes seconds (benchmarks/README.md). With a
folder set (the CLI sets one beside the compilation cache), `call` saves the lowered function and its compiled
executable on its first use, and later processes load the executable: no tracing, lowering or compilation (the
lowering of the function alone cost a warm `jaxlap lap` about 0.3 s). Where the executable does not load, the
lowering is compiled (a hit of JAX's compilation cache). An entry is keyed by the function's name and options, the
inputs' tree structure, static leaves, shapes and dtypes, the backend and float64 mode, the versions of jax,
jaxlib and equinox, and a hash of jaxlap's own source, so a change of any of them traces afresh. A missing,
stale or unreadable entry, or one whose executable does not run, falls back to tracing (and is rewritten); an
executable is saved only once its serialised copy has run.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
from jax.experimental import serialize_executable

import sensitivity

_PACKAGES = ("jaxlap", "solver", "tyre", "ymd", "sensitivity")
_folder: Path | None = None
_loaded: dict[str, Callable | None] = {}  # key -> the callable (None: not exportable); each loaded once


def set_folder(folder: Path | None) -> None:
    """Where saved traces go (None: off, the default outside the CLI)."""
    global _folder
    _folder = None if folder is None else Path(folder)


@functools.cache
def _source_hash() -> str:
    """sha256 of jaxlap's and its engines' Python sources."""
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def _key(name: str, options: tuple, leaves: list, static: Any) -> str | None:
    """The entry's key, or None when a static part prints as an object address (a function, say), which
    would differ in every process."""
    parts = [
        name,
        repr(options),
        repr(jax.tree.structure(static)),
        repr(jax.tree.leaves(static)),
        repr([(x.shape, str(x.dtype)) for x in leaves]),
        jax.default_backend(),
        f"x64={jax.config.jax_enable_x64}",
        *(version(p) for p in ("jax", "jaxlib", "equinox")),
        _source_hash(),
    ]
    text = "\n".join(parts)
    return None if " at 0x" in text else hashlib.sha256(text.encode()).hexdigest()


def _export(fn: Callable, leaves: list, in_tree, static) -> tuple[bytes, Any]:
    """The serialised lowering of `fn` over the array leaves, and its output's tree structure."""
    out_tree = None

    def flat(*xs):
        nonlocal out_tree
        out, out_tree = jax.tree.flatten(fn(*eqx.combine(jax.tree.unflatten(in_tree, xs), static)))
        return out

    specs = [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves]
    return jax.export.export(jax.jit(flat))(*specs).serialize(), out_tree


def _compile(serialised: bytes, compiler_options: dict | None) -> jax.stages.Compiled:
    """The saved lowering compiled once for its input types (with `compiler_options`; None: XLA's defaults): a
    jit would compile again for an input that differs only in being weakly typed (an optimiser's state after
    its first step, say)."""
    exported = jax.export.deserialize(bytearray(serialised))
    specs = [jax.ShapeDtypeStruct(a.shape, a.dtype) for a in exported.in_avals]
    lowered = jax.jit(exported.call).lower(*specs)
    return sensitivity.compile_or_default(lowered.compile, compiler_options)


def _callable(compiled: jax.stages.Compiled, output) -> Callable:
    """The compiled flat function as a function of the input leaves, returning the output's structure."""
    out_tree = jax.tree.structure(output)
    return lambda leaves: jax.tree.unflatten(out_tree, compiled(*leaves))


def _load(entry: dict, compiler_options: dict | None) -> Callable:
    """A saved entry's function: its compiled executable, or where that does not load (an entry without one, or
    one this jaxlib cannot read) its lowering, compiled (a hit of JAX's compilation cache)."""
    try:
        compiled = serialize_executable.deserialize_and_load(*entry["executable"])
    except Exception:
        compiled = _compile(entry["exported"], compiler_options)
    return _callable(compiled, entry["output"])


def _write(path: Path, entry: dict) -> None:
    """Write atomically (another process may be reading the same entry), and delete the entries of other
    versions of the code (their file names carry another source hash)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        pickle.dump(entry, fh)
    os.replace(tmp, path)
    for old in path.parent.glob("*.pkl"):
        if old.name.split("-")[1:2] != [_source_hash()[:12]]:
            old.unlink(missing_ok=True)


def call(name: str, fn: Callable, args: tuple, options: tuple, compiled: Callable, compiler_options: dict | None):
    """`fn(*args)` from a saved trace when a folder is set, `args` are concrete and there is one device; else
    `compiled(*args)`.

    Args:
      name: The function's name in the key.
      fn: A pure function of `args` whose output is a pytree of arrays.
      args: Its inputs: pytrees whose array leaves are the traced inputs and whose other leaves are static.
      options: The static settings that `fn` closes over (part of the key).
      compiled: The in-process compiled equivalent of `fn`, used when no folder is set or under a transform.
      compiler_options: XLA options for compiling the saved function (None: XLA's defaults), as `compiled` has.
    """
    if _folder is None or jax.device_count() > 1:  # an export is lowered for one device
        return compiled(*args)
    dynamic, static = eqx.partition(args, eqx.is_array)
    leaves, in_tree = jax.tree.flatten(dynamic)
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        return compiled(*args)
    key = _key(name, options, leaves, static)
    if key is None:
        return compiled(*args)
    if key not in _loaded:
        path = _folder / f"{name}-{_source_hash()[:12]}-{key[:32]}.pkl"
        try:
            with open(path, "rb") as fh:
                loaded = _load(pickle.load(fh), compiler_options)
            out = jax.block_until_ready(loaded(leaves))
        except Exception:  # missing, stale, unreadable or not running: trace and save afresh
            _loaded[key] = _saved(path, fn, leaves, in_tree, static, compiler_options)
        else:
            _loaded[key] = loaded
            return out
    saved = _loaded[key]
    return compiled(*args) if saved is None else saved(leaves)


def _saved(path: Path, fn: Callable, leaves: list, in_tree, static, compiler_options: dict | None) -> Callable | None:
    """Export `fn`, save it at `path` and return its callable; None when it cannot be exported (the compiled
    path then runs, and raises any error of the inputs itself)."""
    try:
        serialised, out_tree = _export(fn, leaves, in_tree, static)
    except Exception:
        return None
    compiled = _compile(serialised, compiler_options)
    # The output's structure as an instance with leaf numbers for leaves: a pickled tree structure of equinox
    # modules does not load again, a pickled module does.
    output = jax.tree.unflatten(out_tree, range(out_tree.num_leaves))
    executable = _serialised_executable(compiled, leaves)
    try:
        _write(path, {"exported": serialised, "output": output, "executable": executable})
    except OSError:  # a read-only cache folder still runs, it only does not save
        pass
    return _callable(compiled, output)


def _serialised_executable(compiled: jax.stages.Compiled, leaves: list):
    """`compiled` serialised, if its serialised copy runs on `leaves`; else None (the entry then keeps the lowering
    only). XLA:CPU serialises an executable that JAX loaded from its persistent compilation cache without its
    kernels' code: the copy loads, and fails on its first call ("Function ... not found")."""
    try:
        executable = serialize_executable.serialize(compiled)
        jax.block_until_ready(serialize_executable.deserialize_and_load(*executable)(*leaves))
    except Exception:  # an executable this backend cannot serialise, or whose copy does not run
        return None
    return executable


def wrap(name: str, fn: Callable, compiled: Callable, options: tuple, compiler_options: dict | None) -> Callable:
    """A `sensitivity.Wrap`: the engine's compiled function called through `call` (saved traces in the CLI)."""
    return lambda *args: call(name, fn, args, options, compiled, compiler_options)
