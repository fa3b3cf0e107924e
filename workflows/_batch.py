"""One deposition batch, as a Dask task: trials, stability, spectral and network identity."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import Deposition, Scene, run_trials
from mspackings.graphs import contacts_key
from mspackings.stability import analyze

__all__ = ["BatchResult", "run_batch"]


@dataclass(frozen=True)
class BatchResult:
    """One small record per trial of a batch (what a worker sends back)."""

    start: int
    converged: np.ndarray  # (B,) bool
    stable: np.ndarray  # (B,) bool
    positions: np.ndarray  # (B, n, 2)
    rattlers: np.ndarray  # (B, n) bool
    eigenvalues: np.ndarray  # (B, 2n), NaN-padded; NaN rows where not MS
    keys: tuple  # (B,) canonical keys, "" where not MS
    steps: np.ndarray  # (B,) int
    trial_seconds: float  # time spent in the trials
    classify_seconds: float  # time spent classifying them

    @property
    def size(self) -> int:
        return int(self.converged.size)


def run_batch(scene: dict, protocol: dict, seed: int, start: int, stop: int,
              mirror: bool = True) -> BatchResult:
    """Run trials ``start .. stop - 1`` and classify each; arguments are plain (picklable) data."""
    scene_obj = Scene.from_dict(scene)
    protocol_obj = Deposition.from_dict(protocol)
    t0 = time.perf_counter()
    trials = run_trials(scene_obj, seed, range(start, stop), protocol_obj)
    t1 = time.perf_counter()
    b, n = stop - start, scene_obj.n
    stable = np.zeros(b, dtype=bool)
    rattlers = np.zeros((b, n), dtype=bool)
    eigenvalues = np.full((b, 2 * n), np.nan)
    keys = [""] * b
    for row in range(b):
        if not trials.converged[row]:
            continue
        analysis = analyze(scene_obj, trials.positions[row])
        rattlers[row] = analysis.rattlers
        if analysis.stable:
            stable[row] = True
            eigenvalues[row, :analysis.eigenvalues.size] = analysis.eigenvalues
            keys[row] = contacts_key(scene_obj.species, analysis.rattlers, analysis.pair_contacts,
                                     analysis.wall_contacts, mirror=mirror)
    t2 = time.perf_counter()
    return BatchResult(start, trials.converged, stable, trials.positions, rattlers, eigenvalues,
                       tuple(keys), trials.steps, t1 - t0, t2 - t1)
