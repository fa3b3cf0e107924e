"""Scenes, uniform random starts, the deposition kernels and protocol, relaxation, trials.

The engine turns a :class:`Scene` and a seed into relaxed packings (MODEL.md): uniform random
starts (:func:`random_start`), damped dynamics to the force threshold (:func:`relax`), and
reproducible batches of trials (:func:`run_trials`); the vibrated-bed protocol
(:class:`Vibrated`, :func:`run_chain`).
"""

from ._kernels import ZERO_TOLERANCE_EPS, ZERO_TOLERANCE_GAMMA, zero_tolerance
from ._relax import (TIME_STEP_FRACTION, Deposition, Relaxed, TimeStepError, Trials, minimize,
                     relax, run_trials, time_step)
from ._scene import START_COVERAGE, Scene, fmax_floor
from ._start import StartError, acceptance_rate, random_start, trial_rng
from ._vibrate import STANDARD_GRAVITY, Vibrated, run_chain, run_vibrated, vibrate_cycle

__all__ = [
    "Scene", "fmax_floor", "START_COVERAGE",
    "random_start", "acceptance_rate", "trial_rng", "StartError",
    "Deposition", "Relaxed", "Trials", "relax", "minimize", "run_trials", "time_step",
    "TimeStepError", "TIME_STEP_FRACTION",
    "zero_tolerance", "ZERO_TOLERANCE_GAMMA", "ZERO_TOLERANCE_EPS",
    "Vibrated", "vibrate_cycle", "run_chain", "run_vibrated", "STANDARD_GRAVITY",
]
