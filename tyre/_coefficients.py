"""The Magic Formula coefficient table: every coefficient the equations read, its .tir section and default, and
the core coefficients that a file must give.

A coefficient gets a default only where the default switches its effect off (MFeval's reader defaults): the
scaling factors are 1, the load, camber, pressure and speed dependencies, the shifts, the curvature factors E, the
combined-slip weights (0 = no interaction), the moment coefficients (0 = no moment) and VERTICAL_STIFFNESS (0 = a
rigid tyre) are 0, Q_RE0 is 1, PKY4 is 2 (the MF 5.2 form of Kyα), LONGVL 16.7 m/s, VXLOW 1 m/s, INFLPRES = NOMPRES.
`REQUIRED` lists the coefficients without which the model is meaningless: a missing one is an error.
"""

from __future__ import annotations

import math

import numpy as np

# Magic Formula version of the equations by FITTYP (6, 21: MF 5.2 / PAC2002; 61, 62: MF 6.1 / 6.2).
FITTYP_VERSION = {6: 52, 21: 52, 61: 61, 62: 61}
FITTYP_LABEL = {6: "5.2", 21: "5.2", 61: "6.1", 62: "6.2"}  # the version a file declares
_BOTH, _V61, _V52 = (52, 61), (61,), (52,)


def _block(section: str, names: str, default: float = 0.0, versions: tuple[int, ...] = _BOTH):
    return {n: (section, default, versions) for n in names.split()}


# name -> (section, default, versions whose files should have it: a missing one is defaulted with a warning for
# those versions and silently for the others; the `REQUIRED` ones are never defaulted).
COEFFICIENTS: dict[str, tuple[str, float, tuple[int, ...]]] = {
    **_block("MODEL", "LONGVL", 16.7),
    **_block("MODEL", "VXLOW", 1.0),
    **_block("DIMENSION", "UNLOADED_RADIUS"),  # required
    **_block("VERTICAL", "FNOMIN"),  # required
    **_block("VERTICAL", "VERTICAL_STIFFNESS BREFF DREFF FREFF"),
    **_block("VERTICAL", "Q_RE0", 1.0, _V61),
    **_block("VERTICAL", "Q_V1 PFZ1", 0.0, _V61),
    **_block("VERTICAL_FORCE_RANGE", "FZMIN"),
    **_block("OPERATING_CONDITIONS", "NOMPRES INFLPRES", 0.0, _V61),
    **_block(
        "SCALING_COEFFICIENTS",
        "LFZO LCX LMUX LEX LKX LHX LVX LCY LMUY LEY LKY LHY LVY LTR LRES LXAL LYKA LVYKA LS LMX LVMX LMY",
        1.0,
    ),
    **_block("SCALING_COEFFICIENTS", "LKYC LKZC", 1.0, _V61),
    **_block("SCALING_COEFFICIENTS", "LGAX LGAY LGAZ", 1.0, _V52),
    **_block("SCALING_COEFFICIENTS", "LMUV", 0.0, ()),  # optional: 0 (no speed decay) is the standard value
    **_block(
        "LONGITUDINAL_COEFFICIENTS",
        "PCX1 PDX1 PDX2 PDX3 PEX1 PEX2 PEX3 PEX4 PKX1 PKX2 PKX3 PHX1 PHX2 PVX1 PVX2 RBX1 RBX2 RCX1 REX1 REX2 RHX1",
    ),
    **_block("LONGITUDINAL_COEFFICIENTS", "PPX1 PPX2 PPX3 PPX4 RBX3", 0.0, _V61),
    **_block(
        "LATERAL_COEFFICIENTS",
        "PCY1 PDY1 PDY2 PDY3 PEY1 PEY2 PEY3 PEY4 PKY1 PKY2 PKY3 PHY1 PHY2 PVY1 PVY2 "
        "PVY3 PVY4 RBY1 RBY2 RBY3 RCY1 REY1 REY2 RHY1 RHY2 RVY1 RVY2 RVY3 RVY4 RVY5 RVY6",
    ),
    **_block("LATERAL_COEFFICIENTS", "PEY5 PKY5 PKY6 PKY7 PPY1 PPY2 PPY3 PPY4 PPY5 RBY4", 0.0, _V61),
    **_block("LATERAL_COEFFICIENTS", "PKY4", 2.0, _V61),
    **_block("LATERAL_COEFFICIENTS", "PHY3", 0.0, _V52),
    **_block(
        "ALIGNING_COEFFICIENTS",
        "QBZ1 QBZ2 QBZ3 QBZ4 QBZ5 QBZ9 QBZ10 QCZ1 QDZ1 QDZ2 QDZ3 QDZ4 QDZ6 QDZ7 QDZ8 "
        "QDZ9 QEZ1 QEZ2 QEZ3 QEZ4 QEZ5 QHZ1 QHZ2 QHZ3 QHZ4 SSZ1 SSZ2 SSZ3 SSZ4",
    ),
    **_block("ALIGNING_COEFFICIENTS", "QDZ10 QDZ11 PPZ1 PPZ2", 0.0, _V61),
    **_block("OVERTURNING_COEFFICIENTS", "QSX1 QSX2 QSX3"),
    **_block(
        "OVERTURNING_COEFFICIENTS", "QSX4 QSX5 QSX6 QSX7 QSX8 QSX9 QSX10 QSX11 QSX12 QSX13 QSX14 PPMX1", 0.0, _V61
    ),
    **_block("ROLLING_COEFFICIENTS", "QSY1 QSY2 QSY3 QSY4"),
    **_block("ROLLING_COEFFICIENTS", "QSY5 QSY6 QSY7 QSY8", 0.0, _V61),
}

# The core coefficients by version, with the reason a default would be wrong: the nominal load and the free radius
# set the scale of every force and moment; with PCX1/PCY1, PDX1/PDY1 or PKX1/PKY1 at 0 the pure-slip force vanishes
# (C, μ or K = 0); PKY2 = 0 divides by zero in Kyα (4.E25); NOMPRES = 0 divides by zero in dpi (4.E2b).
_CORE = ("FNOMIN", "UNLOADED_RADIUS", "PCX1", "PDX1", "PKX1", "PCY1", "PDY1", "PKY1", "PKY2")
REQUIRED: dict[int, tuple[str, ...]] = {52: _CORE, 61: _CORE + ("NOMPRES",)}

# Coefficients that must be > 0 (scales of every force and moment), with their .tir section and SI unit.
POSITIVE: dict[str, tuple[str, str]] = {"FNOMIN": ("VERTICAL", "N"), "UNLOADED_RADIUS": ("DIMENSION", "m")}
# Their spans over real tyres (a kart's to a mining truck's), SI: a value outside was most likely in another unit
# (FNOMIN in kN, the radius in mm).
USUAL: dict[str, tuple[float, float]] = {"FNOMIN": (100.0, 1e5), "UNLOADED_RADIUS": (0.1, 2.0)}

# Inflation pressures a tyre runs at, Pa (10 kPa to 1 MPa: FSAE about 80 kPa, a truck about 800 kPa). A value
# outside was written in another unit (kPa or psi in a file or cell that holds Pa).
PRESSURE_SPAN = (1e4, 1e6)
PRESSURE_COEFFICIENTS = ("NOMPRES", "INFLPRES")  # the coefficients that are pressures, Pa (0: no pressure data)
GRIP_SCALE_MAX = 5.0  # a friction multiplier above it is a percentage (75 for 0.75), not a rig-to-road factor
FRICTION_SCALES = ("LMUX", "LMUY")  # the friction scale factors, multipliers within (0, GRIP_SCALE_MAX]


def is_multiplier(value) -> bool:
    """Whether every value is a friction multiplier, within (0, `GRIP_SCALE_MAX`] (a scale factor, a grip factor)."""
    values = np.asarray(value, dtype=float)
    return bool(np.all((values > 0) & (values <= GRIP_SCALE_MAX)))


def coefficient_problem(key: str, value) -> str | None:
    """Why `value` cannot be coefficient `key`, or None: a pressure coefficient is 0 (no pressure data) or a tyre
    pressure (`pressure_problem`), a friction scale factor a multiplier within (0, `GRIP_SCALE_MAX`], a `POSITIVE`
    one > 0; other coefficients have no range here."""
    values = np.asarray(value, dtype=float)
    if key in POSITIVE and not np.all(values > 0):
        return f"{values.ravel()[0]:g} must be > 0 {POSITIVE[key][1]}"
    if key in FRICTION_SCALES and not is_multiplier(values):
        low = values.ravel()[0]
        return f"{low:g} is not a friction multiplier (expected within (0, {GRIP_SCALE_MAX:g}]: 0.75 for 75 %)"
    if key not in PRESSURE_COEFFICIENTS or np.all(values == 0):
        return None
    return pressure_problem(value)


def unusual_coefficient_note(key: str, value) -> str | None:
    """Why `value` of coefficient `key` (SI) is most likely in another unit, outside its `USUAL` span (FNOMIN in kN,
    the radius in mm), or None."""
    if key not in USUAL:
        return None
    low, high = USUAL[key]
    value = float(np.asarray(value, dtype=float).ravel()[0])
    if low <= value <= high:
        return None
    unit = POSITIVE[key][1]
    return f"{key} = {value:g} {unit} is outside {low:g}..{high:g} {unit}, the usual span of tyres: check the unit"


#: The coefficients that set the sign of the cornering stiffness at FNOMIN (`iso_w_cornering_stiffness`).
STIFFNESS_SIGN_KEYS = ("PKY1", "PKY2", "PKY4", "LKY")
WRONG_STIFFNESS_SIGN = (
    "the cornering stiffness at FNOMIN is not negative (PKY1, LKY): in ISO-W, the convention jaxlap reads, a "
    "positive slip angle gives a negative lateral force; are these data in the SAE convention (FY sign flipped)?"
)


def iso_w_cornering_stiffness(params) -> bool:
    """Whether the cornering stiffness Kya at FNOMIN, no camber and nominal pressure is negative, as in ISO-W: the
    sign of PKY1 · LKY · sin(PKY4 · atan(1 / PKY2)) (coefficients by name)."""
    p = {k: float(np.asarray(params[k], dtype=float)) for k in STIFFNESS_SIGN_KEYS}
    return p["PKY1"] * p["LKY"] * math.sin(p["PKY4"] * math.atan(1 / p["PKY2"])) < 0


#: Inclination angles beyond any tyre test (TTC runs reach about 4-6 deg), rad: a larger one is most likely degrees.
INCLINATION_MAX = math.radians(20.0)
#: Slip angles a rolling tyre can have, rad (beyond 90 deg it rolls backwards): a larger one is most likely degrees.
SLIP_ANGLE_MAX = math.pi / 2


def angle_problem(name: str, value, largest: float) -> str | None:
    """Why `value` (rad, a concrete number or array) cannot be the angle `name` (at most `largest` rad in
    magnitude), or None: a larger one was most likely given in degrees."""
    values = np.atleast_1d(np.asarray(value, dtype=float))
    bad = values[~(np.abs(values) <= largest)]
    if bad.size == 0:
        return None
    return (
        f"{name} {bad[0]:g} rad ({math.degrees(bad[0]):.4g} deg) is beyond {math.degrees(largest):g} deg: angles are "
        f"in radians ({bad[0]:g} deg is {math.radians(bad[0]):.4g} rad)"
    )


#: Slip ratios beyond this magnitude are most likely percentages (a locked wheel is -1; a wheel spinning at twice the
#: road speed is 1).
SLIP_RATIO_MAX = 2.0


def slip_ratio_problem(value) -> str | None:
    """Why the slip ratios `value` (-, a concrete number or array) look like percentages, or None: one beyond
    `SLIP_RATIO_MAX` in magnitude."""
    values = np.atleast_1d(np.asarray(value, dtype=float))
    bad = values[np.abs(values) > SLIP_RATIO_MAX]
    if bad.size == 0:
        return None
    return (
        f"slip ratio kappa {bad[0]:g} is beyond +-{SLIP_RATIO_MAX:g}: kappa is a fraction (-1 is a locked wheel; "
        f"{bad[0]:g} % is {bad[0] / 100:g})"
    )


#: Loads whose largest is below this share of the tyre's nominal load (but above 0) were most likely given in kN.
KN_LIKE_LOAD_SHARE = 0.01


def load_problem(value, nominal: float) -> str | None:
    """Why the loads `value` (N, a concrete number or array) look like kN for a tyre of nominal load `nominal` (N),
    or None: their largest is positive but below `KN_LIKE_LOAD_SHARE` of the nominal load."""
    largest = float(np.max(np.asarray(value, dtype=float), initial=0.0))
    if not 0 < largest < KN_LIKE_LOAD_SHARE * nominal:
        return None
    return (
        f"the largest load fz, {largest:g} N, is below {KN_LIKE_LOAD_SHARE:.0%} of the tyre's nominal load FNOMIN "
        f"{nominal:g} N: loads are in N ({largest:g} kN is {largest * 1e3:g} N)"
    )


def pressure_problem(value) -> str | None:
    """Why `value` (Pa, a concrete number or array) is not a tyre pressure, or None: a value outside
    `PRESSURE_SPAN` was written in another unit."""
    values = np.atleast_1d(np.asarray(value, dtype=float))
    low, high = PRESSURE_SPAN
    bad = values[~((values >= low) & (values <= high))]
    if bad.size == 0:
        return None
    return (
        f"{bad[0]:g} Pa is not a tyre pressure (expected {low / 1e3:g} to {high / 1e3:g} kPa, given in Pa: 83 kPa "
        "is 83000): a value in kPa, bar or psi?"
    )


# Coefficients MF 5.2 fixes (Kyα has the 5.2 form sin[2·atan(...)]).
MF52_FIXED = {"PKY4": 2.0}
