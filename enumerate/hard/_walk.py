"""The walk: a breadth-first search over the vertices of the hard-disk limit along every edge.

Vertices are found up to swaps of equal disks (and the mirror image, by default) with
:mod:`._symmetry`: a look-up of the vertex's key, then a match of positions among the few
vertices that share it. Each edge is traced once, from either end, by
:func:`._tracer.trace_edge`. The walker's tables are arrays and its merge is compiled
(:mod:`._walk_kernel`): a task's traces arrive as one :class:`~._trace_batch.TraceBatch` and
are merged in one call.
An edge ending where a further constraint is within ``GAP_TOL`` of closing ends at a
*degenerate* point: it is recorded as a dead end and not walked on, as is a failed trace.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._scene import Scene
from . import _walk_kernel as kernel
from ._constraints import geometry
from ._symmetry import VertexKeys, _side_images, vertex_key
from ._trace_batch import TraceBatch, pack_traces
from ._tracer import Trace, trace_edge
from ._vertex import VERTEX_KINDS, Vertex, vertex_from_positions

__all__ = ["Edge", "DeadEnd", "Walk", "Walker", "walk", "SAME_ENERGY"]

SAME_ENERGY = kernel.SAME_ENERGY


@dataclass(frozen=True)
class Edge:
    """An edge between vertex ids: ``dropped`` opens at ``source``, ``added`` at ``target``."""

    source: int
    dropped: int
    target: int
    added: int
    length: float


@dataclass(frozen=True)
class DeadEnd:
    """A trace from vertex ``source`` dropping ``dropped`` that reached no usable vertex."""

    source: int
    dropped: int
    trace: Trace

    @property
    def status(self) -> str:
        """``"failed"`` or ``"degenerate"`` (a seed or a trace ending where more than 2n close)."""
        return "failed" if self.trace.status == "failed" else "degenerate"


@dataclass(frozen=True, eq=False)
class Walk:
    """Result of :func:`walk`: the distinct vertices and edges found, and the dead ends.

    ``vertices`` (tuple of Vertex, ids are indices), ``edges`` (tuple of Edge, each traced once),
    ``degenerate`` and ``failed`` (tuples of DeadEnd), ``closed`` (every edge of every vertex
    traced and ``max_vertices`` not hit), ``n_traces`` (calls of :func:`trace_edge`) and
    ``seconds`` (wall time).
    """

    scene: Scene
    ceiling: float
    mirror: bool
    vertices: tuple
    edges: tuple
    degenerate: tuple
    failed: tuple
    closed: bool
    n_traces: int
    seconds: float

    def count(self, kind: str) -> int:
        """Number of vertices of one kind (see :func:`classify_vertex`)."""
        return sum(v.kind == kind for v in self.vertices)

    @property
    def ms(self) -> tuple:
        """The MS vertices."""
        return tuple(v for v in self.vertices if v.is_ms)


class VertexTable(Sequence):
    """The walk's vertices as a read-only sequence of :class:`Vertex`, each built from the
    walker's arrays when asked for (the walker holds no object a vertex)."""

    def __init__(self, tables):
        self._tables = tables

    def __len__(self) -> int:
        return int(self._tables.counts[kernel.N_VERTICES])

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = _index(index, len(self))
        t = self._tables
        positions, forces = t.positions[i].copy(), t.forces[i].copy()
        positions.setflags(write=False)
        forces.setflags(write=False)
        return Vertex(positions, tuple(int(k) for k in t.active[i]), forces,
                      VERTEX_KINDS[int(t.kind[i])], float(t.energy[i]))


class EdgeTable(Sequence):
    """The walk's edges as a read-only sequence of :class:`Edge`, built from the arrays."""

    def __init__(self, tables):
        self._tables = tables

    def __len__(self) -> int:
        return int(self._tables.counts[kernel.N_EDGES])

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = _index(index, len(self))
        source, dropped, target, added = (int(v) for v in self._tables.edges[i])
        return Edge(source, dropped, target, added, float(self._tables.edge_length[i]))


def _index(index, length) -> int:
    i = int(index)
    if i < 0:
        i += length
    if not 0 <= i < length:
        raise IndexError("index out of range")
    return i


class Walker:
    """The state of a breadth-first walk, advanced one vertex at a time.

    Vertices get ids in the order they are found; vertex ``a`` is *processed* by tracing each of
    its active constraints in index order, skipping those already traced (from either end, or as
    the image of a traced one under a symmetry of the vertex). Processing vertices strictly in
    id order makes the result a function of the seeds alone: traces may be computed ahead, in
    any order and on any machine (:func:`trace_edge` is a pure function), and merged here.

    Parameters
    ----------
    scene : Scene
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.
    mirror : bool
        Whether a configuration and its mirror image are one vertex.

    ``key(vertex)`` is the walk's :class:`VertexKeys`. ``vertices`` and ``edges`` are
    sequences over the walker's arrays (:class:`VertexTable`, :class:`EdgeTable`);
    :meth:`vertex_arrays` and :meth:`edge_arrays` give the arrays themselves.
    """

    def __init__(self, scene: Scene, ceiling: float | None = None, mirror: bool = True):
        self.scene, self.mirror = scene, bool(mirror)
        self.geometry = geometry(scene, ceiling)
        self.ceiling = self.geometry.ceiling
        g = self.geometry
        self.tables = kernel.WalkTables(scene.n, g.size)
        self.vertices = VertexTable(self.tables)
        self.edges = EdgeTable(self.tables)
        self.dead_ends: list = []     # DeadEnd, in the order they were met
        self.key = VertexKeys(scene, self.ceiling, self.mirror)
        self.kind_counts = Counter()  # vertices found, by kind
        self.client_traces = 0        # traces the walker made itself (process, or a
                                      # trace a batch left out)
        self._species = np.ascontiguousarray(scene.species, dtype=np.int64)
        self._kernel_geometry = (g.pair_index.astype(np.int64), g.arrays.pi.astype(np.int64),
                                 g.arrays.pj.astype(np.int64),
                                 _side_images(tuple(scene.cell.mirror_walls), True),
                                 int(g.n), int(g.n_pairs), int(g.size))

    # --- counters -------------------------------------------------------------------------
    @property
    def next_vertex(self) -> int:
        """Vertices below it are processed."""
        return int(self.tables.counts[kernel.NEXT_VERTEX])

    @next_vertex.setter
    def next_vertex(self, value: int):
        self.tables.counts[kernel.NEXT_VERTEX] = value

    @property
    def n_traces(self) -> int:
        """Traces merged."""
        return int(self.tables.counts[kernel.N_TRACES])

    @n_traces.setter
    def n_traces(self, value: int):
        self.tables.counts[kernel.N_TRACES] = value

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

    def vertex_arrays(self) -> dict:
        """The vertices' arrays (views, in id order): positions, active, forces, kind (codes of
        ``VERTEX_KINDS``) and energy."""
        t, n = self.tables, len(self.vertices)
        return {"positions": t.positions[:n], "active": t.active[:n], "forces": t.forces[:n],
                "kind": t.kind[:n], "energy": t.energy[:n]}

    def edge_arrays(self) -> tuple:
        """(edges (E, 4): source, dropped, target, added; lengths (E,)), views."""
        e = len(self.edges)
        return self.tables.edges[:e], self.tables.edge_length[:e]

    # --- look-up and growth ---------------------------------------------------------------
    def _mirror_image(self, positions) -> np.ndarray:
        return self.scene.cell.images(positions, True)[1] if self.mirror else positions

    def find(self, vertex, key: int | None = None):
        """(id, table mapping its constraint indices to the stored vertex's), or None.

        ``key``: the vertex's ``self.key(vertex)``, when known. The vertices with its key are compared
        first. Without a match there, those of nearly its energy are: one that matches in
        positions but not in active set (a gap between ``GAP_TOL`` and ``MATCH_TOL`` at one
        of the two) is found too, and the walk records the trace as a degenerate dead end."""
        positions = np.ascontiguousarray(vertex.positions, dtype=np.float64)
        vid, table = kernel.find_vertex(
            *self.tables.arrays(), positions, np.ascontiguousarray(self._mirror_image(positions)),
            float(vertex.energy), int(self.key(vertex) if key is None else key), self._species,
            self.mirror, *self._kernel_geometry)
        return None if vid < 0 else (int(vid), table)

    def _add(self, vertex, key: int | None = None) -> int:
        self.tables.reserve(1, 0)
        positions = np.ascontiguousarray(vertex.positions, dtype=np.float64)
        vid = kernel.add_vertex(
            *self.tables.arrays(), positions, np.ascontiguousarray(self._mirror_image(positions)),
            np.asarray(vertex.active, dtype=np.int64), np.asarray(vertex.forces, dtype=np.float64),
            VERTEX_KINDS.index(vertex.kind), float(vertex.energy),
            int(self.key(vertex) if key is None else key), self._species, self.mirror,
            *self._kernel_geometry)
        self.kind_counts[vertex.kind] += 1
        return int(vid)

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
        t = self.tables
        return [int(k) for k in t.active[vid][t.traced[vid] == kernel.UNTRACED]]

    # --- processing -----------------------------------------------------------------------
    def process_batch(self, batch: TraceBatch, max_vertices: int | None = None) -> bool:
        """Process the vertices of ``batch`` (from ``next_vertex``, its first) with its traces;
        a constraint the batch has no trace of is traced here (``client_traces``).

        Returns False, leaving the vertex at hand unprocessed, when a new vertex would make
        more than ``max_vertices``; vertices found before that stay.
        """
        if batch.first_vertex != self.next_vertex:
            raise ValueError(f"batch: starts at vertex {batch.first_vertex}, the walk at "
                             f"{self.next_vertex}")
        status, missing = self._merge(batch, max_vertices)
        while status == kernel.MISSING:  # a trace the task left out: vertex a here, its way
            a = self.next_vertex
            traces = {int(batch.dropped[r]): batch.trace(r)
                      for r in np.flatnonzero(batch.source == a)}
            keys = {int(batch.dropped[r]): int(batch.key[r])
                    for r in np.flatnonzero(batch.source == a)}
            if not self.process(traces, keys=keys, max_vertices=max_vertices):
                return False
            status, missing = (self._merge(batch, max_vertices)
                               if self.next_vertex < batch.end_vertex else (kernel.DONE, -1))
        return status == kernel.DONE

    def process(self, traces=None, tracer=None, max_vertices: int | None = None,
                keys=None) -> bool:
        """Process vertex ``next_vertex``: merge a trace of each of its untraced constraints.

        ``traces`` maps a constraint to a trace computed ahead (any order); missing ones are
        computed with ``tracer(scene, vertex, drop, ceiling)`` (default :func:`trace_edge`, the
        compiled tracer; a test passes the NumPy oracle) when the merge reaches them.
        ``keys`` maps a constraint to the key of its trace's end vertex (``self.key``), where
        computed ahead.
        Returns False, leaving the vertex unprocessed, when a new vertex would make more than
        ``max_vertices``; vertices found before that stay.
        """
        a = self.next_vertex
        tracer = tracer or trace_edge
        traces, keys = traces or {}, keys or {}
        given = sorted(traces)  # the first call takes every given trace; a later one, the
        while True:             # trace the merge reached without (given, or traced now)
            rows = [(a, k, traces[k], self._end_key(traces[k], keys.get(k))) for k in given]
            status, missing = self._merge(pack_traces(self.scene.n, a, a + 1, rows),
                                          max_vertices)
            if status != kernel.MISSING:
                return status == kernel.DONE
            if missing not in traces:
                traces = {**traces, missing: tracer(self.scene, self.vertices[a], missing,
                                                    self.ceiling)}
                self.client_traces += 1
            given = [missing]

    def _end_key(self, trace, key):
        if trace.status != "vertex":
            return 0
        return self.key(trace.vertex) if key is None else key

    def _merge(self, batch, max_vertices):
        """One call of the compiled merge; the dead ends it met appended. (status, the
        constraint without a trace for ``MISSING``)."""
        t = self.tables
        m = len(batch)
        t.reserve(m, m)
        before = len(self.vertices)
        dead = np.empty((m, 4), dtype=np.int64)
        status, n_dead, missing = kernel.merge_batch(
            *t.arrays(), batch.end_vertex, batch.source, batch.dropped, batch.status,
            batch.added, batch.length, batch.positions,
            np.ascontiguousarray(self._mirror_image(batch.positions)), batch.active,
            batch.forces, batch.kind, batch.energy, batch.key, self._species, self.mirror,
            *self._kernel_geometry, -1 if max_vertices is None else int(max_vertices), dead)
        for a, k, row, _ in dead[:n_dead]:
            self.dead_ends.append(DeadEnd(int(a), int(k), batch.trace(int(row))))
        self._count_kinds(t.kind[before:len(self.vertices)])
        return int(status), int(missing)

    def _count_kinds(self, codes):
        for code, count in enumerate(np.bincount(codes, minlength=len(VERTEX_KINDS))):
            if count:
                self.kind_counts[VERTEX_KINDS[code]] += int(count)

    # --- a resumed walk -------------------------------------------------------------------
    def restore_vertex(self, vertex) -> int:
        """Re-enter a vertex found before, in id order (a resumed walk)."""
        return self._add(vertex)

    def restore_vertices(self, positions, active, forces, kind, energy):
        """Re-enter the vertices found before, in id order (a resumed walk): their arrays, as
        :meth:`vertex_arrays` gives them."""
        positions = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, self.scene.n, 2)
        active = np.ascontiguousarray(active, dtype=np.int64).reshape(len(positions), -1)
        forces = np.ascontiguousarray(forces, dtype=np.float64).reshape(len(positions), -1)
        mirrored = np.ascontiguousarray(self._mirror_image(positions))
        self.tables.reserve(len(positions), 0)
        tables = self.tables.arrays()
        for i in range(len(positions)):
            kernel.add_vertex(*tables, positions[i], mirrored[i], active[i], forces[i],
                              int(kind[i]), float(energy[i]),
                              vertex_key(self.geometry, active[i], self.key.colours),
                              self._species, self.mirror, *self._kernel_geometry)
        self._count_kinds(np.asarray(kind, dtype=np.int64))

    def restore_edges(self, edges, lengths):
        """Re-enter the edges traced before (a resumed walk): ``edges`` (E, 4) of source,
        dropped, target, added, and their lengths, in edge order."""
        t = self.tables
        edges = np.asarray(edges, dtype=np.int64).reshape(-1, 4)
        first = len(self.edges)
        t.reserve(0, len(edges))
        t.edges[first:first + len(edges)] = edges
        t.edge_length[first:first + len(edges)] = lengths
        t.counts[kernel.N_EDGES] = first + len(edges)
        kernel.restore_edges(*t.arrays(), first)

    def restore_edge(self, edge: Edge):
        """Re-enter an edge traced before (a resumed walk)."""
        self.restore_edges([(edge.source, edge.dropped, edge.target, edge.added)],
                           [edge.length])

    def restore_dead_end(self, dead: DeadEnd):
        """Re-enter a dead end recorded before (a resumed walk)."""
        self.dead_ends.append(dead)
        if dead.source >= 0:
            outcome = kernel.FAILED if dead.status == "failed" else kernel.DEGENERATE
            kernel.mark(*self.tables.arrays(), dead.source, dead.dropped, outcome)

    def add_degenerate_seed(self, positions, reason: str = "degenerate seed"):
        """Record a start that is no vertex (more than 2n constraints close): a dead end with
        source -1, kept so that its soft relaxation can still be tried."""
        positions = np.array(positions, dtype=float).reshape(-1, 2)
        self.dead_ends.append(DeadEnd(-1, -1, Trace("degenerate", None, None, positions, 0.0, 0,
                                                    reason)))

    def result(self, seconds: float = math.nan) -> Walk:
        """The walk so far as a frozen :class:`Walk`."""
        return Walk(self.scene, self.ceiling, self.mirror, tuple(self.vertices), tuple(self.edges),
                    tuple(self.degenerate), tuple(self.failed), self.closed, self.n_traces, seconds)


def walk(scene: Scene, seeds, ceiling: float | None = None, mirror: bool = True,
         max_vertices: int = 20000, tracer=None) -> Walk:
    """Breadth-first search over vertices along every edge, from the seed vertices.

    Parameters
    ----------
    scene : Scene
    seeds : sequence of Vertex
        Start vertices (e.g. from :func:`seed_vertex`); they are re-solved with this ceiling.
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.
    mirror : bool
        Whether a configuration and its mirror image are one vertex.
    max_vertices : int
        The walk stops (``closed`` False) when a new vertex would exceed this.
    tracer : callable or None
        ``tracer(scene, vertex, drop, ceiling) -> Trace``; default :func:`trace_edge`.

    Returns
    -------
    Walk
        Vertices up to swaps of equal disks (and mirror), edges traced once each, degenerate and
        failed dead ends, and whether every edge of every vertex was traced.
    """
    start = time.perf_counter()
    walker = Walker(scene, ceiling, mirror)
    for seed in seeds:
        walker.add_seed(seed)
    while not walker.closed and walker.process(tracer=tracer, max_vertices=max_vertices):
        pass
    return walker.result(time.perf_counter() - start)
