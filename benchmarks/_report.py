"""The benchmarks' flat result tables: printed one `name value` line each, and optionally saved as JSON."""

import json
from pathlib import Path


def print_and_save(results: dict, json_path: str | None, float_format: str = ".3f") -> None:
    """Print each entry of `results` (floats with `float_format`), and write them all to `json_path` if given."""
    width = max(map(len, results))
    for key, value in results.items():
        print(f"{key:{width}s} {value:{float_format}}" if isinstance(value, float) else f"{key:{width}s} {value}")
    if json_path:
        Path(json_path).write_text(json.dumps(results, indent=2))
