"""The Magic Formula 5.2 / 6.1 tyre model: the coefficient Module, its output record and `replace`.

The equations are in `_equations`, the coefficient table in `_coefficients`, the .tir conversion in `_tir_model`.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

from ._coefficients import (
    FITTYP_LABEL,
    FITTYP_VERSION,
    STIFFNESS_SIGN_KEYS,
    WRONG_STIFFNESS_SIGN,
    coefficient_problem,
    iso_w_cornering_stiffness,
    unusual_coefficient_note,
)
from ._tir import TirFile


class MagicFormula(eqx.Module):
    """A Magic Formula 5.2 / 6.1 tyre: coefficients as differentiable leaves, file metadata static.

    Attributes:
      params: Every numeric .tir value by its upper-case key, in SI units (0-d arrays or floats): coefficients,
        scaling factors, FNOMIN (N), UNLOADED_RADIUS (m), NOMPRES/INFLPRES (Pa), LONGVL (m/s), ...
      fittyp: FITTYP of the file (6, 21 = MF 5.2; 61, 62 = MF 6.1/6.2).
      tyreside: TYRESIDE as written, upper case ('LEFT', 'RIGHT', 'UNKNOWN', ...): the side the data was measured
        on. It does not change the evaluation; a car mirrors a 'LEFT' tyre for its right wheels (`right_hand`).
      mirrored: If True, the tyre is evaluated as its mirror image (see `mirror`).
      name: File name (or another label).
      source: Parsed file, kept for writing the model back; None for models built in code.
    """

    params: dict[str, Array | float]
    fittyp: int = eqx.field(static=True, default=61)
    tyreside: str = eqx.field(static=True, default="UNKNOWN")
    mirrored: bool = eqx.field(static=True, default=False)
    name: str = eqx.field(static=True, default="")
    source: TirFile | None = eqx.field(static=True, default=None)

    @property
    def version(self) -> int:
        """Magic Formula version of the equations: 52 or 61 (MF 6.2 evaluates Fx, Fy, Mz as 6.1)."""
        return FITTYP_VERSION[self.fittyp]

    @property
    def version_label(self) -> str:
        """The Magic Formula version the file declares: '5.2', '6.1' or '6.2'."""
        return FITTYP_LABEL[self.fittyp]

    def __getitem__(self, key: str):
        """Coefficient by its .tir name (case-insensitive)."""
        return self.params[key.upper()]

    def __contains__(self, key) -> bool:
        """Whether the model has the coefficient `key` (a .tir name, case-insensitive)."""
        return isinstance(key, str) and key.upper() in self.params


class Forces(eqx.Module):
    """Magic Formula outputs (ISO-W, SI), all broadcast to the shape of the inputs.

    Attributes:
      fx: Longitudinal force, combined slip, N.
      fy: Lateral force, combined slip, N.
      mz: Aligning moment, combined slip, N·m.
      mx: Overturning moment, N·m.
      my: Rolling-resistance moment, N·m (negative when rolling forward).
      fx0: Pure-slip longitudinal force, N.
      fy0: Pure-slip lateral force, N.
      mux: Longitudinal friction coefficient μx (4.E13).
      muy: Lateral friction coefficient μy (4.E23).
      kxk: Longitudinal slip stiffness Kxκ (4.E15), N.
      kya: Cornering stiffness Kyα (4.E25), N/rad.
      kyg: Camber stiffness Kyγ0 (4.E30), N/rad.
      trail: Pneumatic trail t (4.E73), m.
      mzr: Residual aligning torque Mzr (4.E75), N·m.
      re: Effective rolling radius, m.
    """

    fx: Array
    fy: Array
    mz: Array
    mx: Array
    my: Array
    fx0: Array
    fy0: Array
    mux: Array
    muy: Array
    kxk: Array
    kya: Array
    kyg: Array
    trail: Array
    mzr: Array
    re: Array


def replace(model: MagicFormula, **coefficients: ArrayLike) -> MagicFormula:
    """A copy of ``model`` with coefficients set by their .tir names, e.g. ``replace(model, LMUY=0.75)``.

    Warns where a concrete value is most likely in another unit (FNOMIN in kN, UNLOADED_RADIUS in mm:
    `unusual_coefficient_note`), or where the cornering stiffness coefficients leave it positive (SAE-signed
    data: `iso_w_cornering_stiffness`), as `load_tir` does.

    Raises:
      KeyError: for a name the model does not have.
      ValueError: for a concrete value that is not a finite number (text such as '3' included), FNOMIN or
        UNLOADED_RADIUS not > 0, a pressure coefficient (NOMPRES, INFLPRES) that is neither 0 nor a pressure in
        Pa, or a friction scale factor (LMUX, LMUY) outside (0, 5] (traced values are not checked).
    """
    changed = replace_checked(model, **coefficients)
    label = model.name or "model"
    for key, value in coefficients.items():
        note = None if isinstance(value, jax.core.Tracer) else unusual_coefficient_note(key.upper(), value)
        if note:
            warnings.warn(f"{label}: coefficient {note}", stacklevel=2)
    touched = {k.upper() for k in coefficients} & set(STIFFNESS_SIGN_KEYS)
    concrete = not any(isinstance(changed.params[k], jax.core.Tracer) for k in STIFFNESS_SIGN_KEYS)
    if touched and concrete and not iso_w_cornering_stiffness(changed.params):
        warnings.warn(f"{label}: {WRONG_STIFFNESS_SIGN}", stacklevel=2)
    return changed


def replace_checked(model: MagicFormula, **coefficients: ArrayLike) -> MagicFormula:
    """`replace` without its warnings (the errors stay): for a fitter, whose intermediate values may look odd and
    which judges its result itself."""
    label = model.name or "model"
    params = dict(model.params)
    for key, value in coefficients.items():
        name = key.upper()
        if name not in params:
            raise KeyError(f"{label} has no coefficient {key!r}")
        if not isinstance(value, jax.core.Tracer):
            try:  # a number, not its text ('3' converts to a float but is no JAX array)
                finite = np.asarray(value).dtype.kind in "iuf" and bool(np.all(np.isfinite(np.asarray(value, float))))
            except (TypeError, ValueError):
                finite = False
            if not finite:
                raise ValueError(f"{label}: coefficient {name} must be a finite number, got {value!r}")
            problem = coefficient_problem(name, value)
            if problem:
                raise ValueError(f"{label}: coefficient {name} = {problem}")
        params[name] = jnp.asarray(value)
    return eqx.tree_at(lambda m: m.params, model, params)
