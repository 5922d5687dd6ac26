"""Runs the open-track test of `test_passes_jvp.py` (the derivative rule against plain AD through the scans) in a
fresh process.

Its plain-AD compilations are the largest of the suite; in a process of their own they do not add to the main
process's memory mappings (see `release_compiled_code` in `tests/conftest.py`). The same comparison on the
1825-point reference lap runs with the slow tests (`-m slow`), to keep the default suite under 15 minutes.
"""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_rule_equals_plain_ad_in_its_own_process():
    command = [sys.executable, "-m", "pytest", "-q", "-m", "slow", "-p", "no:cacheprovider"]
    result = subprocess.run(
        [*command, "tests/solver/test_passes_jvp.py::test_rule_equals_plain_ad_open_track"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=os.environ,
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "1 passed" in result.stdout
