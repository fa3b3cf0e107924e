"""Behaviour fixed across hosts and code changes: campaigns that reproduce stored reference stores.

Each reference (``data/digest_<name>.npz``, written by ``data/digest_reference.py`` from a store
of the campaign below) holds a sha256 of the store's *discrete* content, which must match
exactly, and its *floating-point* columns, which must match within a tolerance argued from the
physics (docs/model.md, *Reproducibility*):

- exact: the trial-to-state log (every trial's state, or why it is none), the states' counts,
  first trials, rattlers and network keys, the trials done, the number of states, the newest
  state's trial and the saturation flag. A change of the engine that moves any trial to another
  state (a time step changed by one part in 1e6 moves about 5 % of them) fails here;
- within a tolerance: the states' positions (non-rattlers; a rattler's position carries no
  meaning), eigenvalues and spreads, and each trial's Delta R.

The engine computes with IEEE double arithmetic alone (no BLAS, no fastmath, no libm call in a
trial), so on the hosts tried the floats agree bit for bit as well; the tolerances are what the
physics lets two correct relaxations of the same trial differ by, so that the suite stays a
check of the physics on a host whose last bits differ.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.workflows import open_catalog, run_campaign

DATA = Path(__file__).parent / "data"
SCENES = {
    "n4": Scene(n=4, width=2.65),  # the embedded default scene of ``mspackings campaign STORE``
    "n7": Scene(n=7, width=4.25314, height=4.25314),
}
#: Rounding of one coordinate, in units of ulp(max(width, height)): a few operations' worth.
POSITION_ROUNDING_ULP = 64
#: Bound on |d lambda / d x| for D (eps / (m_s sigma_s^3)): a pair block of the Hessian moves by
#: at most 2 k_n |dn| <= 2.1 |dx_ij| (k_n = 1 / s^2 <= 1, r >= 0.99 s) and |dx_ij| <= 2 |dx|;
#: a row of D meets at most 7 contacts, each block twice: 2 * 7 * 4.2 < 64 (Gershgorin).
EIGENVALUE_LIPSCHITZ = 64.0
#: Rounding of an eigenvalue by a backward-stable solver, in units of eps * max |lambda|.
EIGENVALUE_ROUNDING_EPS = 100.0


def discrete_digest(stored) -> str:
    """sha256 of what must be identical on any host: the trial log, the states' counts, first
    trials, rattlers and network keys, and the campaign's counters."""
    h = hashlib.sha256()
    for group, name, dtype in [("trials", "state", "<i4"), ("states", "rattlers", "?"),
                               ("states", "count", "<i8"), ("states", "first_trial", "<i8")]:
        values = np.ascontiguousarray(getattr(stored, group)[name], dtype=dtype)
        h.update(f"{group}/{name}{values.shape}".encode())
        h.update(values.tobytes())
    h.update("\n".join(map(str, stored.states["graph_key"])).encode())
    h.update(f"{stored.attrs['trials_done']} {stored.attrs['n_states']} "
             f"{stored.attrs['last_new_trial']} {stored.attrs['saturated']}".encode())
    return h.hexdigest()


def position_tolerance(scene, eigenvalues) -> np.ndarray:
    """Per state: how far two relaxations of one trial, each with every net force below fmax,
    may lie apart. Both are balanced points of the same network to within a force of
    ``sqrt(n) fmax`` (2-norm), so they differ by at most ``2 sqrt(n) fmax / lambda_min(H)``,
    and ``lambda_min(H) >= m_s lambda_min(D)`` (H = M^(1/2) D M^(1/2), m_s = 1 the lightest
    mass); plus the rounding of the coordinates themselves."""
    lam_min = np.nanmin(eigenvalues, axis=1)
    ulp = np.spacing(max(scene.width, scene.height))
    return 2.0 * np.sqrt(scene.n) * scene.fmax / lam_min + POSITION_ROUNDING_ULP * ulp


def assert_matches_reference(path, name) -> None:
    """The store at ``path`` against ``data/digest_<name>.npz``: exact, then within tolerance."""
    stored = open_catalog(path)
    ref = np.load(DATA / f"digest_{name}.npz")
    assert discrete_digest(stored) == str(ref["digest"]), "a trial or a state changed"
    scene = SCENES[name.split("-")[0]]
    st = stored.states
    tol = position_tolerance(scene, ref["eigenvalues"])
    keep = ~ref["rattlers"]
    shift = np.abs(np.asarray(st["positions"]) - ref["positions"]).max(axis=2)
    assert np.all(np.where(keep, shift, 0.0) <= tol[:, None]), "positions moved"
    lam = np.asarray(st["eigenvalues"])
    # tol bounds the 2-norm of a packing's shift, so each coordinate's too (docstring above)
    lam_tol = (EIGENVALUE_LIPSCHITZ * tol
               + EIGENVALUE_ROUNDING_EPS * np.finfo(float).eps * np.nanmax(ref["eigenvalues"], axis=1))
    assert np.array_equal(np.isnan(lam), np.isnan(ref["eigenvalues"]))
    assert np.all(np.nan_to_num(np.abs(lam - ref["eigenvalues"])) <= lam_tol[:, None]), \
        "eigenvalues moved"
    # a trial's Delta R and a state's spread each compare two packings of one state: each may
    # have moved by tol
    spread = np.asarray(st["spread"])
    assert np.array_equal(np.isnan(spread), np.isnan(ref["spread"]))
    assert np.all(np.nan_to_num(np.abs(spread - ref["spread"])) <= 2.0 * tol), "spreads moved"
    trial_state = np.asarray(stored.trials["state"])
    distance = np.asarray(stored.trials["distance"])
    assert np.array_equal(np.isfinite(distance), np.isfinite(ref["distance"]))
    finite = np.isfinite(distance)
    gap = np.abs(distance[finite] - ref["distance"][finite])
    assert np.all(gap <= 2.0 * tol[trial_state[finite]]), "Delta R moved"


def run_reference_campaign(tmp_path, client, name):
    """The campaign of reference ``name`` (``n4-4000``: scene n4, 4000 trials; ``n4-None``:
    until saturated), seed 0, into ``tmp_path / name``."""
    scene, trials = name.split("-")
    limits = {} if trials == "None" else {"max_trials": int(trials), "min_trials": int(trials)}
    path = tmp_path / name
    run_campaign(SCENES[scene], path, seed=0, client=client, commit_interval=0,
                 handle_signals=False, **limits)
    return path


@pytest.mark.parametrize("name", ["n4-4000", "n7-1000"])
def test_short_campaigns_reproduce_the_stored_reference(tmp_path, client, name):
    assert_matches_reference(run_reference_campaign(tmp_path, client, name), name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["n4-None", "n7-20000"])
def test_default_and_n7_campaigns_reproduce_the_stored_reference(tmp_path, client, name):
    assert_matches_reference(run_reference_campaign(tmp_path, client, name), name)
