"""Completeness at the scene's gamma: states whose hard-disk limit is not a minimum.

Two N = 7 states (width 4.25314) that a 100,000-trial campaign met once each and that a walk
carrying only the hard-disk minima missed: A, next to a vertex with negative hard-limit forces,
and B, for which seeding from the packing finds no vertex (a gap closes before gamma reaches 0).
Oracles: the relaxed packings themselves (each is MS by the stability layer, and is recognised
by its spectrum), finite differences of an independent energy at every saddle (the index is
counted on the package's Hessian, which tests/test_stability.py checks against finite
differences), and the same eigenvector following written with NumPy's eigensolver.
"""

import numpy as np
import pytest

import naive
from naive.hard import hard_gaps
from naive.saddles import follow_mode as numpy_follow_mode
from mspackings.enumerate import Scene, relax
from mspackings.enumerate.hard import seed_from_packing
from mspackings.stability import (SADDLE_FORCE, SADDLE_ITER, SADDLE_TRUST, analyze, follow_mode,
                                  hessian, same_spectrum, saddles_of)
from mspackings.workflows._explore_tasks import carry_task

N7 = Scene(n=7, width=4.25314)
#: Start positions of A and B (disks 0-3 small, 4-6 large), relaxed in the tests.
A_START = np.array([[0.498952, 1.177958, 3.754027, 3.753301, 2.750774, 2.896434, 1.567151],
                    [0.945744, 1.678897, 0.499135, 1.497518, 0.987931, 2.22724, 0.624202]]).T
B_START = np.array([[1.736164, 0.499974, 3.753179, 3.753846, 0.624873, 2.744802, 2.890594],
                    [0.499329, 1.741878, 1.497058, 0.499168, 0.625202, 0.980727, 2.220014]]).T


@pytest.fixture(scope="module")
def state_b():
    relaxed = relax(N7, B_START)
    analysis = analyze(N7, relaxed.positions)
    assert relaxed.converged and analysis.stable and not analysis.rattlers.any()
    return relaxed.positions, analysis


@pytest.fixture(scope="module")
def saddles_of_b(state_b):
    return saddles_of(N7, state_b[0])


def is_state(scene, positions, analysis):
    other = analyze(scene, positions)
    return other.stable and same_spectrum(other.eigenvalues, analysis.eigenvalues)


def test_state_a_is_the_carry_of_a_vertex_with_negative_hard_limit_forces():
    relaxed = relax(N7, A_START)
    a = analyze(N7, relaxed.positions)
    assert a.stable
    vertex = seed_from_packing(N7, relaxed.positions)
    assert vertex is not None and vertex.kind == "unstable" and (vertex.forces < 0).any()
    [(_, converged, stable, positions, *_)] = carry_task(
        N7.to_dict(), True, [(0, vertex.positions, vertex.active, vertex.forces)])
    assert converged and stable and is_state(N7, positions, a)


def test_state_b_has_no_vertex_but_saddles_join_it_to_other_states(state_b, saddles_of_b):
    positions, b = state_b
    assert seed_from_packing(N7, positions) is None
    assert saddles_of_b
    neighbours = [r.positions for s in saddles_of_b for r in s.sides
                  if analyze(N7, r.positions).stable and not is_state(N7, r.positions, b)]
    assert neighbours
    # the search is symmetric in use: from some state next to B, a saddle leads back to B
    assert any(is_state(N7, r.positions, b) for q in neighbours
               for s in saddles_of(N7, q) for r in s.sides)


def test_every_saddle_is_balanced_with_one_unstable_mode_by_finite_differences(saddles_of_b):
    d, m = N7.diameters, N7.masses
    checked = 0
    for s in saddles_of_b:
        # a stencil step moves a gap by at most h: a gap within 10 h of zero may cross the
        # switch where a contact's curvature starts, and there the truncation argument fails
        if np.abs(hard_gaps(N7, s.positions, ceiling=100.0)).min() < 1e-5:
            continue
        checked += 1
        # central differences of the independent energy at h = 1e-6: truncation h^2 U''' / 6
        # (U''' of a contact about 1 / sigma^3 = 1) about 2e-13 and round-off eps U / h (U about
        # 0.02) about 4e-12; the saddle's own forces are below SADDLE_FORCE = 1e-10, so the
        # bound 1e-9 is ten times what may differ, and far under any contact force (1e-4)
        fd = naive.fd_forces(s.positions, d, m, N7.width, N7.gamma, h=1e-6)
        assert np.abs(fd).max() < 1e-9
        lam = np.linalg.eigvalsh(hessian(N7, s.positions, contact_force=0.0))
        assert (lam < -1e-9 * np.abs(lam).max()).sum() == 1
        # both sides lie below the saddle, each a minimum the descent reached
        for side in s.sides:
            assert side.converged
            assert naive.energy(side.positions, d, m, N7.width, N7.gamma) < \
                naive.energy(s.positions, d, m, N7.width, N7.gamma)
    assert checked >= len(saddles_of_b) // 2


def test_compiled_eigenvector_following_is_the_numpy_iteration(state_b):
    positions, _ = state_b
    lam, vec = np.linalg.eigh(hessian(N7, positions, contact_force=0.0))
    agreed = 0
    for mode in range(2 * N7.n):
        for sign in (1.0, -1.0):
            got = follow_mode(N7, positions, sign * vec[:, mode])
            ref = numpy_follow_mode(N7, positions, sign * vec[:, mode], SADDLE_TRUST,
                                    SADDLE_ITER, SADDLE_FORCE)
            if got is None or ref is None:
                continue
            # the two eigensolvers differ in the last bits, so the paths may part where a
            # contact opens; where both converge to one saddle they agree to its accuracy
            # (forces below 1e-10 over stiffnesses above 1e-2: 1e-8)
            if np.abs(got - ref).max() < 1e-2:
                np.testing.assert_allclose(got, ref, atol=1e-7)
                agreed += 1
    assert agreed >= 4  # of the 28 searches from B, 7 converge in both (to within 4e-10)
