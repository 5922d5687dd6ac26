"""Workbook cell parsing shared by the vehicle and track readers."""

import math


def finite_number(value, where: str, expected: str = "a number") -> float:
    """A workbook cell as a finite float, or a ValueError saying where and what was expected."""
    if isinstance(value, bool):
        raise ValueError(f"{where}: expected {expected}, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected {expected}, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{where}: expected {expected}, got {value!r}")
    return number
