"""The full track: the solver's mesh plus the map and the descriptive information."""

import equinox as eqx
import jax
import numpy as np
from jaxtyping import Array, Float, Int

import solver


class TrackInfo(eqx.Module):
    """Descriptive fields of an OpenTRACK file (all static strings)."""

    name: str = eqx.field(static=True, default="track")
    country: str = eqx.field(static=True, default="")
    city: str = eqx.field(static=True, default="")
    type: str = eqx.field(static=True, default="")
    config: str = eqx.field(static=True, default="Closed")
    direction: str = eqx.field(static=True, default="Forward")
    mirror: str = eqx.field(static=True, default="Off")
    source: str = eqx.field(static=True, default="")
    mode: str = eqx.field(static=True, default="shape data")
    #: A logged-data track's curvature source ("latacc" or "yaw") and smoothing window, s ("" and 0: shape data).
    log_mode: str = eqx.field(static=True, default="")
    filter_dt: float = eqx.field(static=True, default=0.0)


class Track(eqx.Module):
    """A meshed track ready for the lap solver.

    Attributes:
      mesh: The solver's view (`solver.Mesh`): distance, dx, curvature, elevation, inclination, banking,
        grip factor and sector per mesh point.
      x: Map X coordinate per point, m.
      y: Map Y coordinate per point, m.
      apex: Indices (0-based) of the geometric apexes (local maxima of |curvature|).
      mesh_size: Nominal mesh spacing, m.
      info: Names and settings from the file.
      n_sectors: Number of sectors, the largest of `mesh.sector` (static, so it is known under `jax.jit` and
        `jax.vmap`; counted at construction when not given).
    """

    mesh: solver.Mesh
    x: Float[Array, " n"]
    y: Float[Array, " n"]
    apex: Int[Array, " n_apex"]
    mesh_size: Float[Array, ""]
    info: TrackInfo = TrackInfo()
    n_sectors: int = eqx.field(static=True, default=None)

    def __post_init__(self):
        if self.n_sectors is None:
            if isinstance(self.mesh.sector, jax.core.Tracer):
                raise ValueError("a jaxlap.Track built from traced arrays needs n_sectors (the number of sectors)")
            self.n_sectors = int(np.asarray(self.mesh.sector).max())  # on the host: a jnp reduction compiles

    @property
    def n_points(self) -> int:
        """Number of mesh points."""
        return self.mesh.n_points

    @property
    def length(self) -> Float[Array, ""]:
        """Track length (distance of the last mesh point), m."""
        return self.mesh.distance[-1]

    @property
    def distance(self) -> Float[Array, " n"]:
        """Distance of each mesh point from the start, m."""
        return self.mesh.distance

    @property
    def curvature(self) -> Float[Array, " n"]:
        """Curvature per mesh point, 1/m, left positive."""
        return self.mesh.curvature

    @property
    def elevation(self) -> Float[Array, " n"]:
        """Elevation per mesh point, m."""
        return self.mesh.elevation

    @property
    def closed(self) -> bool:
        """True for a closed circuit."""
        return self.mesh.closed

    @property
    def name(self) -> str:
        """Track name."""
        return self.info.name
