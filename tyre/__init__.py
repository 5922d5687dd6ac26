"""Pacejka Magic Formula 5.2 / 6.1 tyre models: .tir files, JAX evaluation, coefficient grids, grip scaling.

All inputs and outputs use ISO-W axes and SI units (N, m, rad, Pa, m/s).
`tyre` imports no other jaxlap package.
"""

from ._coefficients import REQUIRED as REQUIRED
from ._conventions import iso_to_sae as iso_to_sae
from ._conventions import mirror as mirror
from ._conventions import mirror_channels as mirror_channels
from ._conventions import sae_to_iso as sae_to_iso
from ._equations import forces as forces
from ._grid import CoefficientGrid as CoefficientGrid
from ._grid import GridForces as GridForces
from ._grid import grid_forces as grid_forces
from ._grid import grid_from_model as grid_from_model
from ._grid import grid_from_table as grid_from_table
from ._grid import interpolate as interpolate
from ._grid import load_grid as load_grid
from ._grid import save_grid as save_grid
from ._grid import scale_grip as scale_grip
from ._magic_formula import Forces as Forces
from ._magic_formula import MagicFormula as MagicFormula
from ._magic_formula import replace as replace
from ._tir import TirFile as TirFile
from ._tir import TirSection as TirSection
from ._tir import parse_tir as parse_tir
from ._tir import read_tir as read_tir
from ._tir_model import load_tir as load_tir
from ._tir_model import model_from_tir as model_from_tir
from ._tir_model import save_tir as save_tir
from ._tir_model import tir_text as tir_text
