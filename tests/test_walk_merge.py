"""The walk's compiled merge against the plain walker it replaced (tests/naive/walk.py).

Both merge the same traces (one tracer call per vertex and constraint, shared), so every
difference is the merge's own: the look-up of an end vertex, the marks of traced
constraints, the edges, the dead ends, the ids. Nothing may differ, to the bit: the merge does
no arithmetic beyond the comparisons both make.
"""

import dataclasses

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.enumerate.hard import (Trace, Walker, default_ceiling, trace_batch, trace_edge,
                                       trace_jobs)
from mspackings.workflows._explore_tasks import default_seeds

from naive.walk import PlainWalker


class SharedTracer:
    """trace_edge, once for each vertex and constraint (by the vertex's positions' bytes)."""

    def __init__(self):
        self.cache = {}

    def __call__(self, scene, vertex, drop, ceiling):
        key = (np.asarray(vertex.positions).tobytes(), int(drop))
        if key not in self.cache:
            self.cache[key] = trace_edge(scene, vertex, drop, ceiling)
        return self.cache[key]


def assert_same_walk(plain, compiled):
    assert compiled.next_vertex == plain.next_vertex and compiled.n_traces == plain.n_traces
    assert len(compiled.vertices) == len(plain.vertices)
    for a, b in zip(plain.vertices, compiled.vertices):
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.forces, b.forces)
        assert (a.active, a.kind, a.energy) == (b.active, b.kind, b.energy)
    assert list(compiled.edges) == list(plain.edges)
    assert [(d.source, d.dropped, d.status, d.trace.reason, d.trace.positions.tobytes())
            for d in compiled.dead_ends] == [(d.source, d.dropped, d.status, d.trace.reason,
                                              d.trace.positions.tobytes())
                                             for d in plain.dead_ends]
    assert compiled.kind_counts == plain.kind_counts
    for vid in range(len(plain.vertices)):
        assert compiled.pending(vid) == plain.pending(vid)


def both_walks(scene, mirror, max_vertices=None):
    """The plain walker and the compiled one (vertex by vertex, and in task-sized batches) from
    the exploration's default seeds."""
    tracer = SharedTracer()
    ceiling = default_ceiling(scene)
    seeds, _ = default_seeds(scene, 4, ceiling)
    plain, stepped, batched = (cls(scene, ceiling, mirror)
                               for cls in (PlainWalker, Walker, Walker))
    for w in (plain, stepped, batched):
        for seed in seeds:
            w.add_seed(seed)
    while not plain.closed and plain.process(tracer=tracer, max_vertices=max_vertices):
        pass
    while not stepped.closed and stepped.process(tracer=tracer, max_vertices=max_vertices):
        pass
    while not batched.closed:
        jobs, _ = trace_jobs(batched, batched.next_vertex, 64)
        batch = trace_batch(scene, ceiling, mirror, jobs)
        if not batched.process_batch(batch, max_vertices):
            break
    return plain, stepped, batched


@pytest.mark.parametrize("scene, mirror", [
    (Scene(n=4, width=3.0, ratio=1.0), True),    # degenerate and failed dead ends
    pytest.param(Scene(n=5, width=3.0, ratio=1.0), False,  # 329 degenerate, 143 failed
                 marks=pytest.mark.slow),
])
def test_the_compiled_merge_is_the_plain_walkers(scene, mirror):
    plain, stepped, batched = both_walks(scene, mirror)
    assert plain.closed and len(plain.vertices) > 50
    if scene.ratio == 1.0:
        assert {d.status for d in plain.dead_ends} == {"degenerate", "failed"}
    assert_same_walk(plain, stepped)
    assert_same_walk(plain, batched)


def test_the_compiled_merge_is_the_plain_walkers_on_the_walked_series(walked_n5):
    plain, stepped, batched = walked_n5
    assert plain.closed and len(plain.vertices) == 2686
    assert_same_walk(plain, stepped)
    assert_same_walk(plain, batched)


def test_a_walk_stopped_at_max_vertices_stops_where_the_plain_one_does():
    plain, stepped, batched = both_walks(Scene(n=5, width=2.65), True, max_vertices=300)
    assert not plain.closed and len(plain.vertices) == 300
    assert_same_walk(plain, stepped)
    assert_same_walk(plain, batched)


def test_a_trace_a_batch_left_out_is_traced_by_the_walker():
    """The merge traces a constraint itself when the batch has no trace of it (a task that
    wrongly took it for one the merge will mark): the same walk, and the trace counted."""
    scene = Scene(n=4, width=2.65)
    plain, _, _ = both_walks(scene, True)
    ceiling = plain.ceiling
    walker = Walker(scene, ceiling, True)
    for seed in default_seeds(scene, 4, ceiling)[0]:
        walker.add_seed(seed)
    left_out = 0
    while not walker.closed:
        jobs, _ = trace_jobs(walker, walker.next_vertex, 64)
        batch = trace_batch(scene, ceiling, True, jobs)
        keep = np.ones(len(batch), dtype=bool)
        keep[::5] = False  # every fifth trace lost
        left_out += int((~keep).sum())
        fields = {f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                fields[name] = value[keep]
        fields["reasons"] = tuple(r for r, k in zip(batch.reasons, keep) if k)
        assert walker.process_batch(type(batch)(**fields))
    assert 0 < walker.client_traces <= left_out
    assert_same_walk(plain, walker)


@pytest.mark.slow  # 110,000 edges merged three times
def test_the_compiled_merge_is_the_plain_walkers_at_n6():
    plain, stepped, batched = both_walks(Scene(n=6, width=2.65), True)
    assert plain.closed and len(plain.vertices) == 18322
    assert_same_walk(plain, stepped)
    assert_same_walk(plain, batched)


# --- the look-up's rare paths, on made-up neighbours of a walk's vertices ------------------

@pytest.fixture(scope="module")
def walked_n5():
    """The three walks of N = 5 at width 2.65 (the walked series), mirror images one."""
    return both_walks(Scene(n=5, width=2.65), True)


def _same_lookup(plain, compiled, query):
    a, b = plain.find(query), compiled.find(query)
    if a is None or b is None:
        assert a is None and b is None
        return None
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    return a[0]


def _neighbours(scene, vertex, rng):
    """Made-up queries near a vertex: its image under a swap of equal disks and the mirror;
    itself with one active constraint exchanged for an inactive one (another key, nearly its
    energy); itself moved by more than the match tolerance; its energy off by more than the
    look-up's window."""
    n = scene.n
    perm = np.arange(n)
    small = np.flatnonzero(scene.species == 0)
    perm[small] = rng.permutation(small)
    swapped = np.empty_like(vertex.positions)
    swapped[perm] = vertex.positions
    mirrored = swapped.copy()
    mirrored[:, 0] = scene.width - mirrored[:, 0]
    inactive = [k for k in range(n * (n - 1) // 2) if k not in vertex.active]
    exchanged = tuple(sorted(vertex.active[1:] + (inactive[0],)))
    moved = vertex.positions + 3e-8
    out = [dataclasses.replace(vertex, positions=swapped),
           dataclasses.replace(vertex, positions=mirrored),
           dataclasses.replace(vertex, active=exchanged, energy=vertex.energy + 3e-7),
           dataclasses.replace(vertex, positions=moved),
           dataclasses.replace(vertex, energy=vertex.energy + 3e-6)]
    return out, ["image", "image", "other active set", "moved", "energy off"]


def test_the_look_up_finds_what_the_plain_one_finds(walked_n5, rng):
    plain, compiled, _ = walked_n5
    scene = plain.scene
    outcomes = set()
    for vid in range(0, len(plain.vertices), 37):
        vertex = plain.vertices[vid]
        for query, what in zip(*_neighbours(scene, vertex, rng)):
            hit = _same_lookup(plain, compiled, query)
            outcomes.add((what, hit == vid if hit is not None else None))
    # each path is taken: images and the other active set found, the others not
    assert outcomes == {("image", True), ("other active set", True), ("moved", None),
                        ("energy off", None)}


def test_an_end_at_a_vertex_with_another_active_set_is_a_degenerate_dead_end():
    """A trace whose end matches a known vertex in positions but not in active set (a gap
    between GAP_TOL and MATCH_TOL at one of the two) is recorded as a degenerate dead end by
    both walkers, and nothing else changes."""
    plain, compiled, _ = both_walks(Scene(n=4, width=2.65), True)
    target = plain.vertices[3]
    inactive = [k for k in range(6) if k not in target.active]
    fake_end = dataclasses.replace(target, active=tuple(sorted(target.active[1:]
                                                               + (inactive[0],))))
    trace = Trace("vertex", fake_end, fake_end.active[0], np.array(target.positions), 1.0, 1)
    k = plain.vertices[0].active[0]
    # reprocess vertex 0 as if its first constraint were untraced
    plain._traced[0].pop(k)
    compiled.tables.traced[0, 0] = -1
    for w in (plain, compiled):
        w.next_vertex = 0
        assert w.pending(0) == [k]
        assert w.process({k: trace})
    assert plain.dead_ends[-1].status == compiled.dead_ends[-1].status == "degenerate"
    assert (compiled.dead_ends[-1].source, compiled.dead_ends[-1].dropped) == (0, k)
    assert_same_walk(plain, compiled)
