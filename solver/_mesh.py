"""The meshed track the lap solver integrates over."""

import equinox as eqx
from jaxtyping import Array, Float, Int

from ._forces import Road, road


class Mesh(eqx.Module):
    """A track mesh: one value per mesh point (n points), SI units and radians.

    Every array is a leaf (including the spacing), so a track of another length but the same number of points
    does not recompile the solver. For a closed track the point after the last one is the first one again.

    Attributes:
      distance: Distance of each point from the start, m, shape (n,).
      dx: Length of the segment from each point to the next, m, shape (n,). OpenLAP repeats the last spacing,
        so a closed lap integrates one segment past the closing point.
      curvature: Path curvature, 1/m, left turns positive, shape (n,).
      elevation: Elevation, m, shape (n,).
      inclination: Road grade angle, rad, positive uphill, shape (n,).
      banking: Banking angle, rad (OpenLAP sign: positive banking helps right-hand corners), shape (n,).
      grip: Track grip factor multiplying the tyre friction, -, shape (n,).
      sector: Sector number of each point (1-based), shape (n,).
      closed: True for a closed circuit (periodic lap), False for an open track (standing start) (static).
    """

    distance: Float[Array, " n"]
    dx: Float[Array, " n"]
    curvature: Float[Array, " n"]
    elevation: Float[Array, " n"]
    inclination: Float[Array, " n"]
    banking: Float[Array, " n"]
    grip: Float[Array, " n"]
    sector: Int[Array, " n"]
    closed: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        shapes = {
            name: getattr(getattr(self, name), "shape", None)
            for name in (
                "distance",
                "dx",
                "curvature",
                "elevation",
                "inclination",
                "banking",
                "grip",
                "sector",
            )
        }
        if len(set(shapes.values())) != 1:
            raise ValueError(f"Mesh arrays must all have the same shape (n,), got {shapes}")
        shape = shapes["distance"]
        if shape is None or len(shape) != 1 or shape[0] < 2:
            raise ValueError(f"Mesh needs at least 2 mesh points in 1-D arrays, got shape {shape}")

    @property
    def road(self) -> Road:
        """The grade and bank of every point as cosines and sines (`Road`)."""
        return road(self.inclination, self.banking)

    @property
    def n_points(self) -> int:
        """Number of mesh points."""
        return self.distance.shape[0]
