"""Behaviour kept across refactors: stores bit-identical to the ones the engine made before.

The digests below are of stores made by running these same campaigns, hashing every stored
array a campaign's result depends on: the per-trial log (state, Delta R) and the states
(positions, rattlers, eigenvalues, counts, first trials, network keys, spreads). Wall times are
left out (they are the only stored values that legitimately differ between runs). A change to
the engine, the identity rule or the store that moves any bit of any trial fails here; such a
change must come with its own statistical test and a new digest, argued in its commit.

History: the first digests were computed at commit b859972, before the architecture change of
issue 12, and held through it (commits 2e9ebcc and 074ab17, the boundary as one module). The
present ones are of the faster engine of issue 13 (the settling test per gap, dt = 1/10 of the
shortest contact period), whose state distribution equals the old engine's within sampling
error: ``python -m mspackings.workflows.bench change --before DIR`` with DIR holding 074ab17's
``enumerate/``, N = 5 (150,000 trials each) p = 0.95, N = 7 (100,000 each) p = 0.35 (README,
*Throughput*).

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
        "0f3886d813a511f82429f821ca03a48d2f8e5538bf547d97a12747ce94e57020",
    ("n7", 1000):
        "db665e45f259f138d5ec75a45d500f4e2ff95bdcd415d97e143fc3c8b8489d59",
    ("n4", None):
        "fc3cf5b4d41a24d9f924a42d52f5a26db17bb1262b2527aa22aaca494f008599",
    ("n7", 20000):
        "c470935abf764b4bb28b0ed8b50a0a4ad9ca956792f22f90590aac32985aa658",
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
