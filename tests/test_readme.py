"""The README's examples run as written: ```pycon blocks are doctests (what they print is checked), and every
self-contained ```python block on the bundled example files runs."""

import doctest
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()

DOCTESTS = re.findall(r"```pycon\n(.*?)```", README, re.S)
BLOCKS = [b for b in re.findall(r"```python\n(.*?)```", README, re.S) if "examples." in b]


def test_readme_has_checked_examples():
    assert DOCTESTS, "the README's API examples are ```pycon doctests"


@pytest.mark.parametrize("text", DOCTESTS, ids=lambda b: b.splitlines()[0][4:44])
def test_readme_doctest(text, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    test = doctest.DocTestParser().get_doctest(text, {}, "README.md", "README.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test, out=print)
    assert runner.failures == 0 and runner.tries > 0


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.splitlines()[1][:40])
def test_readme_example_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
