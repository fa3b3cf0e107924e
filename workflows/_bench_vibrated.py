"""The vibrated-bed benchmark: the cost of a cycle against a deposition trial, the time step's
effect on the state distribution, and the correlation of the states along a chain."""

from __future__ import annotations

import statistics
import time

import numpy as np

from mspackings.enumerate import (VIBRATED_TIME_STEP_FRACTION, Scene, Vibrated, run_trials,
                                  run_vibrated, time_step)
from mspackings.stability import SpectrumIndex

from ._bench_common import SCENE, machine, printer, state_ids
from ._estimators import outcome_counts, total_variation

__all__ = ["vibrated"]


def _cost(protocol, say) -> None:
    """ms per vibrated cycle against ms per deposition trial, N = 4 and N = 7."""
    k = protocol.chains
    say("\n[cost] ms per trial, medians of 5 interleaved chunks of "
        f"{2 * k} trials (a vibrated trial is one cycle)")
    for scene in (Scene(n=4, width=2.65), SCENE):
        run_vibrated(scene, 0, 1, protocol)  # compile
        run_trials(scene, 0, range(2))
        vib, dep = [], []
        for chunk in range(5):
            t = time.perf_counter()
            run_vibrated(scene, chunk + 1, 2, protocol)
            vib.append(1e3 * (time.perf_counter() - t) / (2 * k))
            t = time.perf_counter()
            run_trials(scene, chunk + 1, range(2 * k))
            dep.append(1e3 * (time.perf_counter() - t) / (2 * k))
        v, d = statistics.median(vib), statistics.median(dep)
        steps = sum(stage[3] for stage in protocol.stages(scene))
        say(f"  N={scene.n}: vibrated {v:.2f} ms ({steps} vibration steps a cycle), "
            f"deposition {d:.2f} ms; ratio {v / d:.2f}")


def vibrated(cycles: int = 300, out=None) -> None:
    """The vibrated-bed protocol against deposition: cost, time step, chain correlation.

    Parameters
    ----------
    cycles : int
        Cycles per chain of the time-step and correlation tables (N = 4, width 2.65).
    out : file, optional
        Where the tables go (default standard output).
    """
    say = printer(out)
    say(f"machine: {machine()}")
    protocol = Vibrated(small_diameter=4.0)
    k = protocol.chains
    say(f"protocol: {protocol.to_dict()}")
    _cost(protocol, say)

    small = Scene(n=4, width=2.65)
    say(f"\n[error vs run time: time step] N=4 width 2.65, {k} chains x {cycles} cycles each; "
        f"total variation distance of the state distribution between the two time steps, and "
        f"between the two halves of the chains of one run (half the sample: an upper level)")
    index = SpectrumIndex()
    ids = {}
    for dt in (time_step(small, VIBRATED_TIME_STEP_FRACTION),
               time_step(small, VIBRATED_TIME_STEP_FRACTION) / 2):
        t = time.perf_counter()
        trials = run_vibrated(small, 5, cycles, Vibrated(small_diameter=4.0, time_step=dt))
        seconds = time.perf_counter() - t
        ids[dt] = state_ids(small, trials, index)
        chain = trials.trial % k
        halves = total_variation(outcome_counts(ids[dt][chain < k // 2]),
                                 outcome_counts(ids[dt][chain >= k // 2]))
        say(f"  dt={dt:.4f}  {1e3 * seconds / trials.trial.size:.2f} ms/trial  "
            f"states {len(outcome_counts(ids[dt]))}  TV between chain halves {halves:.3f}")
    a, b = ids.values()
    tv = total_variation(outcome_counts(a), outcome_counts(b))
    say(f"  TV between the two time steps: {tv:.3f}")

    say("\n[chain correlation] chance that cycles j and j + lag of one chain give the same "
        "state (dt as above, the first run), against independent trials (sum of P^2)")
    chains = a.reshape(cycles, k)  # trial j K + c is row j, column c
    p = np.array(list(outcome_counts(a).values()), dtype=float)
    p /= p.sum()
    for lag in (1, 2, 5, 10):
        if lag < cycles:
            same = np.mean((chains[lag:] == chains[:-lag]) & (chains[lag:] >= 0))
            say(f"  lag {lag:3d}: {same:.3f}")
    say(f"  independent: {np.sum(p ** 2):.3f}")
