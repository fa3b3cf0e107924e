"""What the benchmarks share: the machine line, the scenes, the printer and the classification
of trials into outcomes (:mod:`.bench` lists the benchmarks)."""

from __future__ import annotations

import os
import platform
import sys

import numpy as np

from mspackings.enumerate import Scene
from mspackings.stability import analyze

__all__ = ["SCENE", "DISTRIBUTION_SCENES", "machine", "printer", "state_ids"]

#: The experiment's N = 7 scene at the paper's stiffness: the engine benchmarks' scene.
SCENE = Scene(n=7, width=4.25314, gamma=1.85e-3, fmax=1e-14)

#: The large-sample scenes of the state-distribution benchmarks: (scene keywords, trials).
DISTRIBUTION_SCENES = {
    "n5": (dict(n=5, width=2.65, height=6.0), 150_000),
    "n7": (dict(n=7, width=4.25314, height=4.25314), 100_000),
}


def machine() -> str:
    """One line naming the CPU, its logical cores, Python and the OS (every table prints it)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (f"{cpu}; {os.cpu_count()} logical cores; Python {platform.python_version()}; "
            f"{platform.system()}")


def printer(out=None):
    """A ``print`` into ``out`` (default: standard output at call time), flushed at each line
    so that a long benchmark shows its tables as they come."""
    def say(*args):
        print(*args, file=sys.stdout if out is None else out, flush=True)
    return say


def state_ids(scene, trials, index, outcomes: bool = False,
              force_tolerance: float | None = None) -> np.ndarray:
    """The state of each trial by spectrum in a shared :class:`~mspackings.stability.SpectrumIndex`.

    -1 marks a trial that is not converged or not MS; with ``outcomes``, -2 marks the
    unconverged ones apart. ``force_tolerance`` is handed to the MS test.
    """
    out = np.full(trials.trial.size, -1)
    if outcomes:
        out[~trials.converged] = -2
    for row in np.flatnonzero(trials.converged):
        a = analyze(scene, trials.positions[row], force_tolerance=force_tolerance)
        if a.stable:
            k = index.find(a.eigenvalues)
            out[row] = index.add(a.eigenvalues) if k < 0 else k
    return out
