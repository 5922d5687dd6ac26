"""The lap's result code and the solver's own input checks (finite numbers, positive mesh spacing)."""

import dataclasses

import equinox as eqx
import jax.numpy as jnp

from ._mesh import Mesh
from ._vehicle import Vehicle


class LapStatus(eqx.Enumeration):
    """Why a lap did or did not complete (a JAX value: works under jit and vmap)."""

    ok = "lap completed"
    cannot_complete = "the car cannot complete the track: its speed drops to zero"
    drag_not_converged = "the drag-compensation loop of the cornering envelope did not converge"
    invalid_input = "an input is not a finite number, or the mesh spacing is not positive"
    parameter_out_of_range = "a parameter is out of its allowed range"


def inputs_valid(vehicle: Vehicle, track: Mesh) -> jnp.ndarray:
    """True when every vehicle leaf is finite and every mesh spacing is > 0 (a boolean scalar, vmap-able)."""
    leaves = [
        jnp.ravel(jnp.asarray(getattr(vehicle, f.name)))
        for f in dataclasses.fields(vehicle)
        if not f.metadata.get("static", False)
    ]
    return jnp.all(jnp.isfinite(jnp.concatenate(leaves))) & jnp.all(track.dx > 0)
