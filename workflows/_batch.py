"""Batches as Dask tasks (deposition trials, or cycles of vibrated chains), classified."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import Scene, Trials, Vibrated, precompile, run_chain, run_trials
from mspackings.graphs import contacts_key, distance_from, paired_distances
from mspackings.stability import SpectrumIndex, analyze, analyze_batch

from ._registry import protocol_from_dict

__all__ = ["BatchResult", "run_batch", "classify_packing", "ChainPart", "run_chain_part",
           "join_parts", "DEPOSITION_COMPILE_SHARES"]


def _compile_merge(scene: Scene) -> None:
    """Compile what the client's merge runs (the spectral look-up and Delta R) on made-up
    packings, so that the client reads it from the on-disk cache at its first merge instead
    of compiling it while the workers wait."""
    rng = np.random.default_rng(0)
    a, b = rng.random((2, 1, scene.n, 2))
    rattlers = np.zeros((1, scene.n), dtype=bool)
    index = SpectrumIndex()
    index.add(np.arange(1.0, 2 * scene.n + 1))
    index.find(np.arange(1.0, 2 * scene.n + 1))
    paired_distances(scene, a, b, rattlers, rattlers)
    distance_from(scene, a[0], rattlers_a=rattlers[0])(b[0], rattlers[0])


def _compile_newton_dynamics_and_merge(scene: dict) -> None:
    scene = Scene.from_dict(scene)  # as a batch rebuilds it, so the parts' types are the batch's
    precompile(scene, ("newton", "dynamics"))
    _compile_merge(scene)


def _compile_basin_start_and_ms_test(scene: dict) -> None:
    scene = Scene.from_dict(scene)
    precompile(scene, ("basin", "start"))
    analyze_batch(scene, np.empty((0, scene.n, 2)))  # an empty batch compiles, runs nothing


#: A deposition campaign's compile in two shares, for two workers to run at once on a machine's
#: first run (:attr:`._registry.ProtocolSpec.compile_shares`): the batch kernel's parts
#: (:func:`mspackings.enumerate.precompile`), the MS test and the client's merge kernels. On the
#: 2-core EPYC the shares take 12 s and 15 s in a process of their own (they overlap: the force
#: field, the Hessian and the eigensolver are in both), where one process compiling the batch
#: kernel and the MS test takes 23 s. Each worker then compiles the rest of the batch kernel,
#: which finds the parts compiled (5 s), and the client reads the merge's kernels.
DEPOSITION_COMPILE_SHARES = (_compile_newton_dynamics_and_merge,
                             _compile_basin_start_and_ms_test)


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


def classify_packing(scene_obj, positions, mirror):
    """(stable, rattlers (n,), eigenvalues (2n,) NaN-padded, network key or "") of a packing."""
    analysis = analyze(scene_obj, positions)
    eigenvalues = np.full(2 * scene_obj.n, np.nan)
    if not analysis.stable:
        return False, analysis.rattlers, eigenvalues, ""
    eigenvalues[:analysis.eigenvalues.size] = analysis.eigenvalues
    key = contacts_key(scene_obj.species, analysis.rattlers, analysis.pair_contacts,
                       analysis.wall_contacts, mirror=mirror, wall_names=analysis.wall_names)
    return True, analysis.rattlers, eigenvalues, key


def _classify(scene_obj, trials, mirror):
    """Stability, spectrum, rattlers and network key of each converged trial (what
    :func:`classify_packing` gives, the analysis of the whole batch in one compiled call)."""
    found = analyze_batch(scene_obj, trials.positions, trials.converged)
    eigenvalues = found.eigenvalues.copy()
    eigenvalues[~found.stable] = np.nan
    keys = [""] * trials.trial.size
    species = scene_obj.species
    for row in np.flatnonzero(found.stable):
        pairs, walls = found.contacts(row)
        keys[row] = contacts_key(species, found.rattlers[row], pairs, walls, mirror=mirror,
                                 wall_names=found.wall_names)
    return found.stable, found.rattlers, eigenvalues, tuple(keys)


def run_batch(scene: dict, protocol: dict, seed: int, start: int, stop: int,
              mirror: bool = True) -> BatchResult:
    """Run trials ``start .. stop - 1`` and classify each; arguments are plain (picklable) data
    (``protocol`` as a registered protocol's settings dict: any deposition-like protocol)."""
    scene_obj = Scene.from_dict(scene)
    protocol_obj = protocol_from_dict(protocol)
    t0 = time.perf_counter()
    trials = run_trials(scene_obj, seed, range(start, stop), protocol_obj)
    t1 = time.perf_counter()
    stable, rattlers, eigenvalues, keys = _classify(scene_obj, trials, mirror)
    t2 = time.perf_counter()
    return BatchResult(start, trials.converged, stable, trials.positions, rattlers, eigenvalues,
                       keys, trials.steps, t1 - t0, t2 - t1)


@dataclass(frozen=True)
class ChainPart:
    """Cycles ``j0 .. j1 - 1`` of some chains of the vibrated protocol, classified."""

    chains: tuple  # chain indices
    j0: int
    j1: int
    result: BatchResult  # rows ordered by trial index; ``start`` is unused (-1)
    trial: np.ndarray  # (B,) trial indices j K + c
    end: np.ndarray  # (len(chains), n, 2): where each chain's next cycle starts


def run_chain_part(scene: dict, protocol: dict, seed: int, chains: tuple, j0: int, j1: int,
                   starts=None, mirror: bool = True) -> ChainPart:
    """Cycles ``j0 .. j1 - 1`` of ``chains``; ``starts`` is the previous part (or its ``end``
    array, or ``None`` at cycle 0). Arguments are plain data, or a Dask future of a part."""
    scene_obj = Scene.from_dict(scene)
    protocol_obj = Vibrated.from_dict(protocol)
    if isinstance(starts, ChainPart):
        starts = starts.end
    t0 = time.perf_counter()
    parts, ends = [], []
    for row, c in enumerate(chains):
        trials, end = run_chain(scene_obj, seed, c, range(j0, j1), protocol_obj,
                                None if starts is None else starts[row])
        parts.append(trials)
        ends.append(end)
    trial = np.concatenate([p.trial for p in parts])
    order = np.argsort(trial, kind="stable")
    merged = Trials(trial[order], *(np.concatenate([getattr(p, f) for p in parts])[order]
                                    for f in ("positions", "converged", "max_force", "steps")))
    t1 = time.perf_counter()
    stable, rattlers, eigenvalues, keys = _classify(scene_obj, merged, mirror)
    t2 = time.perf_counter()
    result = BatchResult(-1, merged.converged, stable, merged.positions, rattlers, eigenvalues,
                         keys, merged.steps, t1 - t0, t2 - t1)
    return ChainPart(tuple(chains), j0, j1, result, merged.trial, np.array(ends))


def join_parts(parts, start: int) -> BatchResult:
    """One block of cycles from its parts (all chains): the trials from ``start`` on, in order."""
    trial = np.concatenate([p.trial for p in parts])
    order = np.argsort(trial, kind="stable")
    keep = order[trial[order] >= start]
    if keep.size and (trial[keep[0]] != start or np.any(np.diff(trial[keep]) != 1)):
        raise ValueError("chain parts do not cover a contiguous block of trials")

    def cat(name):
        return np.concatenate([getattr(p.result, name) for p in parts])[keep]
    keys = sum((p.result.keys for p in parts), ())
    return BatchResult(start, cat("converged"), cat("stable"), cat("positions"), cat("rattlers"),
                       cat("eigenvalues"), tuple(keys[i] for i in keep), cat("steps"),
                       sum(p.result.trial_seconds for p in parts),
                       sum(p.result.classify_seconds for p in parts))
