"""Axis conventions: SAE (Calspan/TTC data) ↔ ISO-W (Magic Formula), left/right tyre mirroring, and the side a car's
tyre data stands for (TYRESIDE)."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

from ._magic_formula import MagicFormula

# Channels whose sign flips between SAE (z down) and ISO-W (z up); FZ becomes positive for compression
# in ISO-W;
# FX, MX, IA (inclination), SL (slip ratio) are unchanged.
_SAE_ISO_FLIP = ("alpha", "fy", "mz", "my")
_CHANNELS = ("fz", "kappa", "alpha", "gamma", "fx", "fy", "mx", "my", "mz")
# Channels that change sign under a mirror reflection in the wheel's x-z plane (y → −y).
_MIRROR_FLIP = ("alpha", "gamma", "fy", "mx", "mz")


def _convert(channels: dict[str, ArrayLike], flip: tuple[str, ...]) -> dict[str, Array]:
    unknown = set(channels) - set(_CHANNELS)
    if unknown:
        raise ValueError(f"unknown channel(s) {sorted(unknown)}; expected some of {_CHANNELS}")
    return {k: -jnp.asarray(v) if k in flip else jnp.asarray(v) for k, v in channels.items()}


def sae_to_iso(**channels: ArrayLike) -> dict[str, Array]:
    """Convert SAE-axis channels (TTC/Calspan: z down, FZ < 0 under load) to ISO-W.

    Args:
      **channels: Any of ``fz, kappa, alpha, gamma, fx, fy, mx, my, mz`` (SI, radians).

    Returns:
      The same channels in ISO-W: α, Fy, Mz and My change sign, Fz becomes |Fz|, the others are unchanged.
    """
    out = _convert(channels, _SAE_ISO_FLIP)
    if "fz" in out:
        out["fz"] = jnp.abs(out["fz"])
    return out


def iso_to_sae(**channels: ArrayLike) -> dict[str, Array]:
    """Convert ISO-W channels to the SAE axes (the inverse of `sae_to_iso`; Fz becomes −Fz, i.e. negative)."""
    out = _convert(channels, _SAE_ISO_FLIP)
    if "fz" in out:
        out["fz"] = -jnp.abs(out["fz"])
    return out


def mirror_channels(**channels: ArrayLike) -> dict[str, Array]:
    """Mirror ISO-W channels between a left and a right tyre (reflection in the wheel's x-z plane).

    α, γ, Fy, Mx and Mz change sign; Fz, κ, Fx and My are unchanged. Applying it twice is the identity.
    """
    return _convert(channels, _MIRROR_FLIP)


def mirror(model: eqx.Module) -> eqx.Module:
    """The mirror image of a tyre model (a left tyre from a right one and vice versa).

    The returned model evaluates Fy(α, γ) as −Fy(−α, −γ) of the original (likewise Mz), with TYRESIDE swapped
    between 'LEFT' and 'RIGHT'. Mirroring twice gives the original model.
    """
    side = {"LEFT": "RIGHT", "RIGHT": "LEFT"}.get(model.tyreside, model.tyreside)
    return dataclasses.replace(model, mirrored=not model.mirrored, tyreside=side)


def right_hand(model):
    """The tyre as a car's right-hand tyre, whose mirror image the left wheels get.

    A `MagicFormula` whose TYRESIDE is 'LEFT' (data measured on a left tyre, MF-Tyre's meaning of the label) is
    mirrored (`mirror`, which relabels it 'RIGHT'); any other model (TYRESIDE 'RIGHT' or none, a `CoefficientGrid`,
    which has no side) is right-hand data as it is. `mirror` changes data and label together, so a labelled tyre
    and its mirror image give the same car; only an unlabelled tyre's mirror image gives another one.
    """
    if isinstance(model, MagicFormula) and model.tyreside == "LEFT":
        return mirror(model)
    return model


def as_measured(model: MagicFormula) -> MagicFormula:
    """The unmirrored model, TYRESIDE naming the side it was measured on, that is the same tyre as `model` on each
    wheel of a car (`right_hand` gives the same model for both): what a .tir file can hold."""
    right = right_hand(model)
    return dataclasses.replace(mirror(right), tyreside="LEFT") if right.mirrored else right


def without_labels(model):
    """The car's right-hand tyre (`right_hand`) without its labels (file name, parsed source, TYRESIDE), which
    then no longer change its forces.

    Two cars whose tyres differ only by these labels then share one compiled function. A `CoefficientGrid` loses
    its name; None is returned as it is.
    """
    if isinstance(model, MagicFormula):
        return dataclasses.replace(right_hand(model), name="", source=None, tyreside="UNKNOWN")
    if model is not None and model.name:  # a CoefficientGrid
        return dataclasses.replace(model, name="")
    return model
