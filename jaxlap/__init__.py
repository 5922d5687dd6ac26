"""jaxlap: a JAX-vectorised, differentiable lap time simulator (OpenLAP-compatible)."""

import solver as solver

from ._car import Car as Car
from ._track import Track as Track
from ._track import TrackInfo as TrackInfo
