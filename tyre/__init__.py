"""Pacejka Magic Formula 5.2 / 6.1 / 6.2 tyre models: .tir files, JAX evaluation, coefficient grids, grip scaling, and
fitting them to FSAE TTC test data (`read_ttc`, `segment`, `fit_ttc`).

All inputs and outputs use ISO-W axes and SI units (N, m, rad, Pa, m/s).
`tyre` imports no other jaxlap package.
"""

from ._bin_fit import BinFit as BinFit
from ._bin_fit import fit_bins as fit_bins
from ._coefficients import FRICTION_SCALES as FRICTION_SCALES
from ._coefficients import GRIP_SCALE_MAX as GRIP_SCALE_MAX
from ._coefficients import INCLINATION_MAX as INCLINATION_MAX
from ._coefficients import POSITIVE as POSITIVE
from ._coefficients import PRESSURE_COEFFICIENTS as PRESSURE_COEFFICIENTS
from ._coefficients import PRESSURE_SPAN as PRESSURE_SPAN
from ._coefficients import REQUIRED as REQUIRED
from ._coefficients import SLIP_ANGLE_MAX as SLIP_ANGLE_MAX
from ._conventions import as_measured as as_measured
from ._conventions import iso_to_sae as iso_to_sae
from ._conventions import mirror as mirror
from ._conventions import mirror_channels as mirror_channels
from ._conventions import right_hand as right_hand
from ._conventions import sae_to_iso as sae_to_iso
from ._conventions import without_labels as without_labels
from ._equations import forces as forces
from ._equations import lateral_force as lateral_force
from ._grid import CoefficientGrid as CoefficientGrid
from ._grid import GridForces as GridForces
from ._grid import grid_forces as grid_forces
from ._grid import grid_from_model as grid_from_model
from ._grid import grid_from_table as grid_from_table
from ._grid import interpolate as interpolate
from ._grid import load_grid as load_grid
from ._grid import save_grid as save_grid
from ._grid import scale_grip as scale_grip
from ._lm import least_squares as least_squares
from ._magic_formula import Forces as Forces
from ._magic_formula import MagicFormula as MagicFormula
from ._magic_formula import replace as replace
from ._mf_fit import GlobalFit as GlobalFit
from ._mf_fit import StageFit as StageFit
from ._mf_fit import fit_mf61 as fit_mf61
from ._segment import Bin as Bin
from ._segment import Segmentation as Segmentation
from ._segment import SegmentOptions as SegmentOptions
from ._segment import run_kind as run_kind
from ._segment import segment as segment
from ._tir import TirFile as TirFile
from ._tir import TirSection as TirSection
from ._tir import parse_tir as parse_tir
from ._tir import read_tir as read_tir
from ._tir_model import load_tir as load_tir
from ._tir_model import model_from_tir as model_from_tir
from ._tir_model import save_tir as save_tir
from ._tir_model import tested_range as tested_range
from ._tir_model import tir_text as tir_text
from ._ttc import TTCRun as TTCRun
from ._ttc import read_ttc as read_ttc
from ._ttc_fit import TyreFit as TyreFit
from ._ttc_fit import fit_ttc as fit_ttc
from ._ttc_fit import friction_parameters as friction_parameters
