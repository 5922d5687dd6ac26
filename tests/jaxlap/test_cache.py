"""The CLI's caches: where JAX's persistent compilation cache lives, and the saved traces of `jaxlap._traced`."""

import pickle
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.experimental import serialize_executable

import jaxlap
from jaxlap import _traced
from jaxlap.cli import cache_dir


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("JAXLAP_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_dir().parent == Path.home() / ".cache" / "jaxlap"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir().parent == tmp_path / "xdg" / "jaxlap"
    monkeypatch.setenv("JAXLAP_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir().parent == tmp_path / "mine"
    assert cache_dir().name.startswith("jaxlib-")  # one subfolder per jaxlib version and host CPU
    monkeypatch.setenv("JAXLAP_CACHE_DIR", "")
    assert cache_dir() is None  # an empty value turns the cache off


# --- Saved traces (`jaxlap._traced`): a new process loads the lowered lap instead of tracing it ---


@pytest.fixture(scope="module")
def car_and_track():
    return jaxlap.load_vehicle(jaxlap.examples.vehicle), jaxlap.load_track(jaxlap.examples.track, mesh_size=5.0)


@pytest.fixture
def trace_folder(tmp_path, monkeypatch):
    """A fresh folder of saved traces, and an empty in-process table (as in a new process)."""
    monkeypatch.setattr(_traced, "_loaded", {})
    _traced.set_folder(tmp_path)
    yield tmp_path
    _traced.set_folder(None)


def _assert_same_lap(a, b):
    assert a.solution.status == b.solution.status
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_saved_lap_loads_without_tracing_and_equals_the_compiled_one(car_and_track, trace_folder, monkeypatch):
    car, track = car_and_track
    _traced.set_folder(None)
    compiled = jaxlap.solve(car, track, friction="workbook")
    _traced.set_folder(trace_folder)
    first = jaxlap.solve(car, track, friction="workbook")  # traces, saves and runs the saved lap
    (entry,) = trace_folder.glob("lap-*.pkl")
    _assert_same_lap(first, compiled)

    def no_tracing(*args):
        raise AssertionError("the saved lap was traced again")

    def no_compiling(*args):
        raise AssertionError("the saved lap's lowering was compiled again")

    monkeypatch.setattr(_traced, "_loaded", {})
    monkeypatch.setattr(_traced, "_export", no_tracing)
    with monkeypatch.context() as m:  # the saved executable: no tracing, lowering or compiling
        m.setattr(_traced, "_compile", no_compiling)
        _assert_same_lap(jaxlap.solve(car, track, friction="workbook"), compiled)
    # An executable this jaxlib cannot load: the saved lowering is compiled instead, still without tracing.
    saved = pickle.loads(entry.read_bytes())
    entry.write_bytes(pickle.dumps({**saved, "executable": (b"not an executable", *saved["executable"][1:])}))
    monkeypatch.setattr(_traced, "_loaded", {})
    _assert_same_lap(jaxlap.solve(car, track, friction="workbook"), compiled)


def test_saved_traces_are_keyed_by_options_shapes_and_static_leaves():
    x, y = np.zeros(3), np.zeros(4)
    base = _traced._key("f", (1,), [x], None)
    assert base == _traced._key("f", (1,), [np.ones(3)], None)  # values do not enter the key
    assert len({base, _traced._key("f", (2,), [x], None), _traced._key("f", (1,), [y], None),
                _traced._key("f", (1,), [x], "RWD"), _traced._key("g", (1,), [x], None)}) == 5  # fmt: skip
    assert _traced._key("f", (1,), [x], (np.sin,)) is not None  # a ufunc prints without its address
    assert _traced._key("f", (1,), [x], (lambda car: car,)) is None  # a function's address: never saved


def test_a_sweep_over_a_built_in_derived_axis_can_be_saved(car_and_track):
    """`aero_efficiency` and `cl_area` are applied by setters in the sweep's static context; they print their
    names, so the CLI's `jaxlap sweep --param aero_efficiency=...` is saved like any other sweep."""
    car, track = car_and_track

    def key(setter):
        context = jaxlap._sweep.lap_context(car, track, sectors=False, setters=(("axis", setter),))
        dynamic, static = eqx.partition((context,), eqx.is_array)
        return _traced._key("sweep_chunk", (), jax.tree.leaves(dynamic), static)

    for name, (setter, _, _) in jaxlap._sweep.DERIVED_AXES.items():
        assert key(setter) is not None, name
        assert key(setter) == key(jaxlap._sweep.DERIVED_AXES[name][0])
    assert key(jaxlap._sweep.DERIVED_AXES["cl_area"][0]) != key(jaxlap._sweep.DERIVED_AXES["aero_efficiency"][0])
    assert key(lambda car, value: car) is None  # a user's function: its address, never saved


def test_an_unreadable_saved_trace_is_traced_again_and_rewritten(trace_folder, monkeypatch):
    def double(x):
        return {"twice": x * 2}

    assert float(_traced.call("double", double, (np.float64(3.0),), (), None, None)["twice"]) == 6.0
    (entry,) = trace_folder.glob("double-*.pkl")
    entry.write_bytes(b"not a saved trace")
    monkeypatch.setattr(_traced, "_loaded", {})
    assert float(_traced.call("double", double, (np.float64(4.0),), (), None, None)["twice"]) == 8.0
    assert pickle.loads(entry.read_bytes())["exported"]
    stale = trace_folder / "double-0123456789ab-0123.pkl"  # saved by another version of the code
    stale.write_bytes(b"")
    _traced.call("triple", lambda x: x * 3, (np.float64(1.0),), (), None, None)
    assert not stale.exists() and entry.exists()


def test_traced_inputs_use_the_compiled_function(trace_folder):
    calls = []

    def compiled(x):
        calls.append("compiled")
        return x * 2

    out = jax.jit(lambda x: _traced.call("double", lambda x: x * 2, (x,), (), compiled, None))(3.0)
    assert float(out) == 6.0 and calls == ["compiled"] and not list(trace_folder.iterdir())


def test_a_trace_saved_after_a_compilation_cache_hit_loads_and_runs(trace_folder, monkeypatch):
    """XLA:CPU serialises an executable that JAX loaded from its persistent compilation cache (which the tests
    share, `tests/conftest.py`) without its kernels' code: the copy loads and fails on its first call. Such a copy
    is not saved, and an entry holding one is traced again."""
    assert jax.config.jax_compilation_cache_dir  # the suite's cache

    def wave(x):
        return {"y": jnp.sum(jnp.sin(jnp.arange(64.0) * x) * jnp.cumsum(jnp.arange(64.0)))}

    x = np.float64(0.7)
    want = float(jax.jit(wave)(x)["y"])

    def call_afresh():
        """As in a new process: nothing traced or compiled in memory; compilations may hit the persistent cache."""
        monkeypatch.setattr(_traced, "_loaded", {})
        jax.clear_caches()
        return float(_traced.call("wave", wave, (x,), (), None, None)["y"])

    assert call_afresh() == want  # compiled (and written to the compilation cache), saved
    (entry,) = trace_folder.glob("wave-*.pkl")
    entry.unlink()
    assert call_afresh() == want  # traced again, compiled from the compilation cache, saved
    assert pickle.loads(entry.read_bytes())["executable"] is None  # its serialised copy did not run
    assert call_afresh() == want  # the saved lowering, compiled

    # An entry saved without that check (as before it): the executable loads but does not run, so it is traced
    # again and rewritten.
    entry.unlink()
    with monkeypatch.context() as m:
        m.setattr(_traced, "_serialised_executable", lambda compiled, leaves: serialize_executable.serialize(compiled))
        assert call_afresh() == want
    assert pickle.loads(entry.read_bytes())["executable"] is not None
    assert call_afresh() == want
    assert pickle.loads(entry.read_bytes())["executable"] is None
