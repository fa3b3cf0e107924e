"""Mechanical stability: Hessian, dynamical matrix, rattlers, the MS test, spectral identity.

:func:`analyze` decides whether a relaxed packing is mechanically stable (docs/model.md) and gives
its spectrum over the non-rattlers (:func:`analyze_batch` for a batch in one compiled call); :func:`same_spectrum` and :class:`SpectrumIndex` identify
states by that spectrum; :func:`stiffness_threshold` follows a packing in gamma to its gamma*; :func:`soften` carries a
hard-disk vertex to the scene's gamma; :func:`saddles_of` finds the index-1 saddles next to a
state and the states on their far sides, and :func:`escape_moves` looks for neighbouring states.
"""

from ._analysis import (FORCE_SLACK, RATTLER_WEIGHT, ZERO_TOLERANCE_EPS,
                        ZERO_TOLERANCE_GAMMA, Analyses, Analysis, analyze, analyze_batch,
                        contacts, dynamical_matrix, hessian, zero_tolerance)
from ._carry import ESCAPE_AMPLITUDES, ESCAPE_MODES, degenerate_bases, escape_moves, soften
from ._saddles import SADDLE_FORCE, SADDLE_ITER, SADDLE_TRUST, Saddle, follow_mode, saddles_of
from ._spectrum import SPECTRUM_TOLERANCE, SpectrumIndex, same_spectrum
from ._stiffness import (BISECTION_TOLERANCE, MAX_LOG_STEP, REARRANGEMENT, StiffnessPath,
                         stiffness_threshold)

__all__ = [
    "hessian", "dynamical_matrix", "contacts", "analyze", "Analysis", "analyze_batch", "Analyses",
    "zero_tolerance",
    "RATTLER_WEIGHT", "ZERO_TOLERANCE_GAMMA", "ZERO_TOLERANCE_EPS", "FORCE_SLACK",
    "same_spectrum", "SpectrumIndex", "SPECTRUM_TOLERANCE",
    "soften", "degenerate_bases", "escape_moves", "ESCAPE_MODES", "ESCAPE_AMPLITUDES",
    "saddles_of", "follow_mode", "Saddle", "SADDLE_TRUST", "SADDLE_ITER", "SADDLE_FORCE",
    "stiffness_threshold", "StiffnessPath", "MAX_LOG_STEP", "BISECTION_TOLERANCE", "REARRANGEMENT",
]
