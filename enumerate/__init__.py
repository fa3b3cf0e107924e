"""Scenes, uniform random starts, the deposition kernels and protocol, relaxation, trials.

The engine turns a :class:`Scene` and a seed into relaxed packings (docs/model.md): uniform random
starts (:func:`random_start`), damped dynamics to the force threshold (:func:`relax`), and
reproducible batches of trials (:func:`run_trials`); the vibrated-bed protocol
(:class:`Vibrated`, :func:`run_chain`). The hard-disk limit, its vertices and the walk over
them, is the subpackage :mod:`mspackings.enumerate.hard`.

The model itself is public too, for the stability and graph layers (docs/model.md,
*Interactions* and *Scene*): the pair and wall laws (:func:`pair_force`, :func:`wall_force`, ...),
the kernels' parameter bundle :class:`Params` (``Scene.params``), the compiled kernels of a scene
(:func:`kernels_for`), a symmetric eigensolver whose bits depend on no BLAS build
(:func:`symmetric_eigen`), the boundary interface :class:`Boundary` with its registry
:data:`BOUNDARIES`, :func:`register_boundary` and the compiled :func:`displacement` it
dispatches, the model's boundary :class:`Walls`
(``Scene.cell``), and the project's compiler settings :func:`jit` with its on-disk cache
(:func:`compiled_before`, :func:`cache_folder`, :func:`cache_enabled`; :func:`precompile`
compiles parts of the batch kernel ahead). The compiled force field that kernels of the
higher layers call is :mod:`mspackings.enumerate.compiled`.
"""

from ._boundary import BOUNDARIES, Boundary, displacement
from ._boundary import register as register_boundary
from ._walls import Walls
from ._eigen import symmetric_eigen, symmetric_eigenvalues
from ._jit import cache_enabled, cache_folder, compiled_before, jit
from ._forcefield import ZERO_TOLERANCE_EPS, ZERO_TOLERANCE_GAMMA, zero_tolerance
from ._kernels import BATCH_PARTS, kernels_for, precompile
from ._model import (Params, pair_compliance, pair_energy, pair_force, pair_stiffness,
                     pair_stress, pair_touches, wall_compliance, wall_energy, wall_force,
                     wall_stiffness)
from ._relax import (TIME_STEP_FRACTION, Deposition, Relaxed, TimeStepError, Trials, minimize,
                     relax, run_trials, time_step)
from ._scene import START_COVERAGE, Scene, fmax_floor
from ._start import StartError, acceptance_rate, random_start, trial_rng
from ._vibrate import (STANDARD_GRAVITY, VIBRATED_TIME_STEP_FRACTION, Vibrated, run_chain,
                       run_vibrated, vibrate_cycle)

__all__ = [
    "Scene", "fmax_floor", "START_COVERAGE",
    "random_start", "acceptance_rate", "trial_rng", "StartError",
    "Deposition", "Relaxed", "Trials", "relax", "minimize", "run_trials", "time_step",
    "TimeStepError", "TIME_STEP_FRACTION",
    "zero_tolerance", "ZERO_TOLERANCE_GAMMA", "ZERO_TOLERANCE_EPS",
    "Params", "kernels_for", "precompile", "BATCH_PARTS", "jit", "compiled_before",
    "cache_folder", "cache_enabled",
    "symmetric_eigen", "symmetric_eigenvalues",
    "Boundary", "Walls", "BOUNDARIES", "register_boundary", "displacement",
    "pair_touches", "pair_energy", "pair_force", "pair_stiffness", "pair_stress", "pair_compliance",
    "wall_energy", "wall_force", "wall_stiffness", "wall_compliance",
    "Vibrated", "vibrate_cycle", "run_chain", "run_vibrated", "STANDARD_GRAVITY",
    "VIBRATED_TIME_STEP_FRACTION",
]
