"""The compiled edge tracer against the NumPy one (``naive.hard.numpy_trace_edge``) as the oracle.

Both solve the same equations with the same decision rules and tolerances, so the comparison is
edge by edge: status, the constraint that closed, the active set, kind, forces and positions.

Why positions agree to 1e-9 and not to the last bit: each tracer ends with Newton on the same
``2n`` equations ``g_A(x) = 0`` and stops once every residual is below NEWTON_TOL = 1e-12, so
the two end points are within ``|J_A^{-1}| * 2 NEWTON_TOL`` of each other, which for these
walks (cond J_A at most ~1e3) is below 1e-9 (we see ~3e-12). What legitimately differs: the
point Newton starts from (the compiled tracer starts at the secant estimate of the crossing,
NumPy at the bisected one), hence the last iterate within the residual tolerance; the last
partial step of ``length`` (a projection against a bisection, ~1e-9 relative); and, rarely, the
whole step sequence (``steps``, ``length`` to ~1e-2 relative), where the sign of a rounding-level
slope of a gap between two disks that do not move on the edge decides whether that gap caps the
step (SVD and LU tangents carry different rounding noise there). The end vertex is the same.
"""

import math

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.enumerate.hard import Trace, Vertex, seed_vertex, vertex_from_positions, walk
from mspackings.enumerate.hard import trace_edge as trace_edge_compiled
from mspackings.enumerate.hard._constraints import GAP_TOL, NEWTON_TOL, RANK_TOL, geometry
from mspackings.enumerate.hard._tracer import (FAILED, MAX_STEPS, RANK_SUSPECT, SETTINGS,
                                               USED_BISECTION, USED_SVD, trace_with_flags)

from naive.hard import numpy_trace_edge as trace_edge


def _trace(scene, vertex, drop, ceiling=None, **switches):
    """The compiled trace and its flags; ``rank_suspect`` / ``secant`` force the slow paths."""
    return trace_with_flags(scene, vertex, drop, ceiling, SETTINGS._replace(**switches))

POS_TOL = 1e-9
FORCE_RTOL = 1e-9
LENGTH_RTOL = 1e-6          # when the step sequences agree (we see 1e-8)
#: How far the two tracers' ends at a degenerate point may lie apart, per coordinate: both bisect
#: the edge to BISECT_TOL (1e-12) of arc length and project with Newton, which is only linearly
#: convergent at a singular point and stops on residuals of NEWTON_TOL (1e-12), where a residual
#: quadratic in the offset leaves up to its square root
DEGENERATE_END_ATOL = math.sqrt(NEWTON_TOL)
DEGENERATE_REASONS = ("also within", "singular Jacobian at the vertex",
                      "no single closing constraint")


def _compare(pairs, min_same_steps=0.99):
    """Assert oracle == compiled for each (numpy_trace, compiled_trace); the count compared."""
    pairs = list(pairs)
    same_steps = 0
    for a, b in pairs:
        assert b.status == a.status, (a.reason, b.reason)
        assert b.added == a.added
        assert b.reason == a.reason
        assert b.positions.shape == a.positions.shape
        if a.status == "vertex":
            assert b.vertex.active == a.vertex.active
            assert b.vertex.kind == a.vertex.kind
            np.testing.assert_allclose(b.vertex.positions, a.vertex.positions, rtol=0, atol=POS_TOL)
            np.testing.assert_allclose(b.vertex.forces, a.vertex.forces, rtol=0,
                                       atol=FORCE_RTOL * np.abs(a.vertex.forces).max())
            assert b.vertex.energy == pytest.approx(a.vertex.energy, abs=POS_TOL * 10)
        # the same step sequence (same count, length to LENGTH_RTOL) on most edges; a flipped
        # rounding-level slope changes it, and length is a sum of predictor steps within a
        # few per cent of the arc length
        same_steps += a.steps == b.steps and abs(b.length - a.length) <= LENGTH_RTOL * a.length
        assert b.length == pytest.approx(a.length, rel=0.05)
    assert same_steps >= min_same_steps * len(pairs)
    return len(pairs)


def _oracle(scene, walk_, edges):
    return [trace_edge(scene, v, k, walk_.ceiling) for v, k in edges]


@pytest.fixture(scope="module", params=[2.7, 2.65], ids=["w2.7", "w2.65"])
def n3(request):
    scene = Scene(n=3, width=request.param)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)
    assert walk_.closed
    edges = [(v, k) for v in walk_.vertices for k in v.active]
    return scene, walk_, edges, _oracle(scene, walk_, edges)


# --- agreement with the NumPy tracer ---------------------------------------------------------

def test_every_edge_of_the_complete_three_disk_walks_matches(n3):
    scene, walk_, edges, oracle = n3
    compiled = [trace_edge_compiled(scene, v, k, walk_.ceiling) for v, k in edges]
    assert _compare(zip(oracle, compiled)) == 6 * len(walk_.vertices) == len(edges) > 800


def test_clean_edges_take_the_fast_path(n3):
    """No SVD and no bisection on a walk without degenerate ends: the speed-up is real."""
    scene, walk_, edges, _ = n3
    flags = [_trace(scene, v, k, walk_.ceiling)[1] for v, k in edges]
    assert sum(f == 0 for f in flags) >= 0.99 * len(flags)


def test_the_slow_paths_give_the_same_traces(n3):
    """Forced: NumPy's SVD rank test at every step, and bisection at every crossing."""
    scene, walk_, edges, oracle = n3
    picked = list(range(0, len(edges), 3))
    svd = [_trace(scene, *edges[e], walk_.ceiling, rank_suspect=2.0) for e in picked]
    assert all(f & USED_SVD for _, f in svd)
    _compare(((oracle[e], t) for e, (t, _) in zip(picked, svd)))
    bisect = [_trace(scene, *edges[e], walk_.ceiling, secant=False) for e in picked]
    assert all(f & USED_BISECTION for _, f in bisect)
    _compare(((oracle[e], t) for e, (t, _) in zip(picked, bisect)))


def test_a_sample_of_four_disk_edges_matches(rng):
    scene = Scene(n=4, width=2.65)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False, max_vertices=200)
    edges = [(v, k) for v in walk_.vertices for k in v.active]
    sample = [edges[e] for e in rng.choice(len(edges), size=250, replace=False)]
    compiled = [trace_edge_compiled(scene, v, k, walk_.ceiling) for v, k in sample]
    assert _compare(zip(_oracle(scene, walk_, sample), compiled)) == 250


@pytest.mark.slow
def test_every_edge_of_the_complete_four_disk_walk_matches():
    scene = Scene(n=4, width=2.65)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)              # about 20 s
    assert walk_.closed
    edges = [(v, k) for v in walk_.vertices for k in v.active]
    compiled = [trace_edge_compiled(scene, v, k, walk_.ceiling) for v, k in edges]
    assert _compare(zip(_oracle(scene, walk_, edges), compiled)) == len(edges) > 7000


@pytest.mark.slow
def test_a_seven_disk_walk_matches():
    scene = Scene(n=7, width=4.25314)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False, max_vertices=60)
    edges = [(v, k) for v in walk_.vertices for k in v.active]
    compiled = [trace_edge_compiled(scene, v, k, walk_.ceiling) for v, k in edges]
    # at N = 7 many disks sit still on an edge, so rounding-level slopes flip the step sequence
    # on about one edge in ten (see the module docstring); the end vertex must not change
    _compare(zip(_oracle(scene, walk_, edges), compiled), min_same_steps=0.8)


# --- bad input and dead ends -----------------------------------------------------------------

def test_a_drop_that_is_not_active_raises():
    scene = Scene(n=3, width=2.7)
    v = seed_vertex(scene)
    inactive = next(k for k in range(geometry(scene, None).size) if k not in v.active)
    for drop in (inactive, -1, 10**6):
        with pytest.raises(ValueError, match="not active"):
            trace_edge_compiled(scene, v, drop)
        with pytest.raises(ValueError, match="not active"):
            trace_edge(scene, v, drop)


def test_a_singular_start_fails_cleanly_as_numpy_does():
    # two equal disks side by side on the floor filling a cell of width 2: pair, left 0, right
    # 1 and floor 0 have a singular Jacobian (three rows act on the two x coordinates)
    scene = Scene(n=2, width=2.0, ratio=1.0)
    start = np.array([[0.5, 0.5], [1.5, 0.5]])
    bad = Vertex(start, (0, 1, 4, 5), np.zeros(4), "unstable", 1.0)
    a, (b, flags) = trace_edge(scene, bad, 5), _trace(scene, bad, 5)
    # dropping floor 0 keeps pair, left 0 and right 1: rank 2 of 3 rows, a singular start
    assert flags & USED_SVD                      # the pivots were suspect: NumPy's test decided
    assert (b.status, b.reason, b.steps, b.length, b.vertex, b.added) == \
        ("failed", "singular at the start", 0, 0.0, None, None) == \
        (a.status, a.reason, a.steps, a.length, a.vertex, a.added)
    np.testing.assert_array_equal(b.positions, start)
    # the other drops keep full rank but start at a point with five contacts (floor 1 too):
    # they must end cleanly, here as NumPy's do (a degenerate end after one step)
    for drop in (0, 1, 4):
        a, (b, flags) = trace_edge(scene, bad, drop), _trace(scene, bad, drop)
        assert flags & USED_SVD and np.isfinite(b.positions).all()
        assert b.status == a.status == "degenerate" and b.reason.startswith(DEGENERATE_REASONS)


def test_edges_into_the_ceiling_end_at_ceiling_vertices():
    scene = Scene(n=1, width=1.7, ratio=1.3)
    walk_ = walk(scene, [seed_vertex(scene)], mirror=False)
    c = walk_.ceiling
    pairs = [(trace_edge(scene, v, k, c), trace_edge_compiled(scene, v, k, c))
             for v in walk_.vertices for k in v.active]
    _compare(pairs, min_same_steps=1.0)
    kinds = [b.vertex.kind for _, b in pairs]
    assert kinds.count("ceiling") == 4 and kinds.count("marginal") == 4
    for _, b in pairs:
        if b.vertex.kind == "ceiling":
            assert b.vertex.positions[0, 1] == pytest.approx(walk_.ceiling - 0.5, abs=1e-12)


def test_degenerate_ends_end_as_the_numpy_tracer_does():
    # width 2: two equal disks side by side touch each other and both walls at once
    scene = Scene(n=2, width=2.0, ratio=1.0)
    stack = vertex_from_positions(scene, [[0.5, 0.5], [0.5, 1.5]], [0, 1, 2, 5])
    walk_ = walk(scene, [stack], mirror=False)
    assert walk_.degenerate
    geom = geometry(scene, walk_.ceiling)
    n_degenerate = 0
    for v in walk_.vertices:
        for k in v.active:
            a = trace_edge(scene, v, k, walk_.ceiling)
            b, flags = _trace(scene, v, k, walk_.ceiling)
            assert (b.status, b.added) == (a.status, a.added)
            if a.status == "vertex":
                np.testing.assert_allclose(b.vertex.positions, a.vertex.positions, atol=POS_TOL)
                assert b.vertex.kind == a.vertex.kind
                continue
            n_degenerate += 1
            assert flags & USED_BISECTION        # never settled by the secant fast path
            np.testing.assert_allclose(b.positions, a.positions, atol=DEGENERATE_END_ATOL)
            if b.reason != a.reason:
                # the end is singular (the side-by-side pair): Newton converges only linearly
                # there, so whether a tangent gap lands just inside GAP_TOL ("also within") or
                # just outside ("singular Jacobian") is decided by rounding, in either tracer.
                # A gap's gradient has length sqrt 2 at most and the ends lie within
                # sqrt(2n) DEGENERATE_END_ATOL, which bounds how far the two ends' gaps differ:
                # the reasons may differ only where a gap that is not closed lies that close to
                # GAP_TOL
                assert a.reason.startswith(DEGENERATE_REASONS)
                assert b.reason.startswith(DEGENERATE_REASONS)
                gaps = np.abs(geom.evaluate(a.positions.ravel())[0])
                assert np.abs(gaps[gaps > NEWTON_TOL] - GAP_TOL).min() \
                    <= math.sqrt(2) * math.sqrt(2 * scene.n) * DEGENERATE_END_ATOL
    assert n_degenerate >= len(walk_.degenerate) // 2 > 0


def test_an_ill_conditioned_vertex_is_traced_without_crashing():
    # a "vertex" of the width-2 three-disk walk: 1e-7 from a configuration with seven contacts
    # and a singular Jacobian (J_A's singular value ratio 1.6e-8, just above RANK_TOL); its
    # edges lose rank, end degenerate, or reach a vertex, depending on rounding in either tracer
    scene = Scene(n=3, width=2.0, ratio=1.0)
    positions = [[1.5000000000000002, 0.5], [1.00000006347881, 1.3660254404339467],
                 [0.5, 0.500000073299016]]
    v = vertex_from_positions(scene, positions, (0, 1, 2, 5, 6, 9))
    assert v is not None
    geom = geometry(scene, None)
    _, jac = geom.evaluate(v.positions.ravel())
    sv = np.linalg.svd(jac[list(v.active)], compute_uv=False)
    assert RANK_TOL < sv[-1] / sv[0] < RANK_SUSPECT        # suspect: the exact test runs
    for drop in v.active:
        b, flags = _trace(scene, v, drop)
        assert isinstance(b, Trace) and flags & USED_SVD
        assert b.positions.shape == (3, 2) and np.isfinite(b.positions).all()
        assert 0 <= b.steps <= MAX_STEPS and b.length >= 0 and math.isfinite(b.length)
        if b.status == "failed":
            assert b.reason in FAILED.values() and b.vertex is None and b.added is None
        elif b.status == "degenerate":
            assert b.reason.startswith(DEGENERATE_REASONS) and b.vertex is None
        else:
            assert b.status == "vertex" and b.reason == ""
            assert set(v.active) - {drop} == set(b.vertex.active) - {b.added}


@pytest.mark.slow
def test_a_pathological_walk_differs_only_at_ill_conditioned_starts():
    """Width 2, equal disks: many "vertices" sit at rounding distance from singular ones."""
    scene = Scene(n=3, width=2.0, ratio=1.0)
    stack = vertex_from_positions(scene, [[0.5, 0.5], [0.5, 1.5], [0.5, 2.5]], [0, 2, 3, 4, 5, 9])
    walk_ = walk(scene, [stack], mirror=False)                            # about 5 s
    geom = geometry(scene, walk_.ceiling)
    n_edges = differ = 0
    for v in walk_.vertices:
        _, jac = geom.evaluate(v.positions.ravel())
        for k in v.active:
            n_edges += 1
            a = trace_edge(scene, v, k, walk_.ceiling)
            b = trace_edge_compiled(scene, v, k, walk_.ceiling)
            if (a.status, a.added) == (b.status, b.added):
                continue
            differ += 1
            sv = np.linalg.svd(jac[[c for c in v.active if c != k]], compute_uv=False)
            assert sv[-1] / sv[0] < 1e-6, (a.reason, b.reason)
    assert differ <= 0.05 * n_edges
