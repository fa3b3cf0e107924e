"""Boundaries as an interface: a new boundary is one module that registers itself.

``periodic_x.py`` (beside this file) adds a cell periodic along x from one module; nothing in
the package names it. The checks are independent of the kernels: an energy written here in plain
Python (nearest images, the floor, gravity), finite differences of it, the symmetries of a
periodic cell (a shift along x and the mirror image change no energy, spectrum or network key),
and the analytic ring of three disks on the floor.
"""

from __future__ import annotations

import math

import naive
import numpy as np
import pytest

import periodic_x  # noqa: F401  (registers "periodic-x")
from naive.stability import assert_same_analysis, find_rattlers, numpy_analysis
from mspackings.enumerate import BOUNDARIES, Scene, kernels_for, relax, run_trials
from mspackings.enumerate.hard import seed_vertex
from mspackings.graphs import canonical_key, contact_network, contacts_key
from mspackings.stability import analyze

WIDTH = 3.4


def _scene(**kw):
    return Scene(**{"n": 4, "width": WIDTH, "boundary": "periodic-x", "gamma": 0.01, **kw})


def _energy(pos, scene):
    """Plain-Python energy: pairs through the nearest image, the floor, gravity."""
    d, m, w = scene.diameters, scene.masses, scene.width
    e = 0.0
    for i in range(scene.n):
        e += m[i] * scene.gamma * pos[i][1]
        a = d[i] / 2
        if pos[i][1] < a:
            e += 0.5 * scene.wall_energy * (1 - pos[i][1] / a) ** 2
        for j in range(i + 1, scene.n):
            dx = (pos[i][0] - pos[j][0]) % w
            dx = min(dx, w - dx)
            r = math.hypot(dx, pos[i][1] - pos[j][1])
            s = (d[i] + d[j]) / 2
            if r < s:
                e += 0.5 * (1 - r / s) ** 2
    return e


def _forces(k, pos, p):
    out = np.empty_like(pos)
    k.conservative_forces(pos, p, out)
    return out


def _crowded(rng, scene):
    """Overlapping configurations with disks near the seam x = 0 = width."""
    pos = np.column_stack([rng.uniform(-0.6, 0.6, scene.n) % scene.width,
                           rng.uniform(0.3, 1.6, scene.n)])
    return pos


def test_the_registry_knows_the_test_boundary_and_checks_its_width():
    assert BOUNDARIES["periodic-x"] is periodic_x.PeriodicX
    scene = _scene()
    assert scene.cell.walls == ("bottom",) and scene.cell.zero_modes == 1
    with pytest.raises(ValueError, match=r"^width must be a finite number > twice the largest "
                                         r"diameter 2.504, got 2.4$"):
        _scene(width=2.4)
    with pytest.raises(ValueError, match="boundary must be one of .*'periodic-x'"):
        _scene(boundary="torus")


def test_forces_across_the_seam_are_minus_the_gradient_of_a_plain_energy(rng):
    scene = _scene()
    k, p = kernels_for(scene), scene.params
    h = 1e-7
    for _ in range(20):
        pos = _crowded(rng, scene)
        fc = np.empty_like(pos)
        k.conservative_forces(pos, p, fc)
        assert k.potential_energy(pos, p) == pytest.approx(_energy(pos, scene), rel=1e-12)
        fd = naive.fd_minus_gradient(lambda x: _energy(x, scene), pos, h)
        # central differences: error ~ h^2 V''' ~ 1e-14, rounding ~ eps V / h ~ 1e-9
        np.testing.assert_allclose(fc, fd, atol=1e-7)


def test_a_shift_along_x_and_the_mirror_image_change_no_energy_force_or_spectrum(rng):
    scene = _scene()
    k, p = kernels_for(scene), scene.params
    n = scene.n
    for _ in range(10):
        pos = _crowded(rng, scene)
        shifted = np.column_stack([(pos[:, 0] + 1.37) % scene.width, pos[:, 1]])
        for other, mirrored in ((shifted, False), (scene.cell.mirror(pos), True)):
            # rounding of x mod width moves a coordinate by ~1 ulp of the width: energies
            # agree to ~1e-15 relative, the Hessian's entries to ~1e-13 of its largest
            assert k.potential_energy(other, p) == pytest.approx(k.potential_energy(pos, p),
                                                                 rel=1e-12)
            fa, fb = np.empty_like(pos), np.empty_like(pos)
            k.conservative_forces(pos, p, fa)
            k.conservative_forces(other, p, fb)
            if mirrored:
                fb[:, 0] = -fb[:, 0]
            np.testing.assert_allclose(fb, fa, atol=1e-12)
            ha, hb = np.empty((2 * n, 2 * n)), np.empty((2 * n, 2 * n))
            keep = np.ones(n, bool)
            k.hessian(pos, p, 0.0, keep, ha)
            k.hessian(other, p, 0.0, keep, hb)
            np.testing.assert_allclose(np.linalg.eigvalsh(hb), np.linalg.eigvalsh(ha), atol=1e-11)


def test_a_ring_of_three_disks_on_the_floor_is_ms_with_one_trivial_zero_mode():
    # three equal disks in a cell of width 3 - 3 delta: each overlaps both neighbours by delta
    delta = 0.01
    scene = _scene(n=3, ratio=1.0, width=3.0 - 3 * delta, gamma=1e-3)
    start = np.array([[0.2 + k * scene.width / 3, 0.5] for k in range(3)])
    res = relax(scene, start)
    assert res.converged
    # the floor carries each disk's weight: eps_w (1 - h/a) / a = m g
    a = 0.5
    np.testing.assert_allclose(res.positions[:, 1], a * (1 - scene.gamma * a / scene.wall_energy),
                               rtol=0, atol=1e-12)
    gaps = np.sort(np.diff(np.sort(res.positions[:, 0] % scene.width)))
    np.testing.assert_allclose(gaps, scene.width / 3, atol=1e-9)
    result = analyze(scene, res.positions)
    assert result.stable and not result.rattlers.any()
    lam = result.eigenvalues
    # exactly one zero eigenvalue (the shift along x), the rest positive
    assert abs(lam[0]) < 1e-10 and lam[1] > 1e-4
    assert result.contact_set() == {(0, 1), (0, 2), (1, 2), (0, "bottom"), (1, "bottom"),
                                    (2, "bottom")}
    # wider than three diameters the disks only touch the floor: nothing is left
    loose = _scene(n=3, ratio=1.0, width=3.2, gamma=1e-3)
    res = relax(loose, start)
    assert analyze(loose, res.positions).reason == "no non-rattler left"


def test_trials_on_the_test_boundary_end_in_ms_packings_whose_identity_respects_its_symmetry():
    scene = _scene(n=5, width=3.2, gamma=1.85e-3, fmax=1e-13)
    trials = run_trials(scene, 11, range(30))
    assert trials.converged.all()
    stable = held = 0
    for pos in trials.positions:
        a = analyze(scene, pos)
        if not a.stable:
            continue
        stable += 1
        # a disk resting on two others has two contacts; it is no rattler only because the
        # rattler rule discounts the translation, in which every disk has weight m_i / M
        count = np.bincount(a.pair_contacts.ravel(), minlength=scene.n)
        count += np.bincount(a.wall_contacts[:, 0], minlength=scene.n)
        held += int(((count < 3) & ~a.rattlers).any())
        assert abs(a.eigenvalues[0]) < 1e-9 * a.eigenvalues[-1]  # the translation
        key = contacts_key(scene.species, a.rattlers, a.pair_contacts, a.wall_contacts,
                           wall_names=a.wall_names)
        assert key == canonical_key(contact_network(scene, pos, a.rattlers))
        for image in (np.column_stack([(pos[:, 0] + 0.77) % scene.width, pos[:, 1]]),
                      scene.cell.mirror(pos)):
            b = analyze(scene, image)
            assert b.stable and (b.rattlers == a.rattlers).all()
            # one packing: its spectrum to the MS test's resolution, its key exactly
            np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, rtol=0,
                                       atol=1e-9 * a.eigenvalues[-1])
            assert contacts_key(scene.species, b.rattlers, b.pair_contacts, b.wall_contacts,
                                wall_names=b.wall_names) == key
    assert stable >= 10 and held >= 1


def test_the_vertex_walk_refuses_a_boundary_it_cannot_explore():
    with pytest.raises(ValueError, match="^boundary: the hard-disk vertex walk .* 'periodic-x' "
                                         "is not explorable"):
        seed_vertex(_scene())


def test_the_hessian_across_the_seam_is_the_derivative_of_the_forces(rng):
    scene = _scene()
    k, p = kernels_for(scene), scene.params
    n, h = scene.n, 1e-6
    for _ in range(10):
        pos = _crowded(rng, scene)
        hess = np.empty((2 * n, 2 * n))
        k.hessian(pos, p, 0.0, np.ones(n, bool), hess)
        fd = naive.fd_hessian(lambda x: _forces(k, x, p), pos, h)
        # central differences of forces: error ~ h^2 F''' ~ 1e-12, rounding ~ eps / h ~ 1e-10;
        # a contact that opens or closes inside +-h would show as an O(1) entry
        np.testing.assert_allclose(hess, fd, atol=1e-6)


def _periodic_packings(scene, seed, trials):
    out = []
    for pos in run_trials(scene, seed, range(trials)).positions:
        a = analyze(scene, pos)
        if a.stable:
            out.append((pos, a))
    return out


def test_delta_r_is_blind_to_a_shift_and_the_mirror_and_sees_another_state():
    scene = _scene(n=5, width=3.2, gamma=1.85e-3, fmax=1e-13)
    packings = _periodic_packings(scene, 11, 12)
    from mspackings.graphs import distance
    pos, a = packings[0]
    r = a.rattlers
    shifted = np.column_stack([(pos[:, 0] + 1.234) % scene.width, pos[:, 1]])
    # a copy moved along x and its mirror image are the same packing: Delta R is rounding
    assert distance(scene, pos, shifted, rattlers_a=r, rattlers_b=r) < 1e-9
    assert distance(scene, pos, scene.cell.mirror(shifted), rattlers_a=r, rattlers_b=r) < 1e-9
    others = [(q, b) for q, b in packings
              if contacts_key(scene.species, b.rattlers, b.pair_contacts, b.wall_contacts,
                              wall_names=b.wall_names)
              != contacts_key(scene.species, r, a.pair_contacts, a.wall_contacts,
                              wall_names=a.wall_names)]
    assert others
    q, b = others[0]
    # another contact network is another state: farther than the same-microstate threshold
    assert distance(scene, pos, q, rattlers_a=r, rattlers_b=b.rattlers) > 0.01


def test_a_disk_held_by_two_others_is_no_rattler_beside_a_real_one():
    # by construction: a ring of three equal disks on the floor spanning the period (each with
    # two pair contacts and the floor), a fourth disk resting in the groove on disks 0 and 1
    # (two contacts: held, not free), and a fifth floating far above, touching nothing. The
    # zero modes are the translation of the four touching disks and the fifth disk's motion,
    # so the fifth alone is a rattler. Discounting the translation of all five instead would
    # leave disk 3 a weight m_3 m_4 / (M_4 M_5) = 1/20 and call it a rattler too.
    from mspackings.stability import contacts, dynamical_matrix
    scene = _scene(n=5, ratio=1.0, width=2.97, gamma=1e-3)
    w = scene.width
    ring = [[0.2 + k * w / 3, 0.4999] for k in range(3)]
    groove = [0.2 + w / 6, 0.4999 + math.sqrt(1.0 - (w / 6) ** 2) - 1e-3]
    pos = np.array(ring + [groove, [0.2 + w / 2, 5.0]])
    pairs, walls, _, _ = contacts(scene, pos)
    assert sorted(map(tuple, pairs.tolist())) == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3)]
    eig = np.linalg.eigh(dynamical_matrix(scene, pos))
    rattlers, lam = find_rattlers(scene, pos, None, pairs, walls, eig)
    assert rattlers.tolist() == [False, False, False, False, True]
    # over the four kept disks only the translation is left as a zero mode
    assert abs(lam[0]) < 1e-12 and lam[1] > 1e-4
    # the compiled MS test takes out the same cluster's translation (it is no balanced
    # packing, so analysed at any net force)
    fast = analyze(scene, pos, force_tolerance=np.inf)
    assert fast.rattlers.tolist() == rattlers.tolist()
    assert_same_analysis(fast, numpy_analysis(scene, pos, None, np.inf))


def test_a_lone_heavy_disk_is_the_rattler_not_the_backbone():
    # a large disk (mass 2.25) alone on the floor and two small ones (mass 1 each) touching on
    # the floor elsewhere: the pair is the backbone whose translation is trivial, the large
    # disk slides against it and is the rattler, though it outweighs the pair
    scene = _scene(n=3, ratio=1.5, width=4.0, gamma=1e-3)
    assert scene.masses.tolist() == [1.0, 1.0, 2.25]
    pos = np.array([[0.5, 0.4999], [1.4995, 0.4999], [3.0, 0.7499]])
    fast = analyze(scene, pos, force_tolerance=np.inf)
    assert fast.rattlers.tolist() == [False, False, True]
    assert fast.stable and abs(fast.eigenvalues[0]) < 1e-12 * fast.eigenvalues[-1]
    assert_same_analysis(fast, numpy_analysis(scene, pos, None, np.inf))


def test_the_compiled_ms_test_discounts_the_translation_as_the_numpy_rounds_do():
    # relaxed trials (some MS, some with a rattler held by the translation's discount, some
    # unstable) and each at a threshold that drops the weak contacts
    scene = _scene(n=5, width=3.2, gamma=1.85e-3, fmax=1e-13)
    reasons = set()
    for seed in (11, 12):
        for pos in run_trials(scene, seed, range(30)).positions:
            for contact_force in (None, 1e-3):
                fast = analyze(scene, pos, contact_force=contact_force)
                assert_same_analysis(fast, numpy_analysis(scene, pos, contact_force, None))
                reasons.add(fast.reason)
    assert None in reasons and len(reasons) >= 2


def test_register_refuses_an_inconsistent_boundary():
    from mspackings.enumerate import register_boundary

    class Ceiling(periodic_x.PeriodicX):
        walls = ("bottom", "top")
        mirror_walls = (0, 1)

    class Modeless(periodic_x.PeriodicX):
        translations = (0, 0)

    class OldStyle(periodic_x.PeriodicX):
        zero_modes = 1

    fns = dict(displacement=periodic_x._displacement, wall_gaps=periodic_x._wall_gaps,
               wall_normals=periodic_x._wall_normals, start_x=periodic_x._start_x)
    with pytest.raises(ValueError, match="^boundary: walls must be distinct names among"):
        register_boundary("ceiling", Ceiling, **fns)
    with pytest.raises(ValueError, match=r"^boundary: translations must be distinct axes among \(0, 1\)"):
        register_boundary("modeless", Modeless, **fns)
    with pytest.raises(ValueError, match="^boundary: trivial zero modes are declared as "
                                         "translations"):
        register_boundary("old-style", OldStyle, **fns)
    assert not {"ceiling", "modeless", "old-style"} & set(BOUNDARIES)


def test_an_installed_package_offers_a_boundary_through_its_entry_point(monkeypatch):
    # a process that rebuilds a scene from its dict (a Dask worker) has not imported the
    # boundary's module: Scene looks the name up in the mspackings.boundaries entry points
    import importlib.metadata
    from mspackings.enumerate import register_boundary

    class Lazy(periodic_x.PeriodicX):
        pass

    loaded = []

    class Point:
        name = "lazy-x"

        def load(self):
            loaded.append(self.name)
            register_boundary("lazy-x", Lazy, displacement=periodic_x._displacement,
                              wall_gaps=periodic_x._wall_gaps,
                              wall_normals=periodic_x._wall_normals, start_x=periodic_x._start_x)

    def entry_points(group):
        assert group == "mspackings.boundaries"
        return [Point()]

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    monkeypatch.delitem(BOUNDARIES, "lazy-x", raising=False)
    try:
        assert isinstance(Scene.from_dict(_scene(boundary="periodic-x").to_dict()
                                          | {"boundary": "lazy-x"}).cell, Lazy)
        assert loaded == ["lazy-x"]
        _scene(boundary="lazy-x")  # registered now: no second load
        assert loaded == ["lazy-x"]
        with pytest.raises(ValueError, match="^boundary must be one of .*got 'nowhere'$"):
            _scene(boundary="nowhere")
    finally:
        BOUNDARIES.pop("lazy-x", None)
