"""Shared fixtures. Lives in tests/ (never at the repository root, which would put the raw
package folders on sys.path); it puts this folder on sys.path so tests can import ``naive``."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def ms_packing_n7():
    """An MS packing of the experiment's N = 7 scene with no rattler (the first one found)."""
    from mspackings.enumerate import Scene, run_trials
    from mspackings.stability import analyze

    scene = Scene(n=7, width=4.25314)
    trials = run_trials(scene, 7, range(40))
    for k in range(40):
        a = analyze(scene, trials.positions[k])
        if a.stable and not a.rattlers.any():
            return scene, trials.positions[k].copy()
    raise AssertionError("no rattler-free MS packing in 40 trials")
