"""Magic Formula coefficients tabulated over (inclination angle, normal load, pressure), and grip scaling.

Each grid node holds the physically meaningful pure-slip quantities of the Magic Formula at that condition (μ,
the slip stiffness K, the shape C, the curvature E for positive and negative slip, the shifts SH and SV). They
are interpolated with C¹ tensor-product cubic Hermite splines (node values reproduced exactly, clamped outside
the axes), and B = K/(C·D) is formed afterwards, so the interpolation stays smooth and differentiable.
"""

from __future__ import annotations

import json
import pathlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

from ._coefficients import GRIP_SCALE_MAX, INCLINATION_MAX, angle_problem, coefficient_problem, is_multiplier
from ._equations import check_inputs, common, mu_prime, pure_lateral, pure_longitudinal, sine_curve, stiffness_factor
from ._magic_formula import MagicFormula, replace
from ._numerics import sgn

LATERAL = ("muy", "kya", "cy", "ey_pos", "ey_neg", "shy", "svy")
LONGITUDINAL = ("mux", "kxk", "cx", "ex_pos", "ex_neg", "shx", "svx")
# Quantities proportional to the friction scaling factor (with Aμ = 1): μ and the vertical shifts.
_GRIP_SCALED = ("muy", "svy", "mux", "svx")


class CoefficientGrid(eqx.Module):
    """Pure-slip Magic Formula quantities on a (γ, Fz, p) grid.

    Attributes:
      gamma: Inclination angles, rad, increasing, shape (nγ,).
      fz: Normal loads, N, increasing, shape (nF,).
      pressure: Inflation pressures, Pa, increasing, shape (np,).
      values: Arrays of shape (nγ, nF, np) by name: the lateral set ``muy`` (–), ``kya`` (N/rad), ``cy``,
        ``ey_pos``/``ey_neg`` (E for αy ≥ 0 / < 0), ``shy`` (rad), ``svy`` (N), and
        optionally the longitudinal set ``mux``, ``kxk`` (N), ``cx``, ``ex_pos``/``ex_neg``, ``shx``,
        ``svx`` (N).
      name: A label, the file name for a grid read by `load_grid` (static; `without_labels` drops it).
    """

    gamma: Array
    fz: Array
    pressure: Array
    values: dict[str, Array]
    name: str = eqx.field(static=True, default="")

    @property
    def label(self) -> str:
        """'coefficient grid', with its name after it when it has one (reports, messages)."""
        return f"coefficient grid {self.name}".rstrip()

    def __check_init__(self):
        for axis in ("gamma", "fz", "pressure"):
            values = getattr(self, axis)
            if not isinstance(values, jax.core.Tracer) and not np.all(np.diff(np.asarray(values, dtype=float)) > 0):
                raise ValueError(
                    f"CoefficientGrid axis {axis} must be strictly increasing, got {np.asarray(values).tolist()} "
                    "(sort the values; the interpolation reads them in order)"
                )
        if not isinstance(self.gamma, jax.core.Tracer):
            problem = angle_problem("gamma", self.gamma, INCLINATION_MAX)
            if problem:
                raise ValueError(f"CoefficientGrid axis {problem}")
        if not isinstance(self.fz, jax.core.Tracer) and not np.all(np.asarray(self.fz) > 0):
            raise ValueError(f"CoefficientGrid axis fz must hold loads > 0 N, got {np.asarray(self.fz).tolist()}")
        if not isinstance(self.pressure, jax.core.Tracer):
            problem = coefficient_problem("INFLPRES", self.pressure)  # 0: no pressure data
            if problem:
                raise ValueError(f"CoefficientGrid axis pressure: {problem}")
        shape = tuple(jnp.shape(a)[0] for a in (self.gamma, self.fz, self.pressure))
        missing = [k for k in LATERAL if k not in self.values]
        if missing:
            raise ValueError(f"CoefficientGrid needs the lateral quantities {missing}")
        for key, value in self.values.items():
            if key not in LATERAL + LONGITUDINAL:
                raise ValueError(f"unknown grid quantity {key!r}; expected {LATERAL + LONGITUDINAL}")
            if jnp.shape(value) != shape:
                raise ValueError(
                    f"grid quantity {key!r} has shape {jnp.shape(value)}, expected {shape} (gamma, fz, pressure)"
                )

    @property
    def has_longitudinal(self) -> bool:
        """Whether the longitudinal quantities are tabulated."""
        return all(k in self.values for k in LONGITUDINAL)


class GridForces(eqx.Module):
    """Pure-slip forces from a `CoefficientGrid` (ISO-W, SI).

    Attributes:
      fy0: Lateral force, N.
      muy: Lateral friction coefficient.
      kya: Cornering stiffness, N/rad.
      fx0: Longitudinal force, N (None without longitudinal data).
      mux: Longitudinal friction coefficient (None without longitudinal data).
      kxk: Longitudinal slip stiffness, N (None without longitudinal data).
    """

    fy0: Array
    muy: Array
    kya: Array
    fx0: Array | None
    mux: Array | None
    kxk: Array | None


def _hermite_weights(nodes: Array, q: Array) -> Array:
    """Weights w (shape q.shape + (n,)) such that the C¹ cubic Hermite interpolant of y at q is w @ y.

    Slopes are the three-point non-uniform finite differences (one-sided at the ends); q is clamped to
    the axis.
    """
    n = nodes.shape[0]
    if n == 1:
        return jnp.ones(jnp.shape(q) + (1,), dtype=jnp.result_type(nodes, q, float))
    eye = jnp.eye(n, dtype=jnp.result_type(nodes, float))
    h = jnp.diff(nodes)
    fwd = (eye[1:] - eye[:-1]) / h[:, None]  # secant slopes, (n-1, n)
    if n == 2:
        slopes = jnp.stack([fwd[0], fwd[0]])
    else:
        w0, w1 = h[1:] / (h[:-1] + h[1:]), h[:-1] / (h[:-1] + h[1:])
        inner = w0[:, None] * fwd[:-1] + w1[:, None] * fwd[1:]
        slopes = jnp.concatenate([fwd[:1], inner, fwd[-1:]])  # (n, n)
    q = jnp.clip(q, nodes[0], nodes[-1])
    i = jnp.clip(jnp.searchsorted(nodes, q, side="right") - 1, 0, n - 2)
    hi = h[i]
    t = (q - nodes[i]) / hi
    t2, t3 = t * t, t * t * t
    h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2
    return (
        h00[..., None] * eye[i]
        + h01[..., None] * eye[i + 1]
        + (hi * h10)[..., None] * slopes[i]
        + (hi * h11)[..., None] * slopes[i + 1]
    )


def interpolate(grid: CoefficientGrid, gamma: ArrayLike, fz: ArrayLike, pressure: ArrayLike) -> dict[str, Array]:
    """Grid quantities at broadcast conditions (γ in rad, Fz in N, p in Pa), C¹ and differentiable."""
    gamma, fz, pressure = jnp.broadcast_arrays(jnp.asarray(gamma), jnp.asarray(fz), jnp.asarray(pressure))
    wg = _hermite_weights(grid.gamma, gamma)
    wf = _hermite_weights(grid.fz, fz)
    wp = _hermite_weights(grid.pressure, pressure)
    return {k: jnp.einsum("...a,...b,...c,abc->...", wg, wf, wp, v) for k, v in grid.values.items()}


def grid_forces(
    grid: CoefficientGrid,
    fz: ArrayLike,
    kappa: ArrayLike,
    alpha: ArrayLike,
    gamma: ArrayLike,
    pressure: ArrayLike,
) -> GridForces:
    """Pure-slip Fy0 (and Fx0) from a coefficient grid, with the Magic Formula sin-curve (4.E9, 4.E19).

    Args:
      grid: The coefficient grid.
      fz: Normal load, N. kappa: slip ratio. alpha: slip angle α* (rad, as the grid was built). gamma:
        inclination, rad. pressure: Pa. All broadcast.

    Returns:
      `GridForces`; Fy0 is evaluated at ``alpha`` and Fx0 at ``kappa`` (pure slip each).
    """
    check_inputs("grid_forces", True, fz=fz, kappa=kappa, alpha=alpha, gamma=gamma, pressure=pressure)
    fz = jnp.maximum(jnp.asarray(fz), 0.0)
    v = interpolate(grid, gamma, fz, pressure)
    dy = v["muy"] * fz
    alpha_y = alpha + v["shy"]
    ey = jnp.where(sgn(alpha_y) > 0, v["ey_pos"], v["ey_neg"])
    fy0 = sine_curve(dy, stiffness_factor(v["kya"], v["cy"], dy), v["cy"], ey, alpha_y) + v["svy"]
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in (fz, kappa, alpha, gamma, pressure)))
    fx0 = mux = kxk = None
    if grid.has_longitudinal:
        dx = v["mux"] * fz
        kappa_x = kappa + v["shx"]
        ex = jnp.where(kappa_x > 0, v["ex_pos"], v["ex_neg"])  # at κx = 0 E has no effect
        fx0 = jnp.broadcast_to(
            sine_curve(dx, stiffness_factor(v["kxk"], v["cx"], dx), v["cx"], ex, kappa_x) + v["svx"], shape
        )
        mux, kxk = jnp.broadcast_to(v["mux"], shape), jnp.broadcast_to(v["kxk"], shape)
    return GridForces(
        fy0=jnp.broadcast_to(fy0, shape),
        muy=jnp.broadcast_to(v["muy"], shape),
        kya=jnp.broadcast_to(v["kya"], shape),
        fx0=fx0,
        mux=mux,
        kxk=kxk,
    )


def grid_from_model(
    model: MagicFormula,
    gamma: ArrayLike,
    fz: ArrayLike,
    pressure: ArrayLike | None = None,
    *,
    gamma_star: bool = False,
    a_mu: float = 1.0,
) -> CoefficientGrid:
    """Tabulate a Magic Formula model's pure-slip quantities on a (γ, Fz, p) grid.

    Args:
      model: The tyre.
      gamma: Inclination angles, rad, increasing.
      fz: Normal loads, N (> 0), increasing.
      pressure: Pressures, Pa, increasing; None gives the single node INFLPRES.
      gamma_star: Use γ* = sin γ (the ``alpha_star`` convention of `tyre.forces`).
      a_mu: Aμ of 4.E8.

    Returns:
      A grid whose `grid_forces` equals the model's pure-slip Fx0/Fy0 at its nodes (same ε, same sign rules).
      The coefficients are those at zero slip speed, so a file's LMUV (friction decay with slip speed) is not
      in the grid. A grid has no side (TYRESIDE): a car takes it as right-hand data, so a car's grid of a tyre
      measured on the left tabulates `right_hand(model)`.
    """
    p = model.params
    gamma = jnp.asarray(gamma, dtype=float)
    fz = jnp.asarray(fz, dtype=float)
    pressure = jnp.reshape(jnp.asarray(p["INFLPRES"] if pressure is None else pressure, dtype=float), (-1,))
    g, f, pr = jnp.meshgrid(gamma, fz, pressure, indexing="ij")
    sign = -1.0 if model.mirrored else 1.0
    g = sign * g
    fz0, dfz, dpi = common(p, f, pr, model.version)
    gs = jnp.sin(g) if gamma_star else g
    lmux, lmuy = p["LMUX"], p["LMUY"]
    lat = pure_lateral(
        p,
        f,
        jnp.zeros_like(f),
        gs,
        dfz,
        dpi,
        fz0,
        model.version,
        lmuy,
        mu_prime(lmuy, a_mu),
        "alpha_y",
    )
    lon = pure_longitudinal(p, f, jnp.zeros_like(f), g, dfz, dpi, model.version, lmux, mu_prime(lmux, a_mu))
    values = {k: jnp.broadcast_to(lat[k], f.shape) for k in LATERAL} | {
        k: jnp.broadcast_to(lon[k], f.shape) for k in LONGITUDINAL
    }
    if model.mirrored:  # Fy(α, γ) → −Fy(−α, −γ): the shifts and E± swap sign/roles
        values |= {
            "shy": -values["shy"],
            "svy": -values["svy"],
            "ey_pos": values["ey_neg"],
            "ey_neg": values["ey_pos"],
        }
    return CoefficientGrid(gamma=gamma, fz=fz, pressure=pressure, values=values)


def grid_from_table(gamma: ArrayLike, fz: ArrayLike, pressure: ArrayLike, **columns: ArrayLike) -> CoefficientGrid:
    """Assemble a grid from a flat table of per-condition fits (one row per (γ, Fz, p) bin, any order).

    Args:
      gamma, fz, pressure: Condition of each row (rad, N, Pa); together they must cover a full grid.
      **columns: One value per row for each quantity (see `CoefficientGrid.values`).

    Raises:
      ValueError: when the rows do not form a complete grid (a condition missing or repeated).
    """
    cond = [np.asarray(x, dtype=float).ravel() for x in (gamma, fz, pressure)]
    axes = [np.unique(c) for c in cond]
    idx = [np.searchsorted(a, c) for a, c in zip(axes, cond)]
    shape = tuple(len(a) for a in axes)
    count = np.zeros(shape, dtype=int)
    np.add.at(count, tuple(idx), 1)
    if not (count == 1).all():
        raise ValueError(
            f"table rows do not form a complete {shape[0]}x{shape[1]}x{shape[2]} (gamma, fz, "
            f"pressure) grid: {int((count == 0).sum())} missing, {int((count > 1).sum())} repeated"
        )
    values = {}
    for key, col in columns.items():
        arr = np.empty(shape)
        arr[tuple(idx)] = np.asarray(col, dtype=float).ravel()
        values[key] = jnp.asarray(arr)
    return CoefficientGrid(
        gamma=jnp.asarray(axes[0]), fz=jnp.asarray(axes[1]), pressure=jnp.asarray(axes[2]), values=values
    )


def save_grid(grid: CoefficientGrid, path: str | pathlib.Path) -> pathlib.Path:
    """Save a grid as ``.npz`` or ``.json`` (chosen by the suffix); floats round-trip exactly."""
    path = pathlib.Path(path)
    data = {"gamma": grid.gamma, "fz": grid.fz, "pressure": grid.pressure, **grid.values}
    if path.suffix == ".npz":
        np.savez(path, **{k: np.asarray(v) for k, v in data.items()})
    elif path.suffix == ".json":
        doc = {
            "format": "jaxlap.tyre.CoefficientGrid",
            "units": {"gamma": "rad", "fz": "N", "pressure": "Pa"},
            "axes_order": ["gamma", "fz", "pressure"],
            **{k: np.asarray(v, dtype=float).tolist() for k, v in data.items()},
        }
        path.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    else:
        raise ValueError(f"{path}: grid files must end in .npz or .json")
    return path


def _read_grid_arrays(path: pathlib.Path) -> dict[str, np.ndarray]:
    """The named float arrays of a grid file, or a ValueError naming the file when it cannot be read."""
    names = ("gamma", "fz", "pressure") + LATERAL + LONGITUDINAL
    if path.suffix not in (".npz", ".json"):
        raise ValueError(f"{path}: grid files must end in .npz or .json")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as npz:
                data = {k: np.asarray(npz[k], dtype=float) for k in npz.files}
        else:
            doc = json.loads(path.read_text(encoding="utf-8"))
            data = {k: np.asarray(v, dtype=float) for k, v in doc.items() if k in names}
    except (FileNotFoundError, IsADirectoryError, PermissionError):
        raise
    except Exception as err:  # zip, zlib, pickle-refusal, JSON and conversion errors: a corrupt file
        raise ValueError(f"{path}: not a readable coefficient grid file ({type(err).__name__}: {err})") from None
    missing = [k for k in ("gamma", "fz", "pressure") if k not in data]
    if missing:
        raise ValueError(f"{path}: not a coefficient grid file (no {', '.join(missing)} axis)")
    for key, value in data.items():
        if not np.isfinite(value).all():
            raise ValueError(f"{path}: grid quantity {key!r} has non-finite values")
    for key in ("gamma", "fz", "pressure"):
        if data[key].ndim != 1 or np.any(np.diff(data[key]) <= 0):
            raise ValueError(f"{path}: the {key} axis must be a strictly increasing 1-d array, got {data[key]}")
    return data


def load_grid(path: str | pathlib.Path) -> CoefficientGrid:
    """Load a grid written by `save_grid`.

    Raises:
      ValueError: A file that is not a readable grid (corrupt, missing axes, non-finite values, axes that do not
        increase, quantities of the wrong shape), naming the file.
    """
    path = pathlib.Path(path)
    data = _read_grid_arrays(path)
    axes = {k: jnp.asarray(data.pop(k)) for k in ("gamma", "fz", "pressure")}
    try:
        return CoefficientGrid(**axes, values={k: jnp.asarray(v) for k, v in data.items()}, name=path.name)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def scale_grip(tyre: MagicFormula | CoefficientGrid, factor: ArrayLike = 0.75):
    """Scale the friction (peak forces) of a tyre by ``factor`` without changing its slip stiffnesses.

    For a `MagicFormula` this multiplies LMUX and LMUY (so Dx, Dy and, with Aμ = 1, SVx, SVy scale by
    ``factor``, while Kxκ and Kyα stay the same because B = K/(C·D) grows); for a `CoefficientGrid`
    it multiplies μx, μy, SVx and SVy, which is the same change except for the small camber part SVyγ/Kyα
    of the MF 6.1 SHy (4.E27), which a grid cannot separate. Typical use: 0.75, because rig data
    over-predicts friction.

    Raises:
      ValueError: a concrete factor outside (0, `GRIP_SCALE_MAX`] (traced factors are not checked).
    """
    if not isinstance(factor, jax.core.Tracer):
        values = np.asarray(factor, dtype=float)
        if not is_multiplier(values):
            raise ValueError(
                f"scale_grip: factor must be a multiplier of the friction within (0, {GRIP_SCALE_MAX:g}] (0.75 for "
                f"75 %), got {values.tolist()!r}"
            )
    if isinstance(tyre, CoefficientGrid):
        values = {k: v * factor if k in _GRIP_SCALED else v for k, v in tyre.values.items()}
        return eqx.tree_at(lambda g: g.values, tyre, values)
    return replace(tyre, LMUX=tyre["LMUX"] * factor, LMUY=tyre["LMUY"] * factor)
