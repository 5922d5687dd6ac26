"""Where the CLI keeps JAX's persistent compilation cache."""

from pathlib import Path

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
