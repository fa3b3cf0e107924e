"""The state-distribution benchmarks: the engine against plain MD on the same trials
(``distribution``) and against an earlier commit's engine (``change``).

A change that alters trajectories (time step, settling test, start sampler) cannot be checked
trial by trial, since trajectories are chaotic: it is checked by the distribution of outcomes
it gives, on large samples (:func:`._estimators.chi_square`, :func:`._estimators.total_variation`).
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

from mspackings.enumerate import Deposition, Scene, run_trials
from mspackings.stability import SpectrumIndex

from ._bench_common import DISTRIBUTION_SCENES, machine, printer, state_ids
from ._cli_base import UsageError
from ._estimators import chi_square, outcome_counts, sampling_level, total_variation

__all__ = ["CHANGE_FORCE_SLACK", "distribution", "change", "load_engine"]

#: Force tolerance of :func:`change`'s classification, in fmax: another engine's force kernel
#: rounds differently (each contact force is a difference of numbers near 1, good to about
#: ulp(1) = 2.2e-16), so a packing it stopped just below fmax may lie a few 1e-17 above it by
#: this engine's forces (measured: up to 1.008 fmax, 0.5 % of N = 7 trials of an engine whose
#: force kernel had another form); 1.1 fmax covers six contacts at 1.7e-16 each.
CHANGE_FORCE_SLACK = 1.1


def _outcome_line(ids) -> str:
    return f"not MS {int(np.sum(ids == -1))}  unconverged {int(np.sum(ids == -2))}"


def distribution(which: str = "n7", trials: int | None = None, seed: int = 2026,
                 out=None) -> float:
    """The engine's state distribution against plain MD's (``newton=False``) on the same trials.

    Parameters
    ----------
    which : {"n5", "n7"}
        The scene (:data:`._bench_common.DISTRIBUTION_SCENES`).
    trials : int, optional
        Default: the scene's (150,000 at N = 5, 100,000 at N = 7).
    seed : int
    out : file, optional
        Where the lines go (default standard output).

    Returns
    -------
    float
        The chi-square's p-value.
    """
    say = printer(out)
    kwargs, default = DISTRIBUTION_SCENES[which]
    scene, trials = Scene(**kwargs), trials or default
    say(f"machine: {machine()}")
    say(f"scene: {kwargs}, seed {seed}, {trials} trials; engine against plain MD (newton=False)")
    index = SpectrumIndex()
    ids = {}
    for name, protocol in (("engine", Deposition()), ("plain MD", Deposition(newton=False))):
        t = time.perf_counter()
        res = run_trials(scene, seed, range(trials), protocol)
        seconds = time.perf_counter() - t
        ids[name] = state_ids(scene, res, index, outcomes=True)
        say(f"  {name:8s} {trials / seconds:8.1f} trials/s  median steps "
            f"{np.median(res.steps):.0f}  {_outcome_line(ids[name])}")
    a, b = ids["engine"], ids["plain MD"]
    stat, dof, p = chi_square(a, b)
    say(f"  states seen {len(outcome_counts(np.concatenate([a, b])))}; "
        f"trials in another outcome than plain MD's: {int(np.sum(a != b))}")
    say(f"  chi-square {stat:.2f} on {dof} degrees of freedom (rare outcomes pooled): p = {p:.3g}")
    return p


def load_engine(folder):
    """The ``enumerate`` package of an earlier commit, unpacked in ``folder`` (by ``git archive
    REV enumerate | tar -x -C folder``), imported under a name of its own."""
    root = Path(folder) / "enumerate"
    init = root / "__init__.py"
    if not init.is_file():
        raise UsageError(f"--before: {folder!s} holds no enumerate/__init__.py; make it with "
                         f"git archive REV enumerate | tar -x -C {folder!s}")
    name = "mspackings_before_enumerate"
    spec = importlib.util.spec_from_file_location(name, init,
                                                  submodule_search_locations=[str(root)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def change(before: str, which: str = "n7", trials: int | None = None, seed: int = 4242,
           out=None) -> float:
    """The state distribution of the engine against that of an earlier commit's engine.

    For a change that alters trajectories: each engine runs ``trials`` deposition trials of the
    scene on a seed of its own (independent samples), the packings of both are classified by
    this commit's MS test (force tolerance :data:`CHANGE_FORCE_SLACK` fmax, for the other
    engine's rounding) and spectral index, and the outcome counts (states, not MS, unconverged)
    are compared by a chi-square with rare outcomes pooled and by their total-variation
    distance beside its sampling level.

    Parameters
    ----------
    before : str
        A folder holding the earlier commit's ``enumerate/`` (:func:`load_engine`).
    which, trials, seed, out
        As for :func:`distribution`; the earlier engine runs on ``seed``, this one on
        ``seed + 1``.

    Returns
    -------
    float
        The chi-square's p-value.
    """
    say = printer(out)
    old = load_engine(before)
    kwargs, default = DISTRIBUTION_SCENES[which]
    trials = trials or default
    say(f"machine: {machine()}")
    say(f"scene: {kwargs}, {trials} trials each; engine of {before} on seed {seed}, this "
        f"engine on seed {seed + 1}")
    scene = Scene(**kwargs)
    index = SpectrumIndex()
    ids = {}
    for name, engine, s in (("before", old, seed), ("now", None, seed + 1)):
        t = time.perf_counter()
        if engine is None:
            res = run_trials(scene, s, range(trials))
        else:
            res = engine.run_trials(engine.Scene(**kwargs), s, range(trials))
        seconds = time.perf_counter() - t
        ids[name] = state_ids(scene, res, index, outcomes=True,
                              force_tolerance=CHANGE_FORCE_SLACK * scene.fmax)
        say(f"  {name:6s} {trials / seconds:8.1f} trials/s  median steps "
            f"{np.median(res.steps):.0f}  states {len(outcome_counts(ids[name]))}  "
            f"{_outcome_line(ids[name])}")
    a, b = ids["before"], ids["now"]
    counts_a = outcome_counts(a)
    null = sampling_level(np.random.default_rng(0), counts_a)
    stat, dof, p = chi_square(a, b)
    say(f"  TV {total_variation(counts_a, outcome_counts(b)):.4f} (sampling level {null:.4f}); "
        f"chi-square {stat:.2f} on {dof} degrees of freedom (rare outcomes pooled): p = {p:.3g}")
    return p
