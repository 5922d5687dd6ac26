"""The parameter table: every number of a `jaxlap.Car`, with its SI unit, range, workbook row and help.

This is the one place that says what a parameter is. The workbook reader and the templates take their rows and
units from it, `with_params`, `params`, `--set` and the compiled lap take their range checks from it, and the
sensitivity reports take their typical steps from it.
"""

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

import tyre

# Workbook unit strings (normalised: lower case, no spaces, "^"/"²"/"³"/"·" removed) to SI factors, per kind of
# quantity. The first unit of each kind is the one written in new workbooks unless a row says otherwise.
SHEET_UNITS: dict[str, dict[str, float]] = {
    "-": {"-": 1.0},
    "mass": {"kg": 1.0},
    "percent": {"%": 0.01, "-": 1.0},
    "length": {"mm": 1e-3, "cm": 1e-2, "m": 1.0},
    "area": {"m2": 1.0},
    "density": {"kg/m3": 1.0},
    "1/N": {"1/n": 1.0},
    "stiffness": {"n/deg": 180.0 / math.pi, "n/rad": 1.0},
    "roll stiffness": {"nm/deg": 180.0 / math.pi, "n*m/deg": 180.0 / math.pi, "nm/rad": 1.0, "n*m/rad": 1.0},
    "angle": {"deg": math.pi / 180.0, "rad": 1.0},
    "angle ratio": {"deg/deg": 1.0, "rad/rad": 1.0, "-": 1.0},
    "pressure": {"kpa": 1e3, "pa": 1.0, "bar": 1e5, "psi": 6894.757293168361},
    "energy": {"j/kg": 1.0, "kj/kg": 1e3, "mj/kg": 1e6},
    "time": {"s": 1.0, "ms": 1e-3},
}


def unit_key(unit) -> str:
    """Normalised unit string ('' for an empty cell)."""
    text = "" if unit is None else str(unit).lower()
    return text.replace(" ", "").replace("^", "").replace("²", "2").replace("³", "3").replace("·", "")


@dataclass(frozen=True)
class Range:
    """An allowed interval; None is unbounded. `open_low`/`open_high` exclude the end point; `why` says what the
    bound stands for, where that is not plain (shown after the range)."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    why: str = ""

    def contains(self, x, xp=np):
        """Element-wise test (NumPy or `jax.numpy` as `xp`), finite values only."""
        ok = xp.isfinite(x)
        if self.low is not None:
            ok = ok & ((x > self.low) if self.open_low else (x >= self.low))
        if self.high is not None:
            ok = ok & ((x < self.high) if self.open_high else (x <= self.high))
        return ok

    def in_unit(self, factor: float) -> "Range":
        """The range in a unit of `factor` SI units each (a bound of 0.2 rad is 11.46 deg for factor pi / 180)."""
        low, high = (None if b is None else b / factor for b in (self.low, self.high))
        return Range(low, high, self.open_low, self.open_high, self.why)

    def describe(self, unit: str = "") -> str:
        """E.g. '> 0 kg', 'within 0..1', 'within (0, 1]', 'a finite number', with `why` in brackets."""
        return self._interval(unit) + (f" ({self.why})" if self.why else "")

    def _interval(self, unit: str) -> str:
        u = f" {unit}" if unit and unit != "-" else ""
        if self.low is None and self.high is None:
            return "a finite number" + (f" in{u}" if u else "")
        if self.high is None:
            return f"{'>' if self.open_low else '>='} {self.low:g}{u}"
        if self.low is None:
            return f"{'<' if self.open_high else '<='} {self.high:g}{u}"
        left, right = "(" if self.open_low else "[", ")" if self.open_high else "]"
        if not self.open_low and not self.open_high:
            return f"within {self.low:g}..{self.high:g}{u}"
        return f"within {left}{self.low:g}, {self.high:g}{right}{u}"


ANY = Range()
POSITIVE = Range(0.0, open_low=True)
NON_NEGATIVE = Range(0.0)
RESISTANCE = Range(high=0.0, why="OpenLAP's signs: a resistance is negative; a positive one drives the car")
FRACTION = Range(0.0, 1.0)
EFFICIENCY = Range(0.0, 1.0, open_low=True)
#: A friction multiplier (the grip factors, a track's grip factors): `tyre.scale_grip`'s range, so 75 typed for 75 %
#: is an error.
MULTIPLIER = Range(0.0, tyre.GRIP_SCALE_MAX, open_low=True, why="a multiplier: 0.75 for 75 %")
#: Roll stiffness of one axle, N*m/rad: about 17 to 17,000 N*m/deg (FSAE 200-1000, a GT car a few thousand).
ROLL_STIFFNESS_USUAL = Range(1e3, 1e6)
#: Lift coefficients of race cars: up to about -5 (downforce, OpenLAP's sign) and at most a little lift; a CL of +3
#: is downforce typed with the wrong sign.
CL_USUAL = Range(-8.0, 0.5, why="check the sign: negative CL is downforce (OpenLAP's sign)")
#: Static camber, rad: within ±11.5 deg (more is degrees typed for radians), and usually within ±5.7 deg (FSAE runs
#: 0.5-3.5 deg).
CAMBER = Range(-0.2, 0.2, why="SI radians: -2 deg is -0.0349 rad")
CAMBER_USUAL = Range(-0.1, 0.1, why="race cars run 0.5-4 deg of static camber; the value is in radians")
#: A tyre's inflation pressure, Pa: the span of the tyre models' pressures (`tyre.PRESSURE_SPAN`).
TYRE_PRESSURE = Range(*tyre.PRESSURE_SPAN, why="10 to 1000 kPa: 83 kPa is 83000")
#: Where a parameter changes the lap time: always, never (reports and the straight-line test only), only through
#: the four-wheel model when the lap uses the tyre models' friction, or only when it uses the workbook's.
Effect = Literal["lap", "none", "tyre model", "workbook friction"]


@dataclass(frozen=True)
class Parameter:
    """One canonical parameter.

    Attributes:
      name: Canonical name, the `jaxlap.Car` attribute that holds it.
      unit: SI unit of the value.
      range: Allowed values (for vectors: every element).
      help: One line for people.
      category: Group in workbooks and reports.
      typical_step: A typical setup change, in `unit` (what sensitivity reports multiply gradients by).
      effect: "lap", "none", "tyre model" or "workbook friction" (see `Effect`).
      row: Description of the vehicle workbook's ``Info`` row, or "" for a parameter not read from it.
      kind: Key of `SHEET_UNITS` for the row's units.
      sheet_unit: Unit written in new workbooks.
      default: SI value when the row is absent; None = required.
      aliases: Other accepted row descriptions.
      vector: True for vector parameters (gears, torque curve).
      openlap_row: True for OpenLAP's own ``Info`` rows (written first, in OpenLAP's order), False for jaxlap's
        four-wheel rows (written after the gear ratios).
      usual: The span of real race cars, from FSAE to F1 (a closed range), outside which a value is most likely a
        unit mistake (1800 m of wheelbase): the workbook reader warns; None where no span says so.
      keeps_sign: True where the sign is the physics (CL's downforce, a load sensitivity's fall of mu), so a
        default optimisation box keeps today's sign.
    """

    name: str
    unit: str
    range: Range
    help: str
    category: str
    typical_step: float
    effect: Effect = "lap"
    row: str = ""
    kind: str = "-"
    sheet_unit: str = "-"
    default: float | None = None
    aliases: tuple[str, ...] = ()
    vector: bool = False
    openlap_row: bool = True
    usual: Range | None = None
    keeps_sign: bool = False

    @property
    def sheet_factor(self) -> float:
        """Factor from the SI value to the value in `sheet_unit`."""
        return 1.0 / SHEET_UNITS[self.kind][unit_key(self.sheet_unit)]

    def expected(self) -> str:
        """The allowed range in words, e.g. '> 0 kg'."""
        return self.range.describe(self.unit)


DEG = math.pi / 180.0
_P = Parameter
#: The table, in workbook order. Rows after the OpenLAP ones are jaxlap's four-wheel (chassis and tyre) rows;
#: an OpenLAP workbook without them gets their defaults, which matter only when the car has tyre models.
PARAMETERS: tuple[Parameter, ...] = (
    _P("mass", "kg", POSITIVE, "Car with driver and fluids.", "Inertia", 5.0,
       row="Total Mass", kind="mass", sheet_unit="kg", aliases=("Mass", "Vehicle Mass"), usual=Range(50.0, 3000.0)),
    _P("front_mass_fraction", "-", FRACTION, "Share of the static weight on the front axle.", "Inertia", 0.01,
       row="Front Mass Distribution", kind="percent", sheet_unit="%",
       aliases=("Front Weight Distribution", "Weight Distribution Front"), usual=Range(0.2, 0.8)),
    _P("wheelbase", "m", POSITIVE, "Front to rear axle distance (the point mass uses it for steering only).",
       "Dimensions", 0.02, "tyre model", row="Wheelbase", kind="length", sheet_unit="mm", usual=Range(0.5, 5.0)),
    _P("steering_rack_ratio", "-", POSITIVE, "Steering-wheel angle per road-wheel angle.", "Steering", 0.5,
       "none", row="Steering Rack Ratio", aliases=("Steering Ratio",)),
    _P("cl", "-", ANY, "Lift coefficient; negative means downforce.", "Aerodynamics", 0.1,
       row="Lift Coefficient CL", aliases=("Lift Coefficient", "CL"), keeps_sign=True, usual=CL_USUAL),
    _P("cd", "-", RESISTANCE, "Drag coefficient; negative (drag opposes motion).", "Aerodynamics", 0.05,
       row="Drag Coefficient CD", aliases=("Drag Coefficient", "CD")),
    _P("cl_scale", "-", ANY, "Scales CL; 1 leaves it unchanged.", "Aerodynamics", 0.05,
       row="CL Scale Multiplier", default=1.0),
    _P("cd_scale", "-", ANY, "Scales CD; 1 leaves it unchanged.", "Aerodynamics", 0.05,
       row="CD Scale Multiplier", default=1.0),
    _P("front_aero_fraction", "-", FRACTION, "Share of the downforce on the front axle.", "Aerodynamics", 0.02,
       row="Front Aero Distribution", kind="percent", sheet_unit="%", usual=Range(0.1, 0.9)),
    _P("frontal_area", "m^2", POSITIVE, "Reference area of CL and CD.", "Aerodynamics", 0.05,
       row="Frontal Area", kind="area", sheet_unit="m2", usual=Range(0.2, 5.0)),
    _P("air_density", "kg/m^3", POSITIVE, "About 1.225 at sea level and 15 degC.", "Aerodynamics", 0.02,
       row="Air Density", kind="density", sheet_unit="kg/m3", usual=Range(0.5, 1.5)),
    _P("brake_disc_diameter", "m", POSITIVE, "Same on every corner; brake pressure channel only.", "Brakes", 0.01,
       "none", row="Disc Outer Diameter", kind="length", sheet_unit="mm", default=0.25),
    _P("brake_pad_height", "m", POSITIVE, "Radial pad height; brake pressure channel only.", "Brakes", 0.005,
       "none", row="Pad Height", kind="length", sheet_unit="mm", default=0.04),
    _P("brake_pad_mu", "-", POSITIVE, "Pad on disc, typically 0.4-0.5.", "Brakes", 0.05,
       "none", row="Pad Friction Coefficient", default=0.45),
    _P("brake_pistons", "-", POSITIVE, "Pistons per calliper.", "Brakes", 2.0,
       "none", row="Caliper Number of Pistons", default=6.0, aliases=("Calliper Number of Pistons",)),
    _P("brake_piston_diameter", "m", POSITIVE, "Same for every piston.", "Brakes", 0.002,
       "none", row="Caliper Piston Diameter", kind="length", sheet_unit="mm", default=0.04,
       aliases=("Calliper Piston Diameter",)),
    _P("master_cylinder_diameter", "m", POSITIVE, "Same front and rear.", "Brakes", 0.002,
       "none", row="Master Cylinder Piston Diameter", kind="length", sheet_unit="mm", default=0.025,
       aliases=("Master Cylinder Diameter",)),
    _P("pedal_ratio", "-", POSITIVE, "Foot lever arm over master-cylinder lever arm.", "Brakes", 0.2,
       "none", row="Pedal Ratio", default=4.0),
    _P("grip_factor", "-", MULTIPLIER, "Scales the lap's friction coefficients and sensitivities.", "Tyres", 0.02,
       row="Grip Factor Multiplier", default=1.0),
    _P("tyre_radius", "m", POSITIVE, "Loaded rolling radius, all four tyres.", "Tyres", 0.005,
       row="Tyre Radius", kind="length", sheet_unit="mm", aliases=("Tire Radius", "Wheel Radius"),
       usual=Range(0.1, 0.6)),
    _P("rolling_resistance", "-", RESISTANCE, "Negative; about -0.01 for racing slicks.", "Tyres", 0.002,
       row="Rolling Resistance", aliases=("Rolling Resistance Coefficient",)),
    _P("mu_x", "-", POSITIVE, "Peak braking/traction mu at the rated load.", "Tyres", 0.05,
       "workbook friction", row="Longitudinal Friction Coefficient"),
    _P("mu_x_load_rating", "kg", POSITIVE, "Load per tyre (as a mass) where mu_x holds.", "Tyres", 10.0,
       "workbook friction", row="Longitudinal Friction Load Rating", kind="mass", sheet_unit="kg"),
    _P("mu_x_sensitivity", "1/N", ANY, "Drop of mu_x per N above the rated load; positive.", "Tyres", 2e-5,
       "workbook friction", row="Longitudinal Friction Sensitivity", kind="1/N", sheet_unit="1/N", keeps_sign=True),
    _P("mu_y", "-", POSITIVE, "Peak cornering mu at the rated load.", "Tyres", 0.05,
       "workbook friction", row="Lateral Friction Coefficient"),
    _P("mu_y_load_rating", "kg", POSITIVE, "Load per tyre (as a mass) where mu_y holds.", "Tyres", 10.0,
       "workbook friction", row="Lateral Friction Load Rating", kind="mass", sheet_unit="kg"),
    _P("mu_y_sensitivity", "1/N", ANY, "Drop of mu_y per N above the rated load; positive.", "Tyres", 2e-5,
       "workbook friction", row="Lateral Friction Sensitivity", kind="1/N", sheet_unit="1/N", keeps_sign=True),
    _P("front_cornering_stiffness", "N/rad", POSITIVE, "Per tyre; steering channels only.", "Tyres", 50 / DEG,
       "none", row="Front Cornering Stiffness", kind="stiffness", sheet_unit="N/deg", default=900.0 / DEG),
    _P("rear_cornering_stiffness", "N/rad", POSITIVE, "Per tyre; steering channels only.", "Tyres", 50 / DEG,
       "none", row="Rear Cornering Stiffness", kind="stiffness", sheet_unit="N/deg", default=900.0 / DEG),
    _P("power_factor", "-", POSITIVE, "Scales engine force; 1 leaves it unchanged.", "Engine", 0.02,
       row="Power Factor Multiplier", default=1.0),
    _P("thermal_efficiency", "-", EFFICIENCY, "Fuel energy to work, 0..1; fuel channels only.", "Engine", 0.01,
       "none", row="Thermal Efficiency", default=0.3),
    _P("fuel_lhv", "J/kg", POSITIVE, "About 4.4e7 for petrol; fuel channels only.", "Engine", 1e6,
       "none", row="Fuel Lower Heating Value", kind="energy", sheet_unit="J/kg", default=4.72e7,
       aliases=("Fuel LHV",)),
    _P("shift_time", "s", NON_NEGATIVE, "Straight-line test only; the lap shifts instantly.", "Transmission",
       0.01, "none", row="Gear Shift Time", kind="time", sheet_unit="s", default=0.01, aliases=("Shift Time",)),
    _P("primary_efficiency", "-", EFFICIENCY, "0..1; about 0.98 for spur gears.", "Transmission", 0.01,
       row="Primary Gear Efficiency"),
    _P("final_efficiency", "-", EFFICIENCY, "0..1; about 0.95 for a chain.", "Transmission", 0.01,
       row="Final Gear Efficiency", aliases=("Final Drive Efficiency",)),
    _P("gearbox_efficiency", "-", EFFICIENCY, "0..1; about 0.97.", "Transmission", 0.01,
       row="Gearbox Efficiency"),
    _P("primary_drive", "-", POSITIVE, "Crankshaft to gearbox input shaft.", "Transmission", 0.05,
       row="Primary Gear Reduction", aliases=("Primary Reduction",)),
    _P("final_drive", "-", POSITIVE, "Gearbox output to wheels.", "Transmission", 0.1,
       row="Final Gear Reduction", aliases=("Final Drive Ratio", "Final Drive")),
    _P("gear_ratios", "-", POSITIVE, "Gearbox ratios, first gear first (rows '1st Gear Ratio', ...).",
       "Transmission", 0.05, vector=True),
    _P("engine_speed", "rad/s", POSITIVE, "Torque-curve engine speeds, strictly increasing (sheet 'Torque "
       "Curve', rpm).", "Engine", 100 * 2 * math.pi / 60, vector=True),
    _P("engine_torque", "N*m", NON_NEGATIVE, "Full-load torque at each engine speed (sheet 'Torque Curve').",
       "Engine", 2.0, vector=True),
    # Four-wheel (chassis and tyre) rows: used by the yaw-moment model and the tyre-based lap.
    _P("cg_height", "m", POSITIVE, "Centre of gravity height above the ground.", "Chassis", 0.01,
       "tyre model", row="CG Height", kind="length", sheet_unit="mm", default=0.3,
       aliases=("Centre of Gravity Height", "Center of Gravity Height", "CoG Height"), openlap_row=False,
       usual=Range(0.05, 1.5)),
    _P("track_front", "m", POSITIVE, "Front track width, tyre centre to tyre centre.", "Chassis", 0.02,
       "tyre model", row="Front Track Width", kind="length", sheet_unit="mm", default=1.2,
       aliases=("Front Track",), openlap_row=False, usual=Range(0.5, 2.5)),
    _P("track_rear", "m", POSITIVE, "Rear track width, tyre centre to tyre centre.", "Chassis", 0.02,
       "tyre model", row="Rear Track Width", kind="length", sheet_unit="mm", default=1.2,
       aliases=("Rear Track",), openlap_row=False, usual=Range(0.5, 2.5)),
    _P("roll_stiffness_front", "N*m/rad", POSITIVE, "Front roll stiffness (springs and anti-roll bar).",
       "Chassis", 20 / DEG, "tyre model", row="Front Roll Stiffness", kind="roll stiffness",
       sheet_unit="Nm/deg", default=300.0 / DEG, openlap_row=False, usual=ROLL_STIFFNESS_USUAL),
    _P("roll_stiffness_rear", "N*m/rad", POSITIVE, "Rear roll stiffness (springs and anti-roll bar).",
       "Chassis", 20 / DEG, "tyre model", row="Rear Roll Stiffness", kind="roll stiffness",
       sheet_unit="Nm/deg", default=300.0 / DEG, openlap_row=False, usual=ROLL_STIFFNESS_USUAL),
    _P("roll_centre_front", "m", ANY, "Front roll centre height above the ground; 0 = none.", "Chassis", 0.01,
       "tyre model", row="Front Roll Centre Height", kind="length", sheet_unit="mm", default=0.0,
       aliases=("Front Roll Center Height",), openlap_row=False),
    _P("roll_centre_rear", "m", ANY, "Rear roll centre height above the ground; 0 = none.", "Chassis", 0.01,
       "tyre model", row="Rear Roll Centre Height", kind="length", sheet_unit="mm", default=0.0,
       aliases=("Rear Roll Center Height",), openlap_row=False),
    _P("tyre_pressure_front", "Pa", TYRE_PRESSURE, "Inflation pressure of the front tyres.", "Tyres", 6894.757,
       "tyre model", row="Front Tyre Pressure", kind="pressure", sheet_unit="kPa", default=83e3,
       aliases=("Front Tire Pressure",), openlap_row=False),
    _P("tyre_pressure_rear", "Pa", TYRE_PRESSURE, "Inflation pressure of the rear tyres.", "Tyres", 6894.757,
       "tyre model", row="Rear Tyre Pressure", kind="pressure", sheet_unit="kPa", default=83e3,
       aliases=("Rear Tire Pressure",), openlap_row=False),
    _P("camber_front", "rad", CAMBER, "Front static camber; negative = top of the wheel inward.",
       "Tyres", 0.25 * DEG, "tyre model", row="Front Static Camber", kind="angle", sheet_unit="deg",
       default=0.0, aliases=("Front Camber",), openlap_row=False, usual=CAMBER_USUAL),
    _P("camber_rear", "rad", CAMBER, "Rear static camber; negative = top of the wheel inward.",
       "Tyres", 0.25 * DEG, "tyre model", row="Rear Static Camber", kind="angle", sheet_unit="deg",
       default=0.0, aliases=("Rear Camber",), openlap_row=False, usual=CAMBER_USUAL),
    _P("camber_gain_front", "rad/rad", Range(-5.0, 5.0), "Front camber change per unit body roll.", "Tyres",
       0.05, "tyre model", row="Front Camber Gain", kind="angle ratio", sheet_unit="deg/deg", default=0.0,
       openlap_row=False),
    _P("camber_gain_rear", "rad/rad", Range(-5.0, 5.0), "Rear camber change per unit body roll.", "Tyres",
       0.05, "tyre model", row="Rear Camber Gain", kind="angle ratio", sheet_unit="deg/deg", default=0.0,
       openlap_row=False),
    _P("tyre_grip_factor", "-", MULTIPLIER, "Scales the tyre-model data (rig belt to road), 0.75 typical.",
       "Tyres", 0.02, "tyre model", row="Tyre Grip Factor", default=1.0, aliases=("Tire Grip Factor",),
       openlap_row=False),
)  # fmt: skip

PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
#: Names that set a front and rear pair of parameters to one value (as `tyre.NAME` sets a coefficient of both
#: tyre models), each with its entry (also a workbook row, read instead of the pair's rows) and the pair it sets.
AXLE_PAIRS: dict[str, tuple[Parameter, tuple[str, str]]] = {
    "tyre_pressure": (
        _P("tyre_pressure", "Pa", TYRE_PRESSURE, "Inflation pressure of all four tyres.", "Tyres", 6894.757,
           "tyre model", row="Tyre Pressure", kind="pressure", sheet_unit="kPa", aliases=("Tire Pressure",),
           openlap_row=False),
        ("tyre_pressure_front", "tyre_pressure_rear"),
    ),
}  # fmt: skip
VECTOR_PARAMETERS: tuple[str, ...] = tuple(p.name for p in PARAMETERS if p.vector)
TABLE: dict[str, Parameter] = {p.name: p for p in PARAMETERS}
