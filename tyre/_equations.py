"""The Magic Formula 5.2 / 6.1 steady-state force and moment equations, and `forces`, their public entry.

Equation numbers are those of Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), as implemented by MFeval
4.3.1 (with the Besselink et al. 2010 forms where MFeval uses them). Turn slip is not modelled (ζ0…ζ8 = 1).
Inputs and outputs are ISO-W, SI: N, m, rad, Pa, m/s.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

from ._coefficients import (
    INCLINATION_MAX,
    SLIP_ANGLE_MAX,
    angle_problem,
    load_problem,
    pressure_problem,
    slip_ratio_problem,
)
from ._magic_formula import Forces, MagicFormula
from ._numerics import cos_atan, guarded_div, safe_hypot, sgn, sign0, signed_combined_slip

EPS = 1e-6  # εx = εy = εK = εv (MFeval)


def _shape_curve(b, c, e, x):
    """The Magic Formula sin-curve argument C·atan{B·x − E·(B·x − atan(B·x))}."""
    bx = b * x
    return c * jnp.arctan(bx - e * (bx - jnp.arctan(bx)))


def mu_prime(lam, a_mu):
    """λμ' = Aμ·λμ*/(1 + (Aμ − 1)·λμ*) (4.E8), the friction scaling of the vertical shifts."""
    return a_mu * lam / (1 + (a_mu - 1) * lam)


def sine_curve(d, b, c, e, x):
    """The Magic Formula D·sin[C·atan{B·x − E·(B·x − atan(B·x))}] (4.E9, 4.E19 without the vertical shift)."""
    return d * jnp.sin(_shape_curve(b, c, e, x))


def stiffness_factor(k, c, d, eps=EPS):
    """The stiffness factor B = K/(C·D + ε·sgn(C·D)) (4.E16, 4.E26)."""
    return guarded_div(k, c * d, eps)


def common(p, fz, pressure, version):
    """Nominal load Fz0' (N), dfz and dpi (4.E1, 4.E2); dpi = 0 for MF 5.2."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    if version == 52:
        dpi = jnp.zeros_like(dfz)
    else:
        nompres = p["NOMPRES"]
        dpi = (pressure - nompres) / nompres
    return fz0, dfz, dpi


def pure_lateral(p, fz, alpha_s, gamma_s, dfz, dpi, fz0, version, lmuy_s, lmuy_p, ey_sign, eps=EPS):
    """Pure lateral slip quantities (4.E19–4.E30). Returns a dict of intermediates, ``fy0`` among them."""
    if version == 52:
        gamma_s = gamma_s * p["LGAY"]
    muy = (
        (p["PDY1"] + p["PDY2"] * dfz)
        * (1 + p["PPY3"] * dpi + p["PPY4"] * dpi**2)
        * (1 - p["PDY3"] * gamma_s**2)
        * lmuy_s
    )  # 4.E23
    dy = muy * fz  # 4.E22
    cy = p["PCY1"] * p["LCY"]  # 4.E21
    pky4 = 2.0 if version == 52 else p["PKY4"]
    kya = (
        p["PKY1"]
        * fz0
        * (1 + p["PPY1"] * dpi)
        * (1 - p["PKY3"] * jnp.abs(gamma_s))
        * jnp.sin(pky4 * jnp.arctan((fz / fz0) / ((p["PKY2"] + p["PKY5"] * gamma_s**2) * (1 + p["PPY2"] * dpi))))
        * p["LKY"]
    )  # 4.E25
    svyg = fz * (p["PVY3"] + p["PVY4"] * dfz) * gamma_s * p["LKYC"] * lmuy_p  # 4.E28
    if version == 52:
        kyg0 = (p["PHY3"] * kya + fz * (p["PVY3"] + p["PVY4"] * dfz)) * p["LKYC"]
        shy = (p["PHY1"] + p["PHY2"] * dfz) * p["LHY"] + p["PHY3"] * gamma_s * p["LKYC"]
    else:
        kyg0 = fz * (p["PKY6"] + p["PKY7"] * dfz) * (1 + p["PPY5"] * dpi) * p["LKYC"]  # 4.E30
        shy = (p["PHY1"] + p["PHY2"] * dfz) * p["LHY"] + guarded_div(kyg0 * gamma_s - svyg, kya, eps)  # 4.E27
    svy = fz * (p["PVY1"] + p["PVY2"] * dfz) * p["LVY"] * lmuy_p + svyg  # 4.E29
    alpha_y = alpha_s + shy  # 4.E20
    sign_a = sgn(alpha_y) if ey_sign == "alpha_y" else sgn(alpha_s)
    ey_base = (p["PEY1"] + p["PEY2"] * dfz) * p["LEY"]
    ey_pos = ey_base * (1 + p["PEY5"] * gamma_s**2 - (p["PEY3"] + p["PEY4"] * gamma_s))
    ey_neg = ey_base * (1 + p["PEY5"] * gamma_s**2 + (p["PEY3"] + p["PEY4"] * gamma_s))
    ey = jnp.where(sign_a > 0, ey_pos, ey_neg)  # 4.E24
    by = stiffness_factor(kya, cy, dy, eps)  # 4.E26
    fy0 = sine_curve(dy, by, cy, ey, alpha_y) + svy  # 4.E19
    return dict(
        fy0=fy0,
        muy=muy,
        dy=dy,
        cy=cy,
        by=by,
        ey=ey,
        ey_pos=ey_pos,
        ey_neg=ey_neg,
        kya=kya,
        kyg0=kyg0,
        shy=shy,
        svy=svy,
    )


def pure_longitudinal(p, fz, kappa, gamma, dfz, dpi, version, lmux_s, lmux_p, eps=EPS):
    """Pure longitudinal slip quantities (4.E9–4.E18). Returns a dict of intermediates, ``fx0`` among them."""
    if version == 52:
        gamma = gamma * p["LGAX"]
    cx = p["PCX1"] * p["LCX"]  # 4.E11
    mux = (
        (p["PDX1"] + p["PDX2"] * dfz) * (1 + p["PPX3"] * dpi + p["PPX4"] * dpi**2) * (1 - p["PDX3"] * gamma**2) * lmux_s
    )  # 4.E13
    dx = mux * fz  # 4.E12
    kxk = (
        fz
        * (p["PKX1"] + p["PKX2"] * dfz)
        * jnp.exp(p["PKX3"] * dfz)
        * (1 + p["PPX1"] * dpi + p["PPX2"] * dpi**2)
        * p["LKX"]
    )  # 4.E15
    shx = (p["PHX1"] + p["PHX2"] * dfz) * p["LHX"]  # 4.E17
    svx = fz * (p["PVX1"] + p["PVX2"] * dfz) * p["LVX"] * lmux_p  # 4.E18
    kappa_x = kappa + shx  # 4.E10
    ex_base = (p["PEX1"] + p["PEX2"] * dfz + p["PEX3"] * dfz**2) * p["LEX"]
    ex = ex_base * (1 - p["PEX4"] * sign0(kappa_x))  # 4.E14
    bx = stiffness_factor(kxk, cx, dx, eps)  # 4.E16
    fx0 = sine_curve(dx, bx, cx, ex, kappa_x) + svx  # 4.E9
    return dict(
        fx0=fx0,
        mux=mux,
        dx=dx,
        cx=cx,
        bx=bx,
        ex=ex,
        ex_pos=ex_base * (1 - p["PEX4"]),
        ex_neg=ex_base * (1 + p["PEX4"]),
        kxk=kxk,
        shx=shx,
        svx=svx,
    )


def _g_weight(b, c, e, x, shift):
    """Cosine weighting function cos[C·atan{B·x − E(...)}] / (the same at x = shift) (4.E51/52, 4.E59/60)."""
    return jnp.cos(_shape_curve(b, c, e, x)) / jnp.cos(_shape_curve(b, c, e, shift))


def _lateral_combined(p, fz, kappa, alpha_s, gamma_s, dfz, dpi, fz0, version, lmuy_s, lmuy_p, ey_sign, eps):
    lat = pure_lateral(p, fz, alpha_s, gamma_s, dfz, dpi, fz0, version, lmuy_s, lmuy_p, ey_sign, eps)
    if version == 52:
        gamma_s = gamma_s * p["LGAY"]
    byk = (p["RBY1"] + p["RBY4"] * gamma_s**2) * cos_atan(p["RBY2"] * (alpha_s - p["RBY3"])) * p["LYKA"]  # 4.E62
    eyk = p["REY1"] + p["REY2"] * dfz  # 4.E64
    shyk = p["RHY1"] + p["RHY2"] * dfz  # 4.E65
    gyk = _g_weight(byk, p["RCY1"], eyk, kappa + shyk, shyk)  # 4.E59-61
    dvyk = (
        lat["muy"] * fz * (p["RVY1"] + p["RVY2"] * dfz + p["RVY3"] * gamma_s) * cos_atan(p["RVY4"] * alpha_s)
    )  # 4.E67
    svyk = dvyk * jnp.sin(p["RVY5"] * jnp.arctan(p["RVY6"] * kappa)) * p["LVYKA"]  # 4.E66
    lat["gyk"] = gyk
    lat["fy"] = gyk * lat["fy0"] + svyk  # 4.E58
    return lat


def _low_load_factor(p, fz, power):
    """(Fz/FZMIN)^power below FZMIN, else 1: the low-load fade of Mx and My in TNO's solver (MFeval)."""
    fzmin = p["FZMIN"]
    below = fz < fzmin
    ratio = fz / jnp.where(below, fzmin, 1.0)
    return jnp.where(below, ratio**power, 1.0)


def overturning_moment(p, fz, gamma, dpi, fy):
    """Overturning moment Mx, N·m (TNO equation manual form of 4.E69, with QSX12–QSX14 as MFeval)."""
    fz = fz * _low_load_factor(p, fz, 2)
    fz0, r0 = p["FNOMIN"], p["UNLOADED_RADIUS"]
    q = {i: p[f"QSX{i}"] for i in range(1, 15)}
    per_load = (
        q[1] * p["LVMX"]
        - q[2] * gamma * (1 + p["PPMX1"] * dpi)
        + q[3] * fy / fz0
        + q[4]
        * jnp.cos(q[5] * jnp.arctan((q[6] * fz / fz0) ** 2))
        * jnp.sin(q[7] * gamma + q[8] * jnp.arctan(q[9] * fy / fz0))
        + q[10] * jnp.arctan(q[11] * fz / fz0) * gamma
    )
    return r0 * p["LMX"] * (fz * per_load + fy * (q[13] + q[14] * jnp.abs(gamma)) - fz * q[12] * gamma * jnp.abs(gamma))


def rolling_moment(p, fz, kappa, gamma, pressure, vx, fx, version):
    """Rolling-resistance moment My, N·m (Besselink et al. 2010, A48; MF 5.2: QSY1–QSY4 only).

    Negative for forward rolling (ISO-W), zero at Vx = 0; near a locked wheel (κ ≈ −1) it fades and then changes
    sign as in TNO's solver (MFeval).
    """
    fz = fz * _low_load_factor(p, fz, 1)
    fz0, r0, v0 = p["FNOMIN"], p["UNLOADED_RADIUS"], p["LONGVL"]
    q = {i: p[f"QSY{i}"] for i in range(1, 9)}
    speed = vx / v0
    base = q[1] + q[2] * fx / fz0 + q[3] * jnp.abs(speed) + q[4] * speed**4
    if version == 52:
        my = -r0 * fz * p["LMY"] * base
    else:
        load = fz / fz0
        load_power = jnp.where(load > 0, jnp.where(load > 0, load, 1.0) ** q[7], 0.0)
        my = (
            -r0
            * fz0
            * p["LMY"]
            * (base + (q[5] + q[6] * load) * gamma**2)
            * load_power
            * (pressure / p["NOMPRES"]) ** q[8]
        )
    my = my * sgn(vx)
    # Low-speed fade between a locked wheel and κ = VXLOW/|Vx| − 1, sign change below it.
    vxlow = p["VXLOW"]
    high = vxlow / jnp.maximum(jnp.abs(vx), EPS) - 1
    low = -1 - vxlow - high
    fade = jnp.sin((jnp.pi / 2) * (kappa + 1) / (high + 1))
    my = jnp.where((kappa >= low) & (kappa <= high), my * fade, my)
    my = jnp.where(kappa < low, -my, my)
    return jnp.where(vx == 0, 0.0, my)


def effective_radius(p, fz, kappa, vx, dpi, iterations: int = 8):
    """Effective rolling radius Re, m (Besselink et al. 2010, eqs. 1, 5, 7), with ω = (1 + κ)·Vx/Re solved
    by fixed-point iteration (it contracts by about 2·Q_V1·(ω·R0/V0)², so 8 steps reach float64 precision).

    A file without VERTICAL_STIFFNESS (defaulted to 0 with a warning) gives Re = the free radius; a Q_RE0 ≤ 0
    (no radius model; `model_from_tir` warns) is evaluated as Q_RE0 = 1.
    """
    r0, fz0, v0 = p["UNLOADED_RADIUS"], p["FNOMIN"], p["LONGVL"]
    cz = p["VERTICAL_STIFFNESS"] * (1 + p["PFZ1"] * dpi)  # dpi = 0 in MF 5.2
    load = fz / fz0
    compliance = jnp.where(cz > 0, fz0 / jnp.where(cz > 0, cz, 1.0), 0.0)
    deflection = compliance * (p["DREFF"] * jnp.arctan(p["BREFF"] * load) + p["FREFF"] * load)
    q_re0 = jnp.where(p["Q_RE0"] > 0, p["Q_RE0"], 1.0)

    def step(_, re):
        omega = (1 + kappa) * vx / jnp.where(re > 0, re, r0)
        return r0 * (q_re0 + p["Q_V1"] * (omega * r0 / v0) ** 2) - deflection

    shape = jnp.broadcast_shapes(jnp.shape(deflection), jnp.shape(kappa), jnp.shape(vx))
    standing = jnp.broadcast_to(r0 * q_re0 - deflection, shape)  # Re at ω = 0, the first guess
    return jax.lax.fori_loop(0, iterations, step, standing)


class _SlipState(NamedTuple):
    """What every force equation starts from (4.E1-4.E7): the load clamped at 0 (N), Fz0' (N), dfz, dpi,
    sgn(Vcx), tan α, α*, γ* (rad) and the slip-speed-decayed λμx*, λμy*."""

    fz: Array
    fz0: Array
    dfz: Array
    dpi: Array
    sgn_vx: Array
    tan_alpha: Array
    alpha_s: Array
    gamma_s: Array
    lmux_s: Array
    lmuy_s: Array


def _slip_state(p, version, fz, kappa, alpha, gamma, pressure, vx, alpha_star: bool, gamma_star: bool) -> _SlipState:
    fz = jnp.maximum(fz, 0.0)
    fz0, dfz, dpi = common(p, fz, pressure, version)
    sgn_vx = sgn(vx)
    tan_alpha = jnp.tan(alpha)
    alpha_s = tan_alpha * sgn_vx if alpha_star else alpha  # 4.E3
    gamma_s = jnp.sin(gamma) if gamma_star else gamma  # 4.E4
    # 4.E7: friction decaying with the slip speed Vs (LMUV; 0 in MFeval and most files).
    slip_speed = safe_hypot(kappa * vx, tan_alpha * vx)  # |Vs|, 4.E5 and Vsy = tan(α)·|Vcx|
    decay = 1 + p["LMUV"] * slip_speed / p["LONGVL"]
    return _SlipState(fz, fz0, dfz, dpi, sgn_vx, tan_alpha, alpha_s, gamma_s, p["LMUX"] / decay, p["LMUY"] / decay)


def evaluate(
    model: MagicFormula,
    fz,
    kappa,
    alpha,
    gamma,
    pressure,
    vx,
    *,
    alpha_star: bool,
    gamma_star: bool,
    a_mu: float,
    ey_sign: str,
    eps: float = EPS,
) -> Forces:
    """The Magic Formula at broadcast inputs (ISO-W, SI); see `tyre.forces` for the arguments."""
    p = model.params
    version = model.version
    fz, fz0, dfz, dpi, sgn_vx, tan_alpha, alpha_s, gamma_s, lmux_s, lmuy_s = _slip_state(
        p, version, fz, kappa, alpha, gamma, pressure, vx, alpha_star, gamma_star
    )
    lmuy_p = mu_prime(lmuy_s, a_mu)
    lon = pure_longitudinal(p, fz, kappa, gamma, dfz, dpi, version, lmux_s, mu_prime(lmux_s, a_mu), eps)
    lat = _lateral_combined(p, fz, kappa, alpha_s, gamma_s, dfz, dpi, fz0, version, lmuy_s, lmuy_p, ey_sign, eps)

    # Combined longitudinal force (4.E50-57).
    gamma_xa = gamma_s * p["LGAX"] if version == 52 else gamma_s
    bxa = (p["RBX1"] + p["RBX3"] * gamma_xa**2) * cos_atan(p["RBX2"] * kappa) * p["LXAL"]  # 4.E54
    exa = p["REX1"] + p["REX2"] * dfz  # 4.E56
    gxa = _g_weight(bxa, p["RCX1"], exa, alpha_s + p["RHX1"], p["RHX1"])  # 4.E51-53
    fx = gxa * lon["fx0"]  # 4.E50

    # Aligning moment (4.E31-49, 4.E71-78).
    # MFeval (after Besselink et al. 2010, A56/A58/A60) uses γ, not γ*, in Bt, Dt and s; γ* elsewhere.
    lgaz = p["LGAZ"] if version == 52 else 1.0
    gamma_z = gamma_s * lgaz
    gamma_zr = gamma * lgaz
    r0 = p["UNLOADED_RADIUS"]
    cos_alpha_p = vx / (jnp.abs(vx) * jnp.sqrt(1 + tan_alpha**2) + eps)  # 4.E6/6a: Vcx/Vc', Vcy = tan(α)·|Vcx|
    kya_p = lat["kya"] + eps * sgn(lat["kya"])  # 4.E39
    shf = lat["shy"] + lat["svy"] / kya_p  # 4.E38
    alpha_r = alpha_s + shf  # 4.E37
    sht = p["QHZ1"] + p["QHZ2"] * dfz + (p["QHZ3"] + p["QHZ4"] * dfz) * gamma_z  # 4.E35
    alpha_t = alpha_s + sht  # 4.E34
    bt = (
        (p["QBZ1"] + p["QBZ2"] * dfz + p["QBZ3"] * dfz**2)
        * (1 + p["QBZ4"] * gamma_zr + p["QBZ5"] * jnp.abs(gamma_zr))
        * p["LKY"]
        / lmuy_s
    )  # (A58)
    ct = p["QCZ1"]  # 4.E41
    dt0 = fz * (r0 / fz0) * (p["QDZ1"] + p["QDZ2"] * dfz) * (1 - p["PPZ1"] * dpi) * p["LTR"] * sgn_vx  # 4.E42
    dt = dt0 * (1 + p["QDZ3"] * gamma_zr + p["QDZ4"] * gamma_zr**2)  # (A60)
    et = (p["QEZ1"] + p["QEZ2"] * dfz + p["QEZ3"] * dfz**2) * (
        1 + (p["QEZ4"] + p["QEZ5"] * gamma_z) * (2 / math.pi) * jnp.arctan(bt * ct * alpha_t)
    )  # 4.E44
    br = p["QBZ9"] * p["LKY"] / lmuy_s + p["QBZ10"] * lat["by"] * lat["cy"]  # 4.E45
    dr = (
        fz
        * r0
        * (
            (p["QDZ6"] + p["QDZ7"] * dfz) * p["LRES"]
            + (
                (p["QDZ8"] + p["QDZ9"] * dfz) * (1 + p["PPZ2"] * dpi)
                + (p["QDZ10"] + p["QDZ11"] * dfz) * jnp.abs(gamma_z)
            )
            * gamma_z
            * p["LKZC"]
        )
        * lmuy_s
        * sgn_vx
        * jnp.cos(alpha_s)
    )  # 4.E47 (MFeval: cos α* instead of cos α')
    slip_ratio = lon["kxk"] / kya_p * kappa
    alpha_t_eq = signed_combined_slip(alpha_t, slip_ratio)  # 4.E77
    alpha_r_eq = signed_combined_slip(alpha_r, slip_ratio)  # 4.E78
    # 4.E73, times LFZO as in TNO's solver (MFeval).
    trail = dt * jnp.cos(_shape_curve(bt, ct, et, alpha_t_eq)) * cos_alpha_p * p["LFZO"]
    mzr = dr * jnp.cos(jnp.arctan(br * alpha_r_eq))  # 4.E75 (Cr = 1)
    if version == 52:
        fy_prime = lat["gyk"] * lat["fy0"]  # 4.E74 (MF 5.2: at the actual γ)
    else:
        lat0 = pure_lateral(
            p, fz, alpha_s, jnp.zeros_like(gamma_s), dfz, dpi, fz0, version, lmuy_s, lmuy_p, ey_sign, eps
        )
        fy_prime = lat["gyk"] * lat0["fy0"]  # 4.E74: Gyκ·Fy0 with Fy0 at γ = 0 (MFeval)
    s = (
        r0 * (p["SSZ1"] + p["SSZ2"] * (lat["fy"] / p["FNOMIN"]) + (p["SSZ3"] + p["SSZ4"] * dfz) * gamma_zr) * p["LS"]
    )  # (A56): Fz0 unscaled and γ, where 4.E76 has Fz0' and γ*
    mz = -trail * fy_prime + mzr + s * fx  # 4.E71/72

    out = Forces(
        fx=fx,
        fy=lat["fy"],
        mz=mz,
        fx0=lon["fx0"],
        fy0=lat["fy0"],
        mux=lon["mux"],
        muy=lat["muy"],
        kxk=lon["kxk"],
        kya=lat["kya"],
        kyg=lat["kyg0"],
        trail=trail,
        mzr=mzr,
        mx=overturning_moment(p, fz, gamma, dpi, lat["fy"]),
        my=rolling_moment(p, fz, kappa, gamma, pressure, vx, fx, version),
        re=effective_radius(p, fz, kappa, vx, dpi),
    )
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in (fz, kappa, alpha, gamma, pressure, vx)))
    return jax.tree.map(lambda x: jnp.broadcast_to(x, shape), out)


def check_inputs(function: str, uses_pressure: bool, nominal_load=None, **inputs) -> None:
    """ValueError naming the inputs of `function` whose shapes do not broadcast against each other (shapes are
    known under `jit` too), a concrete `alpha` or `gamma` beyond `SLIP_ANGLE_MAX` or `INCLINATION_MAX` (degrees
    given for radians), a concrete input that is not finite (NaN, inf), or, where the model `uses_pressure`
    (MF 5.2 ignores it), a concrete input `pressure` (Pa) that is not a tyre pressure (`pressure_problem`). A
    warning where concrete loads `fz` look like kN against a concrete `nominal_load` (N; `load_problem`), or a
    concrete slip ratio `kappa` like a percentage (`slip_ratio_problem`)."""
    shapes = {name: np.shape(x) for name, x in inputs.items() if x is not None}
    try:
        jnp.broadcast_shapes(*shapes.values())
    except ValueError:
        listed = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
        raise ValueError(f"tyre.{function}: the inputs' shapes do not broadcast against each other: {listed}") from None
    for name, x in inputs.items():
        if x is not None and not isinstance(x, jax.core.Tracer):
            values = np.atleast_1d(np.asarray(x, dtype=float))
            bad = np.flatnonzero(~np.isfinite(values.ravel()))
            if bad.size:
                at = "" if values.size == 1 else f" (element {int(bad[0])} of {values.size})"
                raise ValueError(f"tyre.{function}: {name} must be finite, got {values.ravel()[bad[0]]}{at}")
    for name, largest in (("alpha", SLIP_ANGLE_MAX), ("gamma", INCLINATION_MAX)):
        angle = inputs.get(name)
        if angle is not None and not isinstance(angle, jax.core.Tracer):
            problem = angle_problem(name, angle, largest)
            if problem:
                raise ValueError(f"tyre.{function}: {problem}")
    pressure = inputs.get("pressure")
    if uses_pressure and pressure is not None and not isinstance(pressure, jax.core.Tracer):
        problem = pressure_problem(pressure)
        if problem:
            raise ValueError(f"tyre.{function}: pressure {problem}")
    kappa = inputs.get("kappa")
    if kappa is not None and not isinstance(kappa, jax.core.Tracer):
        problem = slip_ratio_problem(kappa)
        if problem:
            warnings.warn(f"tyre.{function}: {problem}", UserWarning, stacklevel=3)
    fz = inputs.get("fz")
    if not any(isinstance(x, jax.core.Tracer) or x is None for x in (fz, nominal_load)):
        problem = load_problem(fz, float(np.max(np.asarray(nominal_load, dtype=float))))
        if problem:
            warnings.warn(f"tyre.{function}: {problem}", UserWarning, stacklevel=3)


def _check_model_inputs(function: str, model: MagicFormula, **inputs) -> None:
    """`check_inputs` for a Magic Formula model: its pressure terms are used unless it is MF 5.2, and its nominal
    load FNOMIN is the scale of the loads."""
    check_inputs(function, model.version != 52, model.params["FNOMIN"], **inputs)


def _public_inputs(model: MagicFormula, alpha, gamma, pressure, vx, alpha_star: bool, gamma_star, ey_sign: str):
    """The arguments of `forces` and `lateral_force` in the right-hand tyre's axes, with the file's defaults:
    (sign of the mirror, α, γ, pressure, Vx, γ* choice)."""
    if ey_sign not in ("alpha_y", "alpha"):
        raise ValueError(f"ey_sign must be 'alpha_y' or 'alpha', got {ey_sign!r}")
    gamma_star = alpha_star if gamma_star is None else gamma_star
    p = model.params
    pressure = p["INFLPRES"] if pressure is None else pressure
    vx = p["LONGVL"] if vx is None else vx
    sign = -1.0 if model.mirrored else 1.0
    return sign, sign * jnp.asarray(alpha), sign * jnp.asarray(gamma), pressure, vx, gamma_star


def forces(
    model: MagicFormula,
    fz: ArrayLike,
    kappa: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    pressure: ArrayLike | None = None,
    vx: ArrayLike | None = None,
    alpha_star: bool = False,
    *,
    gamma_star: bool | None = None,
    a_mu: float = 1.0,
    ey_sign: str = "alpha_y",
    eps: float = EPS,
) -> Forces:
    """Steady-state combined-slip forces and moments of a Magic Formula tyre.

    Main arguments (arrays broadcast against each other; ISO-W axes, SI units):
      model: The tyre (`load_tir`).
      fz: Normal load, N (≥ 0; negative values are treated as 0).
      kappa: Longitudinal slip ratio κ (−1 = locked wheel).
      alpha: Slip angle α, rad (in ISO-W a positive α gives a negative Fy).
      gamma: Inclination angle γ, rad.
      pressure: Inflation pressure, Pa (10 kPa to 1 MPa: another figure is an error); None uses the file's
        INFLPRES (MF 5.2 ignores it).
      vx: Forward speed of the contact centre, m/s; None uses the file's LONGVL.

    Other arguments (conventions; the defaults are TNO MF-Tyre's and MFeval useMode 211's):
      alpha_star: Use α* = tan(α)·sgn(Vcx) (book 4.E3) instead of α* = α.
      gamma_star: Use γ* = sin(γ) (4.E4) instead of γ* = γ; None ties it to ``alpha_star`` as MFeval does.
      a_mu: Aμ of 4.E8 (1 as in MFeval/MF-Tyre; the book suggests 10); only matters when LMUX/LMUY ≠ 1.
      ey_sign: ``"alpha_y"`` for sgn(αy) in Ey (book, MFeval) or ``"alpha"`` for sgn(α*) (teasit).
      eps: The ε of the guarded divisions and of Vc' (4.E6a, 4.E16, 4.E26, 4.E27, 4.E39): 1e-6 as in MFeval's
        code (its documentation says 1e-4).

    Returns:
      A `Forces` with ``fx, fy, mz, mx, my, mux, muy``, the effective rolling radius ``re`` and the diagnostics
      ``fx0, fy0, kxk, kya, kyg, trail, mzr``.
    """
    _check_model_inputs("forces", model, fz=fz, kappa=kappa, alpha=alpha, gamma=gamma, pressure=pressure, vx=vx)
    fz, kappa = jnp.asarray(fz), jnp.asarray(kappa)  # lists too
    sign, alpha, gamma, pressure, vx, gamma_star = _public_inputs(
        model, alpha, gamma, pressure, vx, alpha_star, gamma_star, ey_sign
    )
    out = evaluate(
        model,
        fz,
        kappa,
        alpha,
        gamma,
        pressure,
        vx,
        alpha_star=alpha_star,
        gamma_star=gamma_star,
        a_mu=a_mu,
        ey_sign=ey_sign,
        eps=eps,
    )
    if model.mirrored:
        out = eqx.tree_at(
            lambda f: (f.fy, f.fy0, f.mz, f.mzr, f.mx), out, (-out.fy, -out.fy0, -out.mz, -out.mzr, -out.mx)
        )
    return out


def lateral_force(
    model: MagicFormula,
    fz: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    pressure: ArrayLike | None = None,
    vx: ArrayLike | None = None,
    alpha_star: bool = False,
    *,
    gamma_star: bool | None = None,
    a_mu: float = 1.0,
    ey_sign: str = "alpha_y",
    eps: float = EPS,
) -> Array:
    """Lateral force Fy (N) of a free-rolling tyre (κ = 0): ``forces(model, fz, 0.0, alpha, ...).fy``.

    At κ = 0 the combined-slip weighting is 1 and its shift 0 (4.E58-67), so Fy is the pure-slip Fy0 (4.E19).
    Evaluating only that takes about a third of the work of `forces` to trace and compile, which matters inside
    the yaw moment diagram's nested fixed points. Arguments as for `forces` (broadcast, ISO-W, SI).
    """
    _check_model_inputs("lateral_force", model, fz=fz, alpha=alpha, gamma=gamma, pressure=pressure, vx=vx)
    fz = jnp.asarray(fz)  # lists too
    sign, alpha, gamma, pressure, vx, gamma_star = _public_inputs(
        model, alpha, gamma, pressure, vx, alpha_star, gamma_star, ey_sign
    )
    p, version = model.params, model.version
    fz, fz0, dfz, dpi, _, _, alpha_s, gamma_s, _, lmuy_s = _slip_state(
        p, version, fz, 0.0, alpha, gamma, pressure, vx, alpha_star, gamma_star
    )
    lat = pure_lateral(p, fz, alpha_s, gamma_s, dfz, dpi, fz0, version, lmuy_s, mu_prime(lmuy_s, a_mu), ey_sign, eps)
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in (fz, alpha, gamma, pressure, vx)))
    return jnp.broadcast_to(sign * lat["fy0"], shape)
