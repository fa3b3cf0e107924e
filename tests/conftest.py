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


@pytest.fixture(scope="session")
def env(tmp_path_factory):
    """Environment for subprocesses and local workers: one on-disk kernel cache for the session
    (compiled once, loaded by every worker and subprocess)."""
    cache = tmp_path_factory.mktemp("numba-cache")
    os.environ["MSPACKINGS_NUMBA_CACHE"] = "1"
    os.environ["NUMBA_CACHE_DIR"] = str(cache)
    out = dict(os.environ)
    out.pop("MSPACKINGS_KILL_AT", None)
    return out


@pytest.fixture(scope="module")
def client(env):
    """A local cluster of two single-threaded worker processes, shared by a test module."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c
