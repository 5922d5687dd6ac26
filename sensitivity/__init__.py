"""Gradients, batched sweeps and bounded optimisation of any function of named parameters.

The engine knows nothing about cars: every tool takes a pure JAX function `f(theta, context)` of `theta` (name ->
array, SI units) and a `context` that is passed through unchanged (for jaxlap: the car and the track), and may
import no other jaxlap package. `jaxlap.sensitivities`, `jaxlap.sweep` and `jaxlap.optimise` wire it to the car.
"""

from ._compile import ONE_POINT_COMPILER_OPTIONS as ONE_POINT_COMPILER_OPTIONS
from ._compile import OnePointGradient as OnePointGradient
from ._compile import OnePointJit as OnePointJit
from ._compile import compile_or_default as compile_or_default
from ._compile import one_point_compiler_options as one_point_compiler_options
from ._gradients import FORWARD_INPUTS_PER_OUTPUT as FORWARD_INPUTS_PER_OUTPUT
from ._gradients import Mode as Mode
from ._gradients import central_differences as central_differences
from ._gradients import choose_mode as choose_mode
from ._gradients import elasticities as elasticities
from ._gradients import fd_steps as fd_steps
from ._gradients import input_size as input_size
from ._gradients import typical_effects as typical_effects
from ._gradients import value_and_jacobian as value_and_jacobian
from ._optimise import ADAM_LEARNING_RATE as ADAM_LEARNING_RATE
from ._optimise import INSET as INSET
from ._optimise import BoundMode as BoundMode
from ._optimise import History as History
from ._optimise import Method as Method
from ._optimise import Minimum as Minimum
from ._optimise import Tie as Tie
from ._optimise import apply_ties as apply_ties
from ._optimise import bound_mode_of as bound_mode_of
from ._optimise import check_box as check_box
from ._optimise import check_learning_rate as check_learning_rate
from ._optimise import minimise as minimise
from ._optimise import screened_starts as screened_starts
from ._optimise import tie as tie
from ._sweep import CHUNK_PER_DEVICE as CHUNK_PER_DEVICE
from ._sweep import SweepOutput as SweepOutput
from ._sweep import Wrap as Wrap
from ._sweep import cases as cases
from ._sweep import map_batch as map_batch
from ._sweep import qualified_name as qualified_name
