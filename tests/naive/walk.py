"""The walk's merge as plain Python, the oracle of the compiled merge
(``mspackings.enumerate.hard._walk_kernel``): the walker as it was written first, dictionaries
and lists, one step at a time. It shares the package's tracer, matching and keys; what it checks
is the merge's bookkeeping (look-up, marks, edges, dead ends, ids)."""

import math
from collections import Counter

import numpy as np

from mspackings.enumerate.hard import DeadEnd, Edge, Trace, trace_edge, vertex_from_positions
from mspackings.enumerate.hard._constraints import geometry
from mspackings.enumerate.hard._symmetry import VertexKeys, matches, relabel

SAME_ENERGY = 1e-6


class PlainWalker:
    """The walker of ``mspackings.enumerate.hard.Walker`` in plain Python: the same vertices,
    edges, dead ends and ids, the same calls.

    Parameters
    ----------
    scene : Scene
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.
    mirror : bool
        Whether a configuration and its mirror image are one vertex.

    ``key(vertex)`` is the walk's :class:`VertexKeys`.
    """

    def __init__(self, scene, ceiling: float | None = None, mirror: bool = True):
        self.scene, self.mirror = scene, bool(mirror)
        self.geometry = geometry(scene, ceiling)
        self.ceiling = self.geometry.ceiling
        self.vertices: list = []
        self.edges: list = []
        self.dead_ends: list = []     # DeadEnd, in the order they were met
        self.next_vertex = 0          # vertices below it are processed
        self.n_traces = 0
        self._symmetries: list = []
        self._traced: list = []       # per vertex: constraint -> edge id or dead-end status
        self._buckets: dict = {}      # vertex key -> ids of the vertices with that key
        self._by_energy: dict = {}    # energy // SAME_ENERGY -> ids
        self.key = VertexKeys(scene, self.ceiling, self.mirror)
        self.kind_counts = Counter()  # vertices found, by kind

    @property
    def degenerate(self) -> list:
        """Dead ends at degenerate points (seeds with source -1 included)."""
        return [d for d in self.dead_ends if d.status == "degenerate"]

    @property
    def failed(self) -> list:
        """Traces that failed."""
        return [d for d in self.dead_ends if d.status == "failed"]

    @property
    def closed(self) -> bool:
        """Every edge of every vertex found is traced."""
        return self.next_vertex == len(self.vertices)

    def find(self, vertex, key: int | None = None):
        """(id, table mapping its constraint indices to the stored vertex's), or None.

        ``key``: the vertex's ``self.key(vertex)``, when known. The vertices with its key are compared
        first. Without a match there, those of nearly its energy are: one that matches in
        positions but not in active set (a gap between ``GAP_TOL`` and ``MATCH_TOL`` at one
        of the two) is found too, and the walk records the trace as a degenerate dead end."""
        bucket = self._buckets.get(self.key(vertex) if key is None else key, ())
        hit = self._first_match(vertex, bucket)
        if hit is None:
            level = math.floor(vertex.energy / SAME_ENERGY)
            near = [vid for b in (level - 1, level, level + 1)
                    for vid in self._by_energy.get(b, ()) if vid not in bucket]
            hit = self._first_match(vertex, sorted(near))
        return hit

    def _first_match(self, vertex, ids):
        for vid in ids:
            if abs(self.vertices[vid].energy - vertex.energy) > SAME_ENERGY:
                continue
            for perm, mirrored in matches(self.scene, self.vertices[vid].positions,
                                           vertex.positions, self.mirror):
                return vid, relabel(self.geometry, perm, mirrored)
        return None

    def _add(self, vertex, key: int | None = None) -> int:
        vid = len(self.vertices)
        self.vertices.append(vertex)
        self.kind_counts[vertex.kind] += 1
        self._symmetries.append([relabel(self.geometry, p, m) for p, m in
                                 matches(self.scene, vertex.positions, vertex.positions, self.mirror)])
        self._traced.append({})
        self._buckets.setdefault(self.key(vertex) if key is None else key, []).append(vid)
        self._by_energy.setdefault(math.floor(vertex.energy / SAME_ENERGY), []).append(vid)
        return vid

    def _mark(self, vid, k, outcome):
        for table in self._symmetries[vid]:
            self._traced[vid].setdefault(int(table[k]), outcome)

    def add_seed(self, vertex) -> int:
        """Add a start vertex (re-solved with this walk's ceiling) unless known; its id.

        Raises ValueError when it is not a vertex with this ceiling.
        """
        solved = vertex_from_positions(self.scene, vertex.positions, vertex.active, self.ceiling)
        if solved is None:
            raise ValueError("a seed is not a vertex with this ceiling")
        hit = self.find(solved)
        return self._add(solved) if hit is None else hit[0]

    def pending(self, vid: int) -> list:
        """Active constraints of vertex ``vid`` not traced yet (now; merging may trace more)."""
        traced = self._traced[vid]
        return [k for k in self.vertices[vid].active if k not in traced]

    def process(self, traces=None, tracer=None, max_vertices: int | None = None,
                keys=None) -> bool:
        """Process vertex ``next_vertex``: merge a trace of each of its untraced constraints.

        ``traces`` maps a constraint to a trace computed ahead (any order); missing ones are
        computed with ``tracer(scene, vertex, drop, ceiling)`` (default :func:`trace_edge`, the
        compiled tracer; a test passes the NumPy oracle). ``keys`` maps a constraint to the
        key of its trace's end vertex (``self.key``), where computed ahead.
        Returns False, leaving the vertex unprocessed, when a new vertex would make more than
        ``max_vertices``; vertices found before that stay.
        """
        a = self.next_vertex
        tracer = tracer or trace_edge
        traces, keys = traces or {}, keys or {}
        for k in self.vertices[a].active:
            if k in self._traced[a]:
                continue
            trace = traces.get(k)
            if trace is None:
                trace = tracer(self.scene, self.vertices[a], k, self.ceiling)
            self.n_traces += 1
            if not self._merge(a, k, trace, max_vertices, keys.get(k)):
                return False
        self.next_vertex = a + 1
        return True

    def _merge(self, a, k, trace, max_vertices, key=None):
        if trace.status != "vertex":
            self.dead_ends.append(DeadEnd(a, k, trace))
            self._mark(a, k, trace.status)
            return True
        key = self.key(trace.vertex) if key is None else key
        hit = self.find(trace.vertex, key)
        if hit is None:
            if max_vertices is not None and len(self.vertices) >= max_vertices:
                return False
            b, table = self._add(trace.vertex, key), np.arange(self.geometry.size)
        else:
            b, table = hit
        added = int(table[trace.added])
        if sorted(int(table[c]) for c in trace.vertex.active) != list(self.vertices[b].active):
            self.dead_ends.append(DeadEnd(a, k, trace))
            self._mark(a, k, "degenerate")
            return True
        outcome = self._traced[b].get(added, len(self.edges))
        self._mark(a, k, outcome)
        self._mark(b, added, outcome)
        if outcome == len(self.edges):
            self.edges.append(Edge(a, int(k), b, added, trace.length))
        return True

    def restore_edge(self, edge: Edge):
        """Re-enter an edge traced before (a resumed walk)."""
        self._mark(edge.source, edge.dropped, len(self.edges))
        self._mark(edge.target, edge.added, len(self.edges))
        self.edges.append(edge)

    def restore_dead_end(self, dead: DeadEnd):
        """Re-enter a dead end recorded before (a resumed walk)."""
        self.dead_ends.append(dead)
        if dead.source >= 0:
            self._mark(dead.source, dead.dropped, dead.status)

    def add_degenerate_seed(self, positions, reason: str = "degenerate seed"):
        """Record a start that is no vertex (more than 2n constraints close): a dead end with
        source -1, kept so that its soft relaxation can still be tried."""
        positions = np.array(positions, dtype=float).reshape(-1, 2)
        self.dead_ends.append(DeadEnd(-1, -1, Trace("degenerate", None, None, positions, 0.0, 0,
                                                    reason)))

    def restore_vertex(self, vertex) -> int:
        """Re-enter a vertex found before, in id order (a resumed walk)."""
        return self._add(vertex)
