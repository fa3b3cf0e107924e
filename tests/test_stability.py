"""Mechanical stability against independent oracles."""

import math

import naive
import numpy as np
import pytest

from mspackings.enumerate import Scene, minimize, relax, run_trials
from mspackings.enumerate import Params, Walls
from mspackings.enumerate._kernels import kernels
from mspackings.stability import (SpectrumIndex, analyze, contacts, dynamical_matrix, hessian,
                                  same_spectrum, stiffness_threshold)
from naive.stability import assert_same_analysis, find_rattlers, numpy_analysis

from tolerances import (ANALYTIC_REST_ATOL, FD_HESSIAN_RTOL, ROUNDING,
                        ROUNDING_FLOOR, SYMMETRY_EIGEN_ATOL, ZERO_MODE_RTOL)


def _forces(k, pos, p):
    out = np.empty_like(pos)
    k.conservative_forces(pos, p, out)
    return out


@pytest.mark.parametrize("walls", [True, False])
def test_hessian_matches_finite_differences_of_the_forces(rng, walls):
    scene = Scene(n=6, width=3.0, gamma=0.01)
    k = kernels(Walls.kernel_key, walls, walls, True)
    d, m = scene.diameters, scene.masses
    p01 = Params(d, m, scene.cell.params, 0.01, 2.0, scene.damping, scene.fmax)
    h = 1e-6
    for _ in range(10):
        pos = naive.away_from_edges(rng, scene.diameters, scene.width, edge=0.35, top=1.8,
                                     margin=1e-5, overlaps=3)
        hess = np.empty((12, 12))
        k.hessian(pos, p01, 0.0, np.ones(6, bool), hess)
        fd = naive.fd_hessian(lambda x: _forces(k, x, p01), pos, h)
        assert np.abs(hess - fd).max() < FD_HESSIAN_RTOL * max(1.0, np.abs(hess).max())
        np.testing.assert_array_equal(hess, hess.T)
        if walls:
            np.testing.assert_array_equal(hess, hessian(scene, pos, contact_force=0.0))


def test_free_connected_cluster_has_exactly_two_zero_modes(rng):
    k = kernels(Walls.kernel_key, False, False, True)
    scene = Scene(n=6, width=3.0)
    for _ in range(10):
        pos = naive.away_from_edges(rng, scene.diameters, scene.width, edge=0.35, top=1.8,
                                     margin=1e-5, overlaps=3)
        r = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        s = 0.5 * (scene.diameters[:, None] + scene.diameters[None])
        import networkx as nx
        g = nx.Graph([(i, j) for i in range(6) for j in range(i + 1, 6) if r[i, j] < s[i, j]])
        if g.number_of_nodes() < 6 or not nx.is_connected(g):
            continue
        hess = np.empty((12, 12))
        k.hessian(pos, scene.params, 0.0, np.ones(6, bool), hess)
        lam, vec = np.linalg.eigh(hess)
        zero = np.abs(lam) < ZERO_MODE_RTOL * np.abs(lam).max()
        # translations are exact zero modes; unstressed rotations would need a balanced cluster
        t = np.zeros((12, 2))
        t[0::2, 0] = t[1::2, 1] = 1 / math.sqrt(6)
        np.testing.assert_allclose(hess @ t, 0, atol=ROUNDING)
        assert zero.sum() == 2
        return
    pytest.skip("no connected cluster drawn")  # pragma: no cover


def test_lone_disk_on_the_floor_is_a_rattler():
    scene = Scene(n=1, width=2.0)
    res = relax(scene, [[1.0, 0.7]])
    a = analyze(scene, res.positions)
    assert a.rattlers.tolist() == [True] and not a.stable and a.reason == "no non-rattler left"
    assert a.eigenvalues.size == 0


def test_disk_in_the_groove_between_two_floor_disks_is_not_a_rattler():
    scene = Scene(n=3, width=1.99, ratio=1.0)
    res = relax(scene, [[0.5, 0.5], [1.49, 0.5], [0.995, 1.4]])
    a = analyze(scene, res.positions)
    assert res.converged
    counts = np.bincount(a.pair_contacts.ravel(), minlength=3) + np.bincount(a.wall_contacts[:, 0], minlength=3)
    assert counts[2] == 2  # two contacts only, yet stable under gravity
    assert not a.rattlers.any() and a.stable and a.eigenvalues.size == 6


def test_two_stacked_disks_are_not_ms_by_a_negative_mode():
    scene = Scene(n=2, width=4.0, ratio=1.0)
    res = relax(scene, [[2.0, 0.6], [2.0, 1.7]])
    assert res.converged
    a = analyze(scene, res.positions)
    assert not a.stable and a.reason == "negative eigenvalue"
    assert not a.rattlers.all()


def test_disk_balanced_on_another_between_walls_is_not_ms():
    scene = Scene(n=3, width=3.0, ratio=1.0)
    res = relax(scene, [[1.0, 0.5], [2.0, 0.5], [1.0, 1.6]])  # on top of disk 0, exactly above
    a = analyze(scene, res.positions)
    assert res.converged and not a.stable and a.reason == "negative eigenvalue"


def test_unrelaxed_configuration_is_not_ms():
    scene = Scene(n=3, width=2.65)
    a = analyze(scene, [[0.6, 0.6], [1.9, 0.7], [1.2, 2.0]])
    assert not a.stable and a.reason == "not force-balanced" and a.max_force > 1e-3


def test_a_weak_touch_is_no_contact():
    scene = Scene(n=2, width=4.0, ratio=1.0)
    fc = scene.contact_force_threshold
    for factor, expect in ((0.5, 0), (2.0, 1)):
        r = 1.0 * (1 - factor * fc)  # force (1 - r/s)/s = factor * fc
        pairs, _, force, _ = contacts(scene, [[1.5, 2.0], [1.5 + r, 2.0]])
        assert len(pairs) == expect


def test_chains_of_rattlers_are_removed_round_by_round():
    """B rests on the floor holding two single-contact disks; once they go, B rattles too."""
    scene = Scene(n=4, width=6.0, ratio=1.0)
    b = np.array([3.0, 0.5 - 1e-3])
    pos = np.array([b, b + 0.999 * np.array([-0.8, 0.6]), b + 0.999 * np.array([0.8, 0.6]),
                    [0.5 - 1e-3, 3.0]])
    pairs, walls, _, _ = contacts(scene, pos)
    counts = np.bincount(pairs.ravel(), minlength=4) + np.bincount(walls[:, 0], minlength=4)
    assert counts.tolist() == [3, 1, 1, 1]
    rattler, lam = find_rattlers(scene, pos, None, pairs, walls,
                                 np.linalg.eigh(dynamical_matrix(scene, pos)))
    assert rattler.all() and lam is None  # disk 0 had three contacts: a later round took it


@pytest.mark.parametrize("translations", [(0,), (1,), (0, 1)])
def test_translation_weights_are_the_oracles_trivial_modes(rng, translations):
    # random contact graphs over random active sets, masses with ties (clusters of equal mass,
    # lone disks heavier than pairs): the compiled cluster choice and weights against scipy's
    # components and NumPy's projection
    from types import SimpleNamespace

    from mspackings.enumerate import Boundary
    from mspackings.stability._ms_kernel import _translation_weights
    from naive.stability import trivial_modes
    mask = sum(1 << axis for axis in translations)
    cell = SimpleNamespace(translations=translations, zero_modes=len(translations))
    cell.trivial_modes = lambda m: Boundary.trivial_modes(cell, m)
    for _ in range(300):
        n = int(rng.integers(1, 8))
        masses = rng.choice([1.0, 1.96, 4.0], n)
        scene = SimpleNamespace(n=n, masses=masses, cell=cell)
        every = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)
        pairs = every[rng.random(len(every)) < 0.3].reshape(-1, 2)
        active = rng.random(n) < 0.8
        out = np.empty(n)
        _translation_weights(pairs, active, masses, mask, out)
        modes = trivial_modes(scene, pairs, active)
        expected = np.zeros(n)
        expected[active] = (modes ** 2).reshape(-1, 2, len(translations)).sum(axis=(1, 2))
        np.testing.assert_allclose(out, expected, rtol=4 * np.finfo(float).eps, atol=0)


def test_compiled_ms_test_against_the_numpy_rounds():
    """analyze (the compiled MS test) against the NumPy rounds, its plain reference, on relaxed
    trials (about one in ten holds rattlers) and on the outcomes simple packings give: not
    balanced, a negative mode (a stiff contact threshold leaves disks balanced on others), a
    chain of rattlers that leaves no disk. (No simple packing has a non-rattler zero mode;
    that outcome is one comparison of the last eigenvalue in both.)"""
    cases = []
    for n, width, trials in ((7, 4.25314, 300), (5, 2.65, 100), (3, 2.65, 60)):
        scene = Scene(n=n, width=width)
        out = run_trials(scene, 7, range(trials))
        cases += [(scene, p) for p in out.positions[out.converged]]
        cases.append((scene, out.positions[0] + 0.01))  # not balanced
    scene = Scene(n=4, width=6.0, ratio=1.0)
    b = np.array([3.0, 0.5 - 1e-3])
    cases.append((scene, np.array([b, b + 0.999 * np.array([-0.8, 0.6]),
                                   b + 0.999 * np.array([0.8, 0.6]), [0.5 - 1e-3, 3.0]])))
    scene = Scene(n=1, width=2.0)
    cases.append((scene, np.array([[1.0, 0.5 - scene.gamma / 8]])))
    reasons = set()
    for scene, pos in cases:
        for force_tolerance, contact_force in ((None, None), (1.0, None), (None, 1e-3)):
            # 1.0: analysed even when not balanced; 1e-3: weak contacts dropped
            fast = analyze(scene, pos, force_tolerance=force_tolerance,
                           contact_force=contact_force)
            plain = numpy_analysis(scene, np.ascontiguousarray(pos), contact_force,
                                    force_tolerance)
            assert_same_analysis(fast, plain)
            reasons.add(fast.reason)
    assert reasons >= {None, "not force-balanced", "negative eigenvalue", "no non-rattler left"}
    assert sum(analyze(s, p).n_rattlers > 0 for s, p in cases) > 10


def test_batch_analysis_is_the_analysis_of_each_row():
    from mspackings.stability import analyze_batch
    scene = Scene(n=7, width=4.25314)
    out = run_trials(scene, 3, range(80))
    use = out.converged.copy()
    use[::7] = False
    positions = out.positions.copy()
    positions[5] = np.nan  # a row left out may hold anything
    use[5] = False
    found = analyze_batch(scene, positions, use)
    for row in range(80):
        if not use[row]:
            assert not found.stable[row] and found.reasons[row] is None
            assert np.isnan(found.eigenvalues[row]).all() and found.contacts(row)[0].size == 0
            continue
        a = analyze(scene, positions[row])
        pairs, walls = found.contacts(row)
        assert (found.stable[row], found.reasons[row], found.max_force[row]) == \
            (a.stable, a.reason, a.max_force)
        np.testing.assert_array_equal(found.rattlers[row], a.rattlers)
        np.testing.assert_array_equal(pairs, a.pair_contacts)
        np.testing.assert_array_equal(walls, a.wall_contacts)
        np.testing.assert_array_equal(found.eigenvalues[row, :a.eigenvalues.size], a.eigenvalues)
        assert np.isnan(found.eigenvalues[row, a.eigenvalues.size:]).all()
    for bad, word in ((positions[:, :3], "positions"), (positions, "use")):
        with pytest.raises(ValueError, match=word):
            analyze_batch(scene, bad, use if word == "positions" else use[:3])


def test_spectrum_is_unchanged_by_swaps_of_equal_disks_and_the_mirror(ms_packing_n7):
    scene, pos = ms_packing_n7
    base = analyze(scene, pos)
    assert base.stable
    swapped = pos[[2, 0, 3, 1, 6, 4, 5]]
    mirrored = pos.copy()
    mirrored[:, 0] = scene.width - mirrored[:, 0]
    for other in (swapped, mirrored):
        a = analyze(scene, other)
        assert a.stable
        np.testing.assert_allclose(a.eigenvalues, base.eigenvalues, atol=SYMMETRY_EIGEN_ATOL,
                                   rtol=0)
        assert same_spectrum(a.eigenvalues, base.eigenvalues)


def test_spectrum_index_agrees_with_a_linear_scan(rng):
    index = SpectrumIndex(tol=1e-6)
    spectra = []
    for _ in range(300):
        n = rng.integers(3, 6)
        base = np.sort(rng.uniform(0, 1, 2 * n).round(2))
        spectra.append(base)
        index.add(base)
    queries, expected = np.full((2000, 10), np.nan), []
    for trial in range(2000):
        s = spectra[rng.integers(len(spectra))] + rng.uniform(-2e-6, 2e-6)
        s = np.sort(s)
        expect = next((k for k, t in enumerate(spectra) if same_spectrum(s, t)), -1)
        assert index.find(s) == expect
        assert index.matches(s)[:1] == ([expect] if expect >= 0 else [])
        queries[trial, :s.size] = rng.permutation(s)  # NaN-padded, in any order
        expected.append(expect)
        if trial % 50 == 0:  # states added between look-ups: the compiled find sees them
            spectra.append(s + 1.5e-6)
            index.add(spectra[-1])
    # a whole batch of mixed lengths at once; a row that missed above may now match a state
    # added after it was looked up (numbered 300 on), a match above is still the lowest
    found = index.find_batch(queries)
    again = [next((k for k, t in enumerate(spectra) if same_spectrum(q, t)), -1) for q in queries]
    assert found.tolist() == again
    assert all(f == e or (e == -1 and f >= 300) for f, e in zip(again, expected))


def _follow(scene, pos, gammas):
    out = []
    g0 = scene.gamma
    for g in gammas:
        for step in np.geomspace(g0, g, max(2, int(abs(math.log(g / g0)) / 0.05) + 1))[1:]:
            res = minimize(scene.with_gamma(step), pos)
            assert res.converged
            pos = res.positions
        g0 = g
        out.append(pos.copy())
    return out


def test_packing_converges_to_the_hard_disk_limit_linearly_in_gamma(ms_packing_n7):
    scene, pos = ms_packing_n7
    r4, r6, r8 = _follow(scene, pos, [1e-4, 1e-6, 1e-8])
    for g, p in ((1e-4, r4), (1e-6, r6), (1e-8, r8)):
        assert analyze(scene.with_gamma(g), p).stable
    ratio = np.linalg.norm(r4 - r6) / np.linalg.norm(r6 - r8)
    assert ratio == pytest.approx(100, rel=0.1)


@pytest.mark.parametrize("ratio, width", [(1.0, 3.0), (2.0, 4.5)])
def test_size_ratio_one_and_two(ratio, width):
    scene = Scene(n=4, width=width, ratio=ratio)
    trials = run_trials(scene, 4, range(12))
    assert trials.converged.all()
    results = [analyze(scene, p) for p in trials.positions]
    assert any(a.stable for a in results)
    for a in results:
        if a.stable:
            assert a.eigenvalues.size == 2 * (4 - a.n_rattlers) and a.eigenvalues[0] > 0


def test_a_cell_barely_wider_than_one_disk():
    scene = Scene(n=3, width=1.26)
    trials = run_trials(scene, 1, range(6))
    assert trials.converged.all()
    for p in trials.positions:
        a = analyze(scene, p)
        # too narrow for two disks side by side: a stacked column held by the walls, all MS
        assert a.stable and not a.rattlers.any() and a.eigenvalues.size == 6
        assert a.eigenvalues[0] > 0
        order = np.argsort(p[:, 1])
        touching = {tuple(sorted(c)) for c in a.pair_contacts.tolist()}
        for lower, upper in zip(order[:-1], order[1:]):
            assert tuple(sorted((int(lower), int(upper)))) in touching
        assert np.all(p[:, 0] > 0) and np.all(p[:, 0] < 1.26)


@pytest.mark.parametrize("n", [1, 2])
def test_n1_and_n2_are_reported_not_crashes(n):
    """In width 2.65 one or two disks all end on the floor alone: rattlers, nothing left."""
    scene = Scene(n=n, width=2.65)
    floor = naive.floor_rest_height(scene.diameters, scene.masses, scene.gamma, scene.wall_energy)
    for p in run_trials(scene, 0, range(4)).positions:
        a = analyze(scene, p)
        assert not a.stable and a.reason == "no non-rattler left" and a.rattlers.all()
        np.testing.assert_allclose(p[:, 1], floor, atol=ANALYTIC_REST_ATOL)


def test_end_to_end_n3_every_trial_classified_and_states_stable_under_doubling():
    scene = Scene(n=3, width=2.65)
    trials = run_trials(scene, 21, range(400))
    index = SpectrumIndex()
    found_at = {}
    for k in range(400):
        assert trials.converged[k]
        a = analyze(scene, trials.positions[k])
        assert a.stable or a.reason
        if a.stable and index.find(a.eigenvalues) < 0:
            found_at[index.add(a.eigenvalues)] = k
    first_half = sum(1 for k in found_at.values() if k < 200)
    assert first_half == len(found_at) >= 3


def test_stiffness_threshold_of_a_simple_packing():
    scene = Scene(n=3, width=1.99, ratio=1.0)
    pos = relax(scene, [[0.5, 0.5], [1.49, 0.5], [0.995, 1.4]]).positions
    path = stiffness_threshold(scene, pos, gamma_min=1e-5)
    assert path.gammas[0] == pytest.approx(1e-5)
    assert np.all(np.diff(path.gammas) > 0)
    assert np.all(np.diff(np.log(path.gammas)) <= 0.02 + ROUNDING)
    assert path.centroids.shape == (path.gammas.size, 2)
    assert path.centroids[0, 0] <= scene.width / 2 + ROUNDING
    assert math.isfinite(path.gamma_star) and path.gamma_star > scene.gamma
    assert path.gammas[-1] < path.gamma_star <= path.gammas[-1] * (1 + 1e-3) + ROUNDING_FLOOR
    # independently of the sweep: followed to just below gamma*, the packing holds; one step
    # past it, it is lost (not MS, or a jump of more than Delta R* / 10)
    (below,) = _follow(scene, pos, [path.gamma_star * (1 - 2e-3)])
    assert analyze(scene.with_gamma(path.gamma_star * (1 - 2e-3)), below).stable
    above = scene.with_gamma(path.gamma_star * (1 + 2e-3))
    res = minimize(above, below)
    assert (not analyze(above, res.positions).stable
            or np.linalg.norm(res.positions - below) > 1e-3)


def test_stiffness_threshold_rejects_bad_input(ms_packing_n7):
    scene, pos = ms_packing_n7
    with pytest.raises(ValueError, match="gamma_min must be in"):
        stiffness_threshold(scene, pos, gamma_min=1.0)
    unstable = stiffness_threshold(scene, pos + 0.01)
    assert math.isnan(unstable.gamma_star) and "not MS" in unstable.reason
