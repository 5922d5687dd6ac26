"""The README's self-contained Python examples (those on the bundled example files) run as written."""

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

BLOCKS = [b for b in re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S) if "examples." in b]


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.splitlines()[1][:40])
def test_readme_example_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert "tyre" in namespace or "jaxlap" in namespace
