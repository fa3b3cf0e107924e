"""Completeness at the scene's gamma, by brute force: nothing outside the explored catalog.

The oracle relaxes every vertex of the walk, whatever its kind (minima, marginal, unstable and
ceiling vertices of the hard limit), by plain damped dynamics (no Newton finish, no contact
network, none of the carry's first-order start): a different road from every hard-disk point
to a soft minimum. Each MS end must be a state of the catalog by the catalog's own identity
rule (the same spectrum within the spectral tolerance and Delta R below Delta R*). A state that
exploration missed and some vertex's dynamics reaches fails the test.
"""

import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene, relax
from mspackings.stability import analyze, degenerate_bases, saddles_of
from mspackings.workflows import open_catalog, run_exploration
from mspackings.workflows._schema import VERTEX_KINDS

from naive.hard import hard_gaps, hard_grad_energy, hard_jacobian
from stores import find_state


def explored(client, path, scene):
    run_exploration(scene, path, client=client, escape=False, gamma_star=False)
    return open_catalog(path)


def assert_every_vertex_relaxes_into_the_catalog(scene, cat):
    e = cat.explore
    plain = Deposition(newton=False)
    outside, ms = [], 0
    for vid, positions in enumerate(e["vertex_positions"]):
        relaxed = relax(scene, positions, plain)
        assert relaxed.converged, vid
        a = analyze(scene, relaxed.positions)
        if not a.stable:
            continue
        ms += 1
        eigenvalues = np.full(2 * scene.n, np.nan)
        eigenvalues[:a.eigenvalues.size] = a.eigenvalues
        if not find_state(scene, cat, relaxed.positions, a.rattlers, eigenvalues):
            outside.append((vid, VERTEX_KINDS[e["vertex_kind"][vid]]))
    print(f"N = {scene.n}: {len(e['vertex_positions'])} vertices relaxed, {ms} MS ends, "
          f"{cat.attrs['n_states']} states, outside: {outside}")
    assert ms > 0 and not outside


@pytest.fixture(scope="module")
def explored_n5(tmp_path_factory, client):
    scene = Scene(n=5, width=2.65)
    return scene, explored(client, tmp_path_factory.mktemp("n5") / "store", scene)


def test_n5_every_vertex_of_the_walk_relaxes_into_the_catalog(explored_n5):
    assert_every_vertex_relaxes_into_the_catalog(*explored_n5)


def test_n5_the_stored_saddle_closure_is_the_search_run_again(explored_n5):
    # bookkeeping, not completeness: every state was searched from, and what the search finds
    # from each (run again here, outside the Dask stage and its merges) is in the catalog
    scene, cat = explored_n5
    info = cat.attrs["explore"]
    assert info["saddle_searched"] == cat.attrs["n_states"]
    for s in range(cat.attrs["n_states"]):
        for saddle in saddles_of(scene, cat.states["positions"][s]):
            for side in saddle.sides:
                a = analyze(scene, side.positions)
                if a.stable:
                    lam = np.full(2 * scene.n, np.nan)
                    lam[:a.eigenvalues.size] = a.eigenvalues
                    assert find_state(scene, cat, side.positions, a.rattlers, lam), s


def test_every_basis_of_a_degenerate_point_balances_gravity():
    # three equal disks side by side fill a width of three diameters exactly: two pair
    # contacts, both walls and three floor contacts, seven zero gaps for six coordinates. The
    # pair and wall rows are along x, the floor rows along y: leaving out a floor contact
    # drops the rank to 5, leaving out a pair or a wall keeps it at 6 (the other five x rows
    # still fix the row of disks), so the bases are the four 6-subsets without a floor
    # contact left out; the oracle counts them from the rows written out from the definitions
    scene = Scene(n=3, width=3.0, ratio=1.0)
    positions = np.array([[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])
    gaps = hard_gaps(scene, positions, ceiling=10.0)
    jac = hard_jacobian(scene, positions)
    zero = [k for k in np.flatnonzero(np.abs(gaps) < 1e-12) if k < len(gaps) - scene.n]
    assert len(zero) == 7
    independent = [[k for k in zero if k != out] for out in zero
                   if np.linalg.matrix_rank(jac[[k for k in zero if k != out]]) == 6]
    bases = degenerate_bases(scene, positions)
    assert len(independent) == 4
    assert [sorted(active) for active, _ in bases] == sorted(independent)
    for active, forces in bases:
        np.testing.assert_allclose(jac[active].T @ forces, hard_grad_energy(scene), atol=1e-12)


@pytest.mark.slow
def test_n6_every_vertex_of_the_walk_relaxes_into_the_catalog(client, tmp_path):
    scene = Scene(n=6, width=2.65)
    assert_every_vertex_relaxes_into_the_catalog(scene, explored(client, tmp_path / "s", scene))
