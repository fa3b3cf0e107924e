"""Traced edges in batches: a task's jobs and its traces as arrays, one row an edge, traced
in one compiled call and merged in another (:mod:`._walk_kernel`).

A task's jobs and traces travel as a handful of arrays instead of a Python object an edge,
and the task runs no Python an edge: :func:`_trace_rows` traces every edge, solves the
checks of its end vertex and keys it; the end vertices' rank tests and forces are then
NumPy's stacked SVD and solve over the batch, the same LAPACK calls as one vertex at a time
(:func:`._vertex.make_vertex`), so the same bits. Dead ends, a few in a thousand edges, are
traced again in Python for their reasons.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from .._jit import jit
from ._constraints import GAP_TOL, RANK_TOL, all_gaps, gap_rows, geometry
from ._symmetry import MATCH_TOL, _graph_key, _match_kernel, _relabel, _side_images, side_colours
from ._walk_kernel import UNTRACED
from ._tracer import SETTINGS, VERTEX, Trace, _trace_kernel, trace_with_flags
from ._vertex import VERTEX_KINDS, Vertex, classify_vertices

__all__ = ["TraceJobs", "TraceBatch", "trace_batch", "pack_traces", "trace_jobs",
           "TRACE_STATUS"]

#: Trace statuses by their code in :attr:`TraceBatch.status`.
TRACE_STATUS = ("vertex", "degenerate", "failed")

#: What the tracer reads of a start vertex.
_Start = namedtuple("_Start", ["positions", "active"])


@dataclass(frozen=True, eq=False)
class TraceJobs:
    """The edges a trace task follows: of vertices ``first_vertex`` on (consecutive ids),
    their ``positions`` (k, n, 2) and sorted ``active`` constraints (k, 2n), and which of
    those to trace (``pending``, (k, 2n) bool)."""

    first_vertex: int
    positions: np.ndarray
    active: np.ndarray
    pending: np.ndarray

    @property
    def end_vertex(self) -> int:
        return self.first_vertex + int(self.positions.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.pending.sum())


def trace_jobs(walker, start: int, chunk: int):
    """The next trace task's jobs: the vertices from ``start`` on until they hold ``chunk``
    untraced edges or the found vertices run out, as :class:`TraceJobs`; and the id after the
    last."""
    t = walker.tables
    end = min(len(walker.vertices), start + max(1, int(chunk)))
    pending = t.traced[start:end] == UNTRACED
    reached = np.flatnonzero(np.cumsum(pending.sum(axis=1)) >= chunk)
    if reached.size:
        end = start + int(reached[0]) + 1
        pending = pending[:end - start]
    jobs = TraceJobs(int(start), t.positions[start:end].copy(),
                     t.active[start:end].astype(np.int64), pending)
    return jobs, end


@dataclass(frozen=True, eq=False)
class TraceBatch:
    """The traces of vertices ``first_vertex .. end_vertex - 1``, one row a traced edge,
    grouped by source vertex in id order.

    ``source``, ``dropped``: the edge's vertex and the constraint that opens; ``status``: a
    code of :data:`TRACE_STATUS`; ``added``: the constraint that closed (-1 where none);
    ``length``, ``steps``: the trace's arc length and steps; ``positions`` (m, n, 2): where it
    ended; for an end vertex (status 0) ``active``, ``forces``, ``kind`` (a code of
    ``VERTEX_KINDS``), ``energy`` and ``key`` (the walk's :class:`VertexKeys`), zero
    elsewhere; ``reasons``: why a dead end is one ('' for a vertex).
    """

    first_vertex: int
    end_vertex: int
    source: np.ndarray
    dropped: np.ndarray
    status: np.ndarray
    added: np.ndarray
    length: np.ndarray
    steps: np.ndarray
    positions: np.ndarray
    active: np.ndarray
    forces: np.ndarray
    kind: np.ndarray
    energy: np.ndarray
    key: np.ndarray
    reasons: tuple

    def __len__(self) -> int:
        return int(self.source.shape[0])

    def trace(self, row: int) -> Trace:
        """Row ``row`` as a :class:`Trace` (the dead ends the walk keeps)."""
        status = TRACE_STATUS[int(self.status[row])]
        added = int(self.added[row])
        positions = self.positions[row].copy()
        vertex = self.vertex(row) if status == "vertex" else None
        return Trace(status, vertex, None if added < 0 else added, positions,
                     float(self.length[row]), int(self.steps[row]), self.reasons[row])

    def vertex(self, row: int) -> Vertex:
        """The end vertex of row ``row`` (status "vertex")."""
        positions, forces = self.positions[row].copy(), self.forces[row].copy()
        positions.setflags(write=False)
        forces.setflags(write=False)
        return Vertex(positions, tuple(int(k) for k in self.active[row]), forces,
                      VERTEX_KINDS[int(self.kind[row])], float(self.energy[row]))


def pack_traces(n: int, first_vertex: int, end_vertex: int, rows) -> TraceBatch:
    """A :class:`TraceBatch` from rows ``(source, dropped, Trace, key or None)`` grouped by
    source in id order."""
    m = len(rows)
    source = np.empty(m, dtype=np.int64)
    dropped = np.empty(m, dtype=np.int64)
    status = np.empty(m, dtype=np.int8)
    added = np.full(m, -1, dtype=np.int64)
    length = np.empty(m)
    steps = np.empty(m, dtype=np.int64)
    positions = np.empty((m, n, 2))
    active = np.zeros((m, 2 * n), dtype=np.int64)
    forces = np.zeros((m, 2 * n))
    kind = np.zeros(m, dtype=np.int8)
    energy = np.zeros(m)
    key = np.zeros(m, dtype=np.int64)
    reasons = []
    for r, (vid, k, trace, vertex_key) in enumerate(rows):
        source[r], dropped[r] = vid, k
        status[r] = TRACE_STATUS.index(trace.status)
        if trace.added is not None:
            added[r] = trace.added
        length[r], steps[r] = trace.length, trace.steps
        positions[r] = trace.positions
        reasons.append(trace.reason)
        v = trace.vertex
        if v is not None:
            active[r], forces[r] = v.active, v.forces
            kind[r], energy[r], key[r] = VERTEX_KINDS.index(v.kind), v.energy, vertex_key
    return TraceBatch(int(first_vertex), int(end_vertex), source, dropped, status, added,
                      length, steps, positions, active, forces, kind, energy, key,
                      tuple(reasons))


def trace_batch(scene, ceiling: float, mirror: bool, jobs: TraceJobs) -> TraceBatch:
    """Trace ``jobs`` and key each end vertex where it is found (the walk's
    :class:`~._symmetry.VertexKeys` under ``mirror``): one :class:`TraceBatch`, row for row
    what :func:`._tracer.trace_edge` and the keys give one edge at a time."""
    geom = geometry(scene, ceiling)
    n = scene.n
    x0 = np.ascontiguousarray(jobs.positions, dtype=np.float64).reshape(-1, 2 * n)
    active = np.ascontiguousarray(jobs.active, dtype=np.int64)
    pending = np.ascontiguousarray(jobs.pending, dtype=np.bool_)
    (source, dropped, code, x, rows, added, length, steps, gaps_ok, jac,
     key) = _trace_rows(geom.arrays, geom.size, x0, _mirrored(scene, jobs.positions), active,
                        pending, SETTINGS, np.ascontiguousarray(scene.species, dtype=np.int64),
                        side_colours(scene, mirror), n, geom.n_pairs, GAP_TOL, bool(mirror),
                        geom.pair_index.astype(np.int64),
                        _side_images(tuple(scene.cell.mirror_walls), True))
    m = source.shape[0]
    source += jobs.first_vertex
    status = np.full(m, -1, dtype=np.int8)  # settled below: a vertex, else a dead end's own
    forces = np.zeros((m, 2 * n))
    kind = np.zeros(m, dtype=np.int8)
    energy = np.zeros(m)
    candidate = np.flatnonzero((code == VERTEX) & gaps_ok)
    if candidate.size:
        sv = np.linalg.svd(jac[candidate], compute_uv=False)
        vertex = candidate[~(sv[:, -1] < RANK_TOL * sv[:, 0])]
        if vertex.size:
            f = np.linalg.solve(np.transpose(jac[vertex], (0, 2, 1)), geom.grad_energy)
            forces[vertex] = f
            kind[vertex] = classify_vertices(f, rows[vertex], n)
            status[vertex] = 0
            for r in vertex:
                energy[r] = float(scene.masses @ x[r].reshape(-1, 2)[:, 1])
    positions = x.reshape(m, n, 2)
    reasons = [""] * m
    for r in np.flatnonzero(status < 0):
        start = _Start(jobs.positions[source[r] - jobs.first_vertex],
                       tuple(int(k) for k in active[source[r] - jobs.first_vertex]))
        trace = trace_with_flags(scene, start, int(dropped[r]), ceiling)[0]
        status[r] = TRACE_STATUS.index(trace.status)
        added[r] = -1 if trace.added is None else trace.added
        reasons[r] = trace.reason
    rows[status != 0] = 0
    key[status != 0] = 0
    return TraceBatch(jobs.first_vertex, jobs.end_vertex, source, dropped, status, added,
                      length, steps, positions, rows, forces, kind, energy, key,
                      tuple(reasons))


def _mirrored(scene, positions):
    """The mirror images (k, n, 2) of start positions (k, n, 2)."""
    return np.ascontiguousarray(scene.cell.images(np.asarray(positions, dtype=np.float64),
                                                  True)[1])


@jit
def _trace_rows(cons, size, x0, mirrored0, active, pending, settings, species, colours, n,
                n_pairs, gap_tol, mirror, pair_index, sides_mirrored):
    """Trace every pending edge of the start vertices, in vertex then constraint order; for
    each end the tracer calls a vertex, the checks of :func:`._vertex.make_vertex` before its
    rank test (no other gap within ``gap_tol``, every active one within it), its active rows'
    Jacobian and its key.

    An end that is a later start of the task (its key, its positions or their mirror image
    within MATCH_TOL, its active set mapped onto the start's) is the edge the merge will mark
    at that start, and which it will then not trace: the start's constraint is not traced
    here either. The rule only saves work: where the merge does mark another vertex (a rare
    tie of two matches) it traces the constraint itself (:meth:`._walk.Walker.process_batch`).
    """
    dim = 2 * n
    pending = pending.copy()
    m = 0
    for v in range(pending.shape[0]):
        for p in range(dim):
            if pending[v, p]:
                m += 1
    start_key = np.empty(pending.shape[0], dtype=np.int64)
    for v in range(pending.shape[0]):
        start_key[v] = _graph_key(active[v], n, n_pairs, cons.pi, cons.pj, species, colours)
    source = np.empty(m, dtype=np.int64)
    dropped = np.empty(m, dtype=np.int64)
    code = np.empty(m, dtype=np.int64)
    x_end = np.empty((m, dim))
    rows_end = np.zeros((m, dim), dtype=np.int64)
    added = np.empty(m, dtype=np.int64)
    length = np.empty(m)
    steps = np.empty(m, dtype=np.int64)
    gaps_ok = np.zeros(m, dtype=np.bool_)
    jac = np.zeros((m, dim, dim))
    key = np.zeros(m, dtype=np.int64)
    gaps = np.empty(size)
    res = np.empty(dim)
    perm = np.empty(n, dtype=np.int64)
    mapped = np.empty(dim, dtype=np.int64)
    tol2 = MATCH_TOL * MATCH_TOL
    r = 0
    for v in range(pending.shape[0]):
        for p in range(dim):
            if not pending[v, p]:
                continue
            status, x, rows, add, ln, n_steps, _, _ = _trace_kernel(
                cons, size, x0[v], active[v], active[v, p], settings)
            source[r], dropped[r], code[r] = v, active[v, p], status
            x_end[r] = x
            added[r], length[r], steps[r] = add, ln, n_steps
            if status == VERTEX:
                rows_end[r] = rows
                all_gaps(x, cons, gaps)
                gaps_ok[r] = _vertex_gaps_ok(gaps, rows, gap_tol)
                gap_rows(x, rows, dim, cons, jac[r], res)
                key[r] = _graph_key(rows, n, n_pairs, cons.pi, cons.pj, species, colours)
                if gaps_ok[r]:
                    _skip_later_start(v, key[r], x.reshape(n, 2), rows, add, x0, mirrored0,
                                      active, pending, start_key, species, mirror, tol2,
                                      pair_index, cons.pi, cons.pj, sides_mirrored, n,
                                      n_pairs, size, perm, mapped)
            r += 1
    return (source[:r], dropped[:r], code[:r], x_end[:r], rows_end[:r], added[:r], length[:r],
            steps[:r], gaps_ok[:r], jac[:r], key[:r])


@jit
def _skip_later_start(v, end_key, end, rows, add, x0, mirrored0, active, pending, start_key,
                      species, mirror, tol2, pair_index, pi, pj, sides_mirrored, n, n_pairs,
                      size, perm, mapped):
    """Unmark the constraint of a later start ``w > v`` that the end of ``v``'s trace is
    (see :func:`_trace_rows`)."""
    dim = 2 * n
    for w in range(v + 1, pending.shape[0]):
        if start_key[w] != end_key:
            continue
        start = x0[w].reshape(n, 2)
        if _match_kernel(start, end, species, tol2, perm):
            sides = np.arange(sides_mirrored.shape[0])
        elif mirror and _match_kernel(mirrored0[w], end, species, tol2, perm):
            sides = sides_mirrored  # the end is the start's mirror image
        else:
            continue
        table = _relabel(pair_index, pi, pj, perm, sides, n, n_pairs, size)
        for c in range(dim):
            mapped[c] = table[rows[c]]
        mapped.sort()
        for c in range(dim):
            if mapped[c] != active[w, c]:
                return
        far = table[add]
        for c in range(dim):
            if active[w, c] == far:
                pending[w, c] = False
        return


@jit
def _vertex_gaps_ok(gaps, rows, gap_tol):
    """Not ``gaps[others].min() < gap_tol or abs(gaps[rows]).max() > gap_tol``, NumPy's
    reductions (a NaN makes either comparison false)."""
    size = gaps.shape[0]
    is_row = np.zeros(size, dtype=np.bool_)
    for a in range(rows.shape[0]):
        is_row[rows[a]] = True
    low = np.inf
    high = 0.0
    for k in range(size):
        g = gaps[k]
        if is_row[k]:
            if g != g or high != high:
                high = np.nan
            else:
                high = max(high, abs(g))
        elif g != g or low != low:
            low = np.nan
        else:
            low = min(low, g)
    return not (low < gap_tol or high > gap_tol)
