"""Four-wheel steady-state cornering model: yaw moment diagrams, stability derivatives and the steady-state μ.

The load-transfer chassis model (`Chassis`, `evaluate`), the lateral-acceleration fixed point (`steady_state`,
implicit derivatives), yaw moment diagrams (`diagram`), stability/control derivatives (`derivatives`) and the
speed-weighted steady-state friction coefficient (`steady_mu`) that the point-mass lap uses. ISO 8855 axes, SI
units, radians. Imports `tyre` only.
"""

from ._chassis import Chassis as Chassis
from ._chassis import static_loads as static_loads
from ._diagram import DERIVATIVE_NAMES as DERIVATIVE_NAMES
from ._diagram import MIN_SPEED as MIN_SPEED
from ._diagram import Diagram as Diagram
from ._diagram import Point as Point
from ._diagram import derivatives as derivatives
from ._diagram import diagram as diagram
from ._diagram import grid as grid
from ._diagram import speed_error as speed_error
from ._diagram import steady_state as steady_state
from ._model import Output as Output
from ._model import evaluate as evaluate
from ._numerics import G as G
from ._solve import Options as Options
from ._steady_mu import SteadyMu as SteadyMu
from ._steady_mu import speed_weights as speed_weights
from ._steady_mu import steady_mu as steady_mu
