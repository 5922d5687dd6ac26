"""Test configuration: float64 everywhere, and the location of the shared reference data."""

import atexit
import gc
import os
import shutil
import tempfile
from pathlib import Path

import sensitivity  # starts no JAX backend, so the flags below still apply

# Most of the suite's time is XLA compiling small programs once each, so every compilation gets the options of a
# one-point call (`sensitivity.ONE_POINT_COMPILER_OPTIONS`: XLA:CPU's older loop emitters), the fastest to compile
# of the settings that compute every tangent correctly (benchmarks/README.md, "One-point compilation"). Results
# agree with XLA's defaults to round-off (no fast math either way; vectorised sums may add in another order, the
# last bit of a gradient moves). Set before JAX starts its CPU backend, after any flags given in the environment.
_FLAGS = " ".join(f"--{name}={str(value).lower()}" for name, value in sensitivity.ONE_POINT_COMPILER_OPTIONS.items())
os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_FLAGS}".strip()

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
# JAX's persistent compilation cache, in a temporary folder that every process of the run shares (pytest-xdist's
# workers and the tests' own subprocesses inherit `JAXLAP_TEST_CACHE`) and that the process which made it removes at
# exit; `JAXLAP_TEST_CACHE=/folder` keeps one between runs. `release_compiled_code` below empties JAX's in-memory
# caches after every module, so without it each module, and each worker, compiled again what another had compiled
# already. Every compilation is kept, however short: loading one is faster than compiling it (on a 2-core AMD EPYC
# the suite took 275-297 s so, 298-303 s with a threshold of 0.1 s; benchmarks/README.md). The CLI commands that
# tests run in this process use this cache and not theirs (`JAXLAP_CACHE_DIR=""` also keeps `jaxlap._traced` from
# saving traced laps).
if not os.environ.get("JAXLAP_TEST_CACHE"):
    os.environ["JAXLAP_TEST_CACHE"] = tempfile.mkdtemp(prefix="jaxlap-test-cache-")
    atexit.register(shutil.rmtree, os.environ["JAXLAP_TEST_CACHE"], ignore_errors=True)
jax.config.update("jax_compilation_cache_dir", os.environ["JAXLAP_TEST_CACHE"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
os.environ["JAXLAP_CACHE_DIR"] = ""

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True, scope="module")
def release_compiled_code():
    """Drop every compiled function after each test module (modules share theirs through fixtures).

    Each compiled XLA:CPU executable holds hundreds to thousands of memory mappings (a lap-time gradient about
    2,000), and a process may have 65,530 (`vm.max_map_count`): a whole suite in one process that kept them all
    ran out and crashed inside jaxlib, wherever it happened to be compiling.
    """
    yield
    jax.clear_caches()
    gc.collect()


def shared_dir() -> Path | None:
    """The shared reference folder (``$JAXLAP_SHARED`` or ``../shared`` beside the checkout), if present."""
    candidate = Path(os.environ.get("JAXLAP_SHARED", REPO.parent / "shared"))
    return candidate if candidate.is_dir() else None


@pytest.fixture(scope="session")
def shared() -> Path:
    """Path of the shared reference folder; skips the test when it is absent, and fails it in CI (`CI=true`),
    where the OpenLAP and MFeval comparisons are the proof of correctness and must run."""
    path = shared_dir()
    if path is None:
        message = "shared reference data not found (set JAXLAP_SHARED or place it at ../shared)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true: {message}")
        pytest.skip(message)
    return path
