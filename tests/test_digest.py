"""Behaviour kept across refactors: stores bit-identical to the ones the engine made before.

The digests below were computed once, at commit b859972 (before the architecture change of
issue 12), by running these same campaigns and hashing every stored array a campaign's result
depends on: the per-trial log (state, Delta R) and the states (positions, rattlers,
eigenvalues, counts, first trials, network keys, spreads). Wall times are left out (they are
the only stored values that legitimately differ between runs). A change to the engine, the
identity rule or the store that moves any bit of any trial fails here; such a change must come
with its own statistical test and a new digest, argued in its commit.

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

#: (scene, trials or None for the whole saturated campaign) -> sha256 at b859972
DIGESTS = {
    ("n4", 4000):
        "4fa3d4fcc92d7579e6e7825be50f9dad8b14c24d9cab0c199da6a436c3153502",
    ("n7", 1000):
        "dc4239ba2ca5889d86ebc17f0d5aeeefa399b2a401ba1253e1d8f88075cf28e4",
    ("n4", None):
        "889016e23f7304deb1f8569e26c6c4af38dacb6b4b0aa268b48f4b261320387d",
    ("n7", 20000):
        "9e248d613317efa5db5b7f84ceecf5c5ca02070197fdbf5e9da426f2dcb653c0",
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
