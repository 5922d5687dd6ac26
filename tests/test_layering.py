"""The package layering: dependencies point into `jaxlap` only (style.md §2.1)."""

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("jaxlap", "tyre", "ymd", "solver", "sensitivity")
ALLOWED = {
    "tyre": set(),
    "ymd": {"tyre"},
    "solver": set(),
    "sensitivity": set(),
    "jaxlap": {"tyre", "ymd", "solver", "sensitivity"},
}


def imported_packages(package: str) -> set[str]:
    found = set()
    for path in (REPO / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return (found & set(PACKAGES)) - {package}


def test_import_graph():
    for package in PACKAGES:
        assert imported_packages(package) <= ALLOWED[package], package


def test_solver_alone_loads_no_other_engine():
    code = "import sys, solver; print(sorted(m for m in ('tyre', 'ymd', 'jaxlap') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
