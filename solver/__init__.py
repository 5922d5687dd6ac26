"""Point-mass quasi-steady-state lap solver (OpenLAP's model, in JAX).

The solver knows nothing about files: it takes a `Vehicle` and a `Track` (both PyTrees of SI numbers) and
computes the cornering envelope, the forward/backward speed passes and the lap result.
"""

from ._track import Track as Track
from ._vehicle import DriveType as DriveType
from ._vehicle import Vehicle as Vehicle
