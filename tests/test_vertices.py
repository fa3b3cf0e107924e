"""Hard-disk vertex enumeration against hand calculations and independent re-derivations.

The oracles (tests/naive/hard.py) do not reuse the package's geometry: gaps come from
:func:`naive.hard.hard_gaps`, their Jacobian from central finite differences of it, and
configurations are compared by brute force over permutations of equal disks.
"""

import math

import numpy as np
import pytest

from mspackings.enumerate import Scene, kernels_for
from mspackings.enumerate.hard import (FORCE_TOL, GAP_TOL, Walker, classify_vertex,
                                       constraint_labels, constraints, default_ceiling,
                                       seed_vertex, trace_edge, vertex_forces,
                                       vertex_from_positions, walk)
from mspackings.enumerate.hard._symmetry import matches

from naive.hard import (brute_force_vertices, hard_fd_jacobian, hard_gaps, hard_grad_energy,
                   hard_same_sets, hard_symmetries)


@pytest.fixture(scope="module")
def walk_n3():
    scene = Scene(n=3, width=2.7)
    return scene, walk(scene, [seed_vertex(scene)], mirror=False)


@pytest.fixture(scope="module")
def walk_n3_mirror():
    scene = Scene(n=3, width=2.7)
    return scene, walk(scene, [seed_vertex(scene)], mirror=True)


# --- constraints -----------------------------------------------------------------------------

def test_constraints_match_the_definitions_and_finite_differences(rng):
    scene = Scene(n=4, width=3.1)
    ceiling = 7.0
    pos = np.stack([rng.uniform(0.7, 2.4, 4), rng.uniform(0.7, 5.0, 4)], 1)
    gaps, jac = constraints(scene, pos, ceiling)
    assert len(gaps) == len(constraint_labels(4)) == 6 + 16
    np.testing.assert_allclose(gaps, hard_gaps(scene, pos, ceiling), atol=1e-14)
    np.testing.assert_allclose(jac, hard_fd_jacobian(scene, pos, ceiling), atol=1e-8)


def test_wall_gaps_are_the_cells_distances_less_the_radius_to_the_bit(rng):
    # one geometry: a hard wall gap is h - a_i with h the cell's distance to the wall, so it is
    # negative exactly when the soft kernels (which test h < a_i) see an overlap
    scene = Scene(n=4, width=3.1, ratio=1.4)
    radius = 0.5 * scene.diameters
    pos = np.stack([rng.uniform(0.4, 2.7, 4), rng.uniform(0.4, 3.0, 4)], 1)
    pos[0] = radius[0], 1.0                          # touching the left wall exactly
    pos[1, 0] = np.nextafter(scene.width - radius[1], np.inf)  # one ulp into the right wall
    # at x = fl(width - a) the gap is width - x - a, a rounding error of width - a: the folded
    # form -x + fl(width - a) would give exactly 0 there, whatever the soft kernels see
    pos[3, 0] = scene.width - radius[3]
    assert (scene.width - pos[3, 0]) - radius[3] != 0.0
    n_pairs = 6
    gaps, _ = constraints(scene, pos, 7.0)
    walls = gaps[n_pairs:n_pairs + 3 * 4].reshape(3, 4).T       # (disk, wall)
    expected = scene.cell.wall_gaps(pos) - radius[:, None]
    assert np.array_equal(walls, expected)
    pairs = np.zeros((4, 4), dtype=bool)
    overlapping = np.zeros((4, 3), dtype=bool)
    kernels_for(scene).overlaps(pos, scene.params, pairs, overlapping)
    assert np.array_equal(walls < 0.0, overlapping)
    assert walls[0, 0] == 0.0 and walls[1, 1] < 0.0 and walls[3, 1] != 0.0


def test_classify_vertex_rules():
    n = 2
    floor_rows = (0, 1, 3, 5)   # pair, left 0, right 0, floor 0: no ceiling
    assert classify_vertex([1.0, 0.5, 0.2, 2.0], floor_rows, n) == "ms"
    assert classify_vertex([1.0, 0.0, 0.2, 2.0], floor_rows, n) == "marginal"
    assert classify_vertex([1.0, -1e-13, 0.2, 2.0], floor_rows, n) == "marginal"
    assert classify_vertex([1.0, -1e-3, 0.2, 2.0], floor_rows, n) == "unstable"
    assert classify_vertex([1.0, 0.5, 0.2, 2.0], (0, 1, 3, 7), n) == "ceiling"


# --- one disk: the corners of its box -------------------------------------------------------

def test_single_disk_has_the_four_corners():
    scene = Scene(n=1, width=1.7, ratio=1.3)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)
    c = default_ceiling(scene)
    assert c == pytest.approx(2.0)
    corners = {(0.5, 0.5), (1.2, 0.5), (0.5, c - 0.5), (1.2, c - 0.5)}
    found = {tuple(np.round(v.positions[0], 12)) for v in walk_.vertices}
    assert found == corners
    assert walk_.closed and len(walk_.edges) == 4 and not walk_.degenerate and not walk_.failed
    for v in walk_.vertices:
        if v.positions[0, 1] < 1.0:
            assert v.kind == "marginal"      # the wall force is zero
            np.testing.assert_allclose(sorted(v.forces), [0.0, 1.0], atol=1e-12)
        else:
            assert v.kind == "ceiling"
    assert walk_.count("ms") == 0 and walk_.count("marginal") == 2
    mirrored = walk(scene, [seed_vertex(scene)], mirror=True)
    # floor corners are one state, ceiling corners another; floor, wall and ceiling edges
    assert len(mirrored.vertices) == 2 and len(mirrored.edges) == 3 and mirrored.closed


# --- two equal disks that cannot pass each other ----------------------------------------------

def test_two_equal_disks_leaning_on_opposite_walls():
    width = 1.5
    scene = Scene(n=2, width=width, ratio=1.0)
    c = default_ceiling(scene)
    # by hand: disk A in the lower left corner, disk B touching A and the right wall
    dx = width - 1.0
    dy = math.sqrt(1.0 - dx**2)
    expected = np.array([[0.5, 0.5], [width - 0.5, 0.5 + dy]])
    f_pair = 1.0 / dy                           # B: f_pair * dy = m_B = 1
    by_hand = {("pair", 0, 1): f_pair, ("right", 1): f_pair * dx, ("left", 0): f_pair * dx,
               ("bottom", 0): 2.0}               # the floor carries both disks
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)
    assert walk_.closed and not walk_.degenerate and not walk_.failed
    ms = walk_.ms
    assert len(ms) == 2                         # the configuration and its mirror image
    v = next(v for v in ms if hard_symmetries(scene, expected, v.positions, False))
    perm, _ = hard_symmetries(scene, expected, v.positions, False)[0]
    labels = constraint_labels(2)
    for k, f in zip(v.active, v.forces):
        label = labels[k]
        label = (label[0],) + tuple(sorted(perm[i] for i in label[1:]))
        assert f == pytest.approx(by_hand[label], rel=1e-12)
    # J^T f = grad H with J from finite differences of the written-out gaps
    jac = hard_fd_jacobian(scene, v.positions, c)[list(v.active)]
    np.testing.assert_allclose(jac.T @ v.forces, hard_grad_energy(scene), atol=1e-7)
    assert len(walk(scene, [seed_vertex(scene)], mirror=True).ms) == 1
    # the vertical stack at a wall is marginal (zero wall force on the top disk)
    stack = vertex_from_positions(scene, [[0.5, 0.5], [0.5, 1.5]], [0, 1, 2, 5])
    assert stack.kind == "marginal"
    np.testing.assert_allclose(sorted(stack.forces), [0, 0, 1, 2], atol=1e-12)


# --- every vertex and edge of a walk ----------------------------------------------------------

def test_every_vertex_is_a_valid_vertex(walk_n3):
    scene, walk_ = walk_n3
    c = walk_.ceiling
    assert walk_.closed and not walk_.degenerate and not walk_.failed
    for v in walk_.vertices:
        gaps = hard_gaps(scene, v.positions, c)
        assert gaps.min() >= -1e-9
        assert len(v.active) == 2 * scene.n
        assert set(np.flatnonzero(np.abs(gaps) < GAP_TOL)) == set(v.active)
        jac = hard_fd_jacobian(scene, v.positions, c)[list(v.active)]
        sv = np.linalg.svd(jac, compute_uv=False)
        assert sv[-1] > 1e-6 * sv[0]
        np.testing.assert_allclose(jac.T @ v.forces, hard_grad_energy(scene), atol=1e-6)
        np.testing.assert_allclose(v.forces, vertex_forces(scene, v.positions, v.active, c),
                                   rtol=1e-9, atol=1e-12)
        labels = [constraint_labels(scene.n)[k][0] for k in v.active]
        tol = FORCE_TOL * np.abs(v.forces).max()
        expected = ("ceiling" if "ceiling" in labels else "unstable" if v.forces.min() < -tol
                    else "marginal" if v.forces.min() <= tol else "ms")
        assert v.kind == expected


def test_edges_join_vertices_that_share_all_but_one_constraint(walk_n3):
    scene, walk_ = walk_n3
    # handshake: every half-edge is one end of one edge (no dead ends here)
    assert 2 * len(walk_.edges) == 2 * scene.n * len(walk_.vertices)
    keys = {(e.source, e.dropped) for e in walk_.edges} | {(e.target, e.added) for e in walk_.edges}
    assert len(keys) == 2 * len(walk_.edges)
    labels = constraint_labels(scene.n)
    for e in walk_.edges[::7]:
        source, target = walk_.vertices[e.source], walk_.vertices[e.target]
        trace = trace_edge(scene, source, e.dropped, walk_.ceiling)
        assert trace.status == "vertex"
        shared = set(source.active) - {e.dropped}
        assert shared == set(trace.vertex.active) - {trace.added}
        hits = hard_symmetries(scene, target.positions, trace.vertex.positions, False)
        assert len(hits) == 1
        perm, _ = hits[0]

        def relabel(k):
            label = labels[k]
            return labels.index((label[0],) + tuple(sorted(perm[i] for i in label[1:])))

        assert {relabel(k) for k in shared} == set(target.active) - {e.added}
        assert relabel(trace.added) == e.added


def test_ms_vertices_are_strict_local_minima_and_unstable_ones_are_not(walk_n3, rng):
    scene, walk_ = walk_n3
    c, m = walk_.ceiling, scene.masses
    for v in walk_.vertices:
        if v.kind not in ("ms", "unstable"):
            continue
        jac = hard_fd_jacobian(scene, v.positions, c)[list(v.active)]
        inverse = np.linalg.inv(jac)
        x0 = v.positions.ravel()
        h0 = m @ v.positions[:, 1]
        if v.kind == "ms":
            for u in rng.uniform(0, 1, (20, 2 * scene.n)):      # opening every contact a bit
                x = x0 + 1e-5 * inverse @ u
                assert hard_gaps(scene, x, c).min() >= -1e-12
                assert m @ x[1::2] > h0
        else:
            u = np.zeros(2 * scene.n)
            u[np.argmin(v.forces)] = 1.0                         # open the pulling contact
            x = x0 + 1e-5 * inverse @ u
            assert hard_gaps(scene, x, c).min() >= -1e-12
            assert m @ x[1::2] < h0


# --- symmetry and seeds -----------------------------------------------------------------------

def test_mirror_identifies_pairs_of_mirror_images(walk_n3, walk_n3_mirror):
    scene, plain = walk_n3
    _, mirrored = walk_n3_mirror
    symmetric = [v for v in plain.vertices
                 if hard_symmetries(scene, v.positions, v.positions, True) !=
                 hard_symmetries(scene, v.positions, v.positions, False)]
    assert len(mirrored.vertices) == (len(plain.vertices) + len(symmetric)) / 2
    symmetric_ms = [v for v in symmetric if v.is_ms]
    assert len(mirrored.ms) == (len(plain.ms) + len(symmetric_ms)) / 2
    # each mirrored vertex is a plain one, and each plain one is a mirrored one up to the mirror
    for v in mirrored.vertices:
        assert any(hard_symmetries(scene, u.positions, v.positions, False) for u in plain.vertices)
    for u in plain.vertices[::5]:
        assert any(hard_symmetries(scene, v.positions, u.positions, True) for v in mirrored.vertices)


def test_seed_order_does_not_change_the_vertex_set(walk_n3_mirror):
    scene, reference = walk_n3_mirror
    a = seed_vertex(scene, order=[2, 0, 1], x=[0.8, 2.0, 1.3])
    b = seed_vertex(scene, order=[1, 2, 0])
    ab = walk(scene, [a, b], mirror=True)
    ba = walk(scene, [b, a], mirror=True)
    for w in (ab, ba):
        assert hard_same_sets(scene, [v.positions for v in w.vertices],
                          [v.positions for v in reference.vertices], True)
        assert len(w.edges) == len(reference.edges)


def test_three_disks_at_width_2_7(walk_n3):
    _, walk_ = walk_n3
    assert walk_.count("ms") == 9           # as an earlier prototype found
    assert len(walk_.vertices) == 138       # that prototype's count, at this module's ceiling
    assert walk_.count("marginal") == 4


def test_counts_do_not_depend_on_a_higher_ceiling(walk_n3):
    scene, walk_ = walk_n3
    high = walk(scene, [seed_vertex(scene, ceiling=8.0)], ceiling=8.0, mirror=False)
    assert high.closed
    assert len(high.vertices) == len(walk_.vertices) and len(high.edges) == len(walk_.edges)
    assert hard_same_sets(scene, [v.positions for v in high.ms], [v.positions for v in walk_.ms], False)


# --- the vertex key --------------------------------------------------------------------------

def image_of(scene, vertex, perm, mirrored):
    """Positions and active constraints of ``vertex`` with disk i moved to perm[i] (and
    mirrored), its constraints renamed from their labels (not from the package's tables)."""
    labels = constraint_labels(scene.n)
    index = {label: k for k, label in enumerate(labels)}
    side = {"left": "right", "right": "left"} if mirrored else {}
    positions = np.empty_like(vertex.positions)
    positions[list(perm)] = vertex.positions
    if mirrored:
        positions[:, 0] = scene.width - positions[:, 0]
    active = []
    for k in vertex.active:
        label = labels[k]
        if label[0] == "pair":
            i, j = sorted((perm[label[1]], perm[label[2]]))
            active.append(index[("pair", i, j)])
        else:
            active.append(index[(side.get(label[0], label[0]), perm[label[1]])])
    return positions, tuple(sorted(active))


def test_every_image_of_a_vertex_has_its_key_and_distinct_vertices_mostly_do_not(rng):
    scene = Scene(n=5, width=2.65)  # three small disks and two large: swaps within both
    w = walk(scene, [seed_vertex(scene)], mirror=True, max_vertices=400)
    for mirror in (False, True):
        walker = Walker(scene, w.ceiling, mirror)
        keys = [walker.key(v) for v in w.vertices]
        for v, key in zip(w.vertices, keys):
            small, large = np.flatnonzero(scene.species == 0), np.flatnonzero(scene.species == 1)
            perm = np.arange(scene.n)
            perm[small], perm[large] = rng.permutation(small), rng.permutation(large)
            for mirrored in ((False, True) if mirror else (False,)):
                positions, active = image_of(scene, v, perm, mirrored)
                image = type(v)(positions, active, v.forces, v.kind, v.energy)
                assert walker.key(image) == key
        # not a constant: the key is what spreads vertices over buckets
        assert len(set(keys)) > 0.5 * len(keys)


def assert_keyed_lookup_is_the_full_search(scene):
    """Every trace end of a closed walk is found by the keyed look-up where a search over every
    vertex (energy within 1e-6, then a match of positions) finds it, and shares its key."""
    ends = []

    def recording(*args):
        trace = trace_edge(*args)
        if trace.status == "vertex":
            ends.append(trace.vertex)
        return trace

    w = walk(scene, [seed_vertex(scene)], mirror=True, max_vertices=10**6, tracer=recording)
    assert w.closed
    walker = Walker(scene, w.ceiling, True)
    for v in w.vertices:
        walker.restore_vertex(v)
    energy = np.array([v.energy for v in w.vertices])
    order = np.argsort(energy)
    for end in ends:
        lo, hi = np.searchsorted(energy[order], [end.energy - 1e-6, end.energy + 1e-6])
        full = sorted(int(vid) for vid in order[lo:hi]
                      if matches(scene, w.vertices[vid].positions, end.positions, True))
        hit = walker.find(end)
        assert len(full) == 1  # each end was found or added: a vertex of the walk, once
        assert hit is not None and hit[0] == full[0]
        assert walker.key(end) == walker.key(w.vertices[full[0]])
    print(f"N = {scene.n}: {len(ends)} trace ends, {len(w.vertices)} vertices, "
          f"{len({walker.key(v) for v in w.vertices})} keys")


def test_n5_keyed_lookup_is_the_full_search():
    assert_keyed_lookup_is_the_full_search(Scene(n=5, width=2.65))


@pytest.mark.slow
def test_n6_keyed_lookup_is_the_full_search():
    assert_keyed_lookup_is_the_full_search(Scene(n=6, width=2.65))


# --- seeds ------------------------------------------------------------------------------------

@pytest.mark.parametrize("n,width", [(2, 2.65), (3, 2.7), (4, 2.7), (5, 3.3)])
def test_deposition_gives_a_vertex(n, width, rng):
    scene = Scene(n=n, width=width)
    c = default_ceiling(scene)
    for _ in range(5):
        order = rng.permutation(n)
        v = seed_vertex(scene, x=rng.uniform(0, width, n), order=order)
        gaps = hard_gaps(scene, v.positions, c)
        assert gaps.min() >= -1e-12
        assert set(np.flatnonzero(np.abs(gaps) < GAP_TOL)) == set(v.active)
        assert v.positions[:, 1].max() < c - 1.0     # nothing near the ceiling


def test_vertex_from_positions_polishes_and_refuses():
    scene = Scene(n=2, width=1.5, ratio=1.0)
    labels = constraint_labels(2)
    active = [labels.index(k) for k in (("pair", 0, 1), ("left", 0), ("right", 1), ("bottom", 0))]
    v = vertex_from_positions(scene, [[0.51, 0.49], [0.98, 1.4]], active)
    np.testing.assert_allclose(v.positions, [[0.5, 0.5], [1.0, 0.5 + math.sqrt(0.75)]], atol=1e-13)
    assert v.kind == "ms"
    assert vertex_from_positions(scene, [[0.5, 0.5], [1.0, 1.4]], active[:3]) is None
    # left wall of both disks plus floor and pair: B sits on A at the wall, but the right wall
    # of A would need x = 1.0: inconsistent active set, Newton cannot solve it
    bad = [labels.index(k) for k in (("left", 0), ("right", 0), ("bottom", 0), ("bottom", 1))]
    assert vertex_from_positions(scene, [[0.5, 0.5], [1.0, 0.5]], bad) is None


# --- dead ends and bounds ---------------------------------------------------------------------

def test_degenerate_ends_are_recorded_not_walked():
    # width 2: two equal disks side by side on the floor touch each other and both walls at once
    scene = Scene(n=2, width=2.0, ratio=1.0)
    stack = vertex_from_positions(scene, [[0.5, 0.5], [0.5, 1.5]], [0, 1, 2, 5])
    walk_ = walk(scene, [stack], mirror=False)
    assert walk_.closed and walk_.degenerate and not walk_.failed
    assert 2 * len(walk_.edges) + len(walk_.degenerate) == 2 * scene.n * len(walk_.vertices)
    for end in walk_.degenerate:
        gaps = hard_gaps(scene, end.trace.positions, walk_.ceiling)
        assert gaps.min() > -1e-9
        if end.trace.reason.startswith("singular"):    # met near the degenerate point
            assert (np.abs(gaps) < 1e-7).sum() > 2 * scene.n
        else:
            assert (np.abs(gaps) < GAP_TOL).sum() > 2 * scene.n
    side_by_side = np.array([[0.5, 0.5], [1.5, 0.5]])
    assert not any(hard_symmetries(scene, side_by_side, v.positions, False) for v in walk_.vertices)


def test_max_vertices_bounds_the_walk():
    scene = Scene(n=3, width=2.7)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False, max_vertices=10)
    assert len(walk_.vertices) == 10 and not walk_.closed


# --- completeness against brute force ------------------------------------------------------------

@pytest.mark.parametrize("width,ratio", [(1.5, 1.0), (2.65, 1.252)])
def test_two_disks_walk_finds_every_vertex_of_a_brute_force_search(width, ratio, rng):
    scene = Scene(n=2, width=width, ratio=ratio)
    found = brute_force_vertices(scene, 10, rng)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)
    assert hard_same_sets(scene, found, [v.positions for v in walk_.vertices], False)


@pytest.mark.slow
def test_three_disks_walk_finds_every_vertex_of_a_brute_force_search(walk_n3, rng):
    scene, walk_ = walk_n3
    found = brute_force_vertices(scene, 20, rng)           # about 30 s
    assert hard_same_sets(scene, found, [v.positions for v in walk_.vertices], False)


@pytest.mark.slow
def test_four_disks_walk_is_closed_and_consistent():
    scene = Scene(n=4, width=2.7)
    plain = walk(scene, [seed_vertex(scene)], mirror=False)              # about 20 s
    mirrored = walk(scene, [seed_vertex(scene, order=[3, 1, 0, 2])], mirror=True)
    for w in (plain, mirrored):
        assert w.closed and not w.degenerate and not w.failed
    assert 2 * len(plain.edges) == 2 * scene.n * len(plain.vertices)
    symmetric = [v for v in plain.vertices
                 if len(hard_symmetries(scene, v.positions, v.positions, True)) > 1]
    assert len(mirrored.vertices) == (len(plain.vertices) + len(symmetric)) / 2
    assert len(mirrored.ms) == (len(plain.ms) + sum(v.is_ms for v in symmetric)) / 2
    for v in plain.vertices:
        gaps = hard_gaps(scene, v.positions, plain.ceiling)
        assert gaps.min() >= -1e-9 and set(np.flatnonzero(np.abs(gaps) < GAP_TOL)) == set(v.active)
