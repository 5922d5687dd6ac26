"""Point-mass quasi-steady-state lap solver (OpenLAP's model, in JAX).

The solver knows nothing about files: it takes a `Vehicle` and a `Mesh` (both PyTrees of SI numbers) and
computes the cornering envelope, the forward/backward speed passes and the lap result.
"""

from ._checks import LapStatus as LapStatus
from ._checks import inputs_valid as inputs_valid
from ._drag import DragResult as DragResult
from ._drag import drag_limited_top_speed as drag_limited_top_speed
from ._drag import straight_line as straight_line
from ._envelope import Envelope as Envelope
from ._envelope import cornering_envelope as cornering_envelope
from ._ggv import GGV as GGV
from ._ggv import ggv as ggv
from ._ggv import ggv_speeds as ggv_speeds
from ._lap import CHANNEL_UNITS as CHANNEL_UNITS
from ._lap import LapSolution as LapSolution
from ._lap import solve_lap as solve_lap
from ._mesh import Mesh as Mesh
from ._numerics import G as G
from ._powertrain import SPEED_STEP as SPEED_STEP
from ._powertrain import GearCurves as GearCurves
from ._powertrain import TractiveTable as TractiveTable
from ._powertrain import best_gear as best_gear
from ._powertrain import check_smoothing as check_smoothing
from ._powertrain import engine_force as engine_force
from ._powertrain import engine_state as engine_state
from ._powertrain import gear_curves as gear_curves
from ._powertrain import gear_forces as gear_forces
from ._powertrain import rev_limited_top_speed as rev_limited_top_speed
from ._powertrain import shift_points as shift_points
from ._powertrain import speed_grid_points as speed_grid_points
from ._powertrain import tractive_table as tractive_table
from ._vehicle import VEHICLE_NUMBERS as VEHICLE_NUMBERS
from ._vehicle import DriveType as DriveType
from ._vehicle import Vehicle as Vehicle
