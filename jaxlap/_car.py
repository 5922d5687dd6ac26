"""The full car: the point-mass vehicle plus what only reports need (names, unknown workbook rows)."""

import equinox as eqx

import solver


class Car(eqx.Module):
    """A car as read from an OpenLAP vehicle workbook.

    Attributes:
      vehicle: The physics, a `solver.Vehicle` (every number a leaf, SI units).
      name: Car name (static).
      type: Car type, e.g. "Open Wheel" (static).
      extra_rows: Workbook rows the reader did not recognise, kept as (description, value, unit) tuples (static).
      source: Where the car came from, e.g. the workbook path (static).
    """

    vehicle: solver.Vehicle
    name: str = eqx.field(static=True, default="car")
    type: str = eqx.field(static=True, default="")
    extra_rows: tuple[tuple[str, str, str], ...] = eqx.field(static=True, default=())
    source: str = eqx.field(static=True, default="")
