"""Behaviour kept across refactors: stores bit-identical to the ones the engine made before.

The digests below are of stores made by running these same campaigns, hashing every stored
array a campaign's result depends on: the per-trial log (state, Delta R) and the states
(positions, rattlers, eigenvalues, counts, first trials, network keys, spreads). Wall times are
left out (they are the only stored values that legitimately differ between runs). A change to
the engine, the identity rule or the store that moves any bit of any trial fails here; such a
change must come with its own statistical test and a new digest, argued in its commit.

History: the first digests were computed at commit b859972, before the architecture change of
issue 12, and held through it (commits 2e9ebcc and 074ab17, the boundary as one module). The
second set was of issue 13's first faster engine (ef96e70: the settling test per gap, dt = 1/10
of the shortest contact period). The present ones are of its second (the two-block start
sampler, the force kernel's f/r form, the Newton finish looking at the network every 20 steps
with free slides not held against the time left), whose state distribution equals 400d3fd's
within sampling error: ``python -m mspackings.workflows.bench change --before DIR`` with DIR
holding 400d3fd's ``enumerate/`` (README, *Throughput*).

Floating point: the kernels use no fastmath and no parallel reductions, and NumPy's generators
are bit-reproducible, so the digests hold on any x86-64 host with the pinned dependencies
(pynauty's version is pinned too: the network keys carry its labelling).
"""

import hashlib

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.workflows import open_catalog, run_campaign

N4 = Scene(n=4, width=2.65)  # the embedded default scene of ``mspackings campaign STORE``
N7 = Scene(n=7, width=4.25314, height=4.25314)

#: (scene, trials or None for the whole saturated campaign) -> sha256 of the store
DIGESTS = {
    ("n4", 4000):
        "8fbec95dfcff870eca280a4e6ebb8f023cf2a4f8e2de350e83bfe7a5c342c8d3",
    ("n7", 1000):
        "e8849d98a841c65894782f516d4d066847d0fdf6f4ed84906c79939ce884feac",
    ("n4", None):
        "7886a9f7ce00a3e7beaa6b5f48d521267e40785bdd3b1133f41ba1d97a48b66a",
    ("n7", 20000):
        "dbcda29aa4b84783e88576c87b6c7b41624ed1bcf8def070f98d2136091447e8",
}


def store_digest(path) -> str:
    """sha256 over the store's trial log and states, in a fixed order and byte layout."""
    stored = open_catalog(path)
    h = hashlib.sha256()
    columns = [("trials", "state", "<i4"), ("trials", "distance", "<f8"),
               ("states", "positions", "<f8"), ("states", "rattlers", "?"),
               ("states", "eigenvalues", "<f8"), ("states", "count", "<i8"),
               ("states", "first_trial", "<i8"), ("states", "spread", "<f8")]
    for group, name, dtype in columns:
        values = np.ascontiguousarray(getattr(stored, group)[name], dtype=dtype)
        h.update(f"{group}/{name}{values.shape}".encode())
        h.update(values.tobytes())
    h.update("\n".join(map(str, stored.states["graph_key"])).encode())
    h.update(f"{stored.attrs['trials_done']} {stored.attrs['n_states']} "
             f"{stored.attrs['last_new_trial']} {stored.attrs['saturated']}".encode())
    return h.hexdigest()


def _campaign_digest(tmp_path, client, name, trials):
    scene = {"n4": N4, "n7": N7}[name]
    limits = {} if trials is None else {"max_trials": trials, "min_trials": trials}
    run_campaign(scene, tmp_path / "store", seed=0, client=client, commit_interval=0,
                 handle_signals=False, **limits)
    return store_digest(tmp_path / "store")


@pytest.mark.parametrize("name, trials", [("n4", 4000), ("n7", 1000)])
def test_short_campaigns_are_bit_identical_to_the_stored_digest(tmp_path, client, name, trials):
    assert _campaign_digest(tmp_path, client, name, trials) == DIGESTS[(name, trials)]


@pytest.mark.slow
@pytest.mark.parametrize("name, trials", [("n4", None), ("n7", 20000)])
def test_default_and_n7_campaigns_are_bit_identical_to_the_stored_digest(tmp_path, client, name,
                                                                         trials):
    assert _campaign_digest(tmp_path, client, name, trials) == DIGESTS[(name, trials)]
