"""jaxlap: a JAX-vectorised, differentiable lap time simulator (OpenLAP-compatible).

Typical use:

    import jaxlap
    car = jaxlap.load_vehicle(jaxlap.examples.vehicle)
    track = jaxlap.load_track(jaxlap.examples.track)
    result = jaxlap.simulate(car, track)
    result.lap_time, result.sector_times, result.channels["speed"]

The five packages: `tyre` (Magic Formula, coefficient grids, TTC fitting), `ymd` (the four-wheel model, yaw
moment diagrams, steady-state mu), `solver` (the point-mass lap), `sensitivity` (gradients, batched sweeps,
optimisation) and `jaxlap` (this one: the car, the file readers, the API, plots and the CLI). `jaxlap.solver` and
`jaxlap.tyre` are the first two; `import ymd` and `import sensitivity` give the others.
"""

from importlib.metadata import version as _version

import solver as solver
import tyre as tyre

from . import examples as examples
from ._api import Lap as Lap
from ._api import lap_time as lap_time
from ._api import load_track as load_track
from ._api import load_vehicle as load_vehicle
from ._api import simulate as simulate
from ._api import solve as solve
from ._car import Car as Car
from ._optimise import Optimised as Optimised
from ._optimise import Polish as Polish
from ._optimise import optimise as optimise
from ._parameters import PARAMETER_NAMES as PARAMETER_NAMES
from ._parameters import Parameter as Parameter
from ._params import parameter_info as parameter_info
from ._params import params as params
from ._params import with_params as with_params
from ._result import LapResult as LapResult
from ._sensitivity import Sensitivities as Sensitivities
from ._sensitivity import sensitivities as sensitivities
from ._sweep import SweepResult as SweepResult
from ._sweep import sweep as sweep
from ._track import Track as Track
from ._track import TrackInfo as TrackInfo
from ._tyre_fit_report import fitted_friction as fitted_friction
from ._ymd import steady_mu as steady_mu
from ._ymd import yaw_moment_diagram as yaw_moment_diagram
from .io.saved import load as load_saved  # noqa: F401  (public name: jaxlap.load_saved)
from .io.saved import save as save

__version__ = _version("jaxlap")
