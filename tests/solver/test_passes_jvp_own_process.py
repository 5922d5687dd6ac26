"""Runs `test_passes_jvp.py` (the derivative rule against plain AD through the scans) in a fresh process.

Its plain-AD compilations are the largest of the suite, and a long pytest process once crashed inside jaxlib
while compiling them; in a process of their own they pass reliably.
"""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_rule_equals_plain_ad_in_its_own_process():
    command = [sys.executable, "-m", "pytest", "-q", "-m", "slow", "-p", "no:cacheprovider"]
    result = subprocess.run(
        [*command, "tests/solver/test_passes_jvp.py"], cwd=REPO, capture_output=True, text=True, env=os.environ
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "2 passed" in result.stdout
