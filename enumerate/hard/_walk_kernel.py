"""The walk's merge, compiled: the look-up of a trace's end among the vertices found, the
marks of traced constraints, and the edges, over the arrays of :class:`WalkTables`.

The merge is the walk's one serial part (vertices are processed strictly in id order), so it
runs here, one compiled call for a whole task's traces, with no Python object per edge.
Its rules are the plain walker's, step for step (the tests keep that walker as the oracle):

* a trace's end is looked up among the vertices with its key (:func:`._symmetry.vertex_key`),
  in id order, a vertex of energy within ``SAME_ENERGY`` compared by ``_match_kernel`` with the
  end and then with its mirror image; without a hit there, among the other vertices of
  nearly its energy (one that matches in positions but not in active set);
* a vertex's constraint is *traced* once an edge or a dead end holds it, and so is its image
  under the vertex's mirror symmetry (the one symmetry a configuration of distinct disks can
  have besides the identity); the outcome is an edge id, or ``FAILED`` or ``DEGENERATE``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ._symmetry import MATCH_TOL, _match_kernel, _relabel

__all__ = ["WalkTables", "SAME_ENERGY", "UNTRACED", "FAILED", "DEGENERATE", "DONE",
           "MAX_VERTICES", "MISSING"]

#: Two vertices are compared only when their energies agree to this: the energy is sum m_i y_i,
#: and positions that match within MATCH_TOL give energies within about 1e-8 of each other.
SAME_ENERGY = 1e-6

#: Outcomes of a traced constraint besides an edge id (which is >= 0).
UNTRACED, FAILED, DEGENERATE = -1, -2, -3
#: How a merge call ended: every vertex of the batch processed; a new vertex would exceed the
#: limit; a constraint to trace has no trace in the batch.
DONE, MAX_VERTICES, MISSING = 0, 1, 2
#: The columns of ``WalkTables.counts``.
N_VERTICES, N_EDGES, N_SYMMETRIC, N_TRACES, NEXT_VERTEX = range(5)


class WalkTables:
    """The walk's arrays, grown by doubling: vertices, their marks, their mirror symmetries,
    the key and energy indexes (open addressing over two arrays, at most half full), and the
    edges.

    Rows beyond ``counts[N_VERTICES]`` (``counts[N_EDGES]``, ...) are capacity, at most as
    many again as the rows used. Bytes a vertex: ``2n * 8`` each for its positions, their
    mirror image, its forces and its marks, ``2n * 4`` for its active constraints, 41 for its
    kind, energy, key, index links and symmetry row (:meth:`row_bytes`: 617 at N = 8), and 32
    to 256 in the two indexes (2 to 8 slots of 16 bytes a vertex in each); 40 bytes an edge.
    """

    def __init__(self, n: int, size: int):
        self.n, self.size = n, size
        self.counts = np.zeros(5, dtype=np.int64)
        self.key_head = _empty_index(64)    # vertex key -> the last vertex with it
        self.level_head = _empty_index(64)  # energy level -> the last vertex at it
        self._vertex_capacity = self._edge_capacity = self._symmetric_capacity = 0
        self.positions = np.zeros((0, n, 2))
        self.mirrored = np.zeros((0, n, 2))  # the mirror image of each vertex's positions
        self.active = np.zeros((0, 2 * n), dtype=np.int32)
        self.forces = np.zeros((0, 2 * n))
        self.kind = np.zeros(0, dtype=np.int8)
        self.energy = np.zeros(0)
        self.key = np.zeros(0, dtype=np.int64)
        self.next_key = np.zeros(0, dtype=np.int64)
        self.next_level = np.zeros(0, dtype=np.int64)
        self.symmetric = np.zeros(0, dtype=np.int64)  # row of the mirror table, or -1
        self.traced = np.zeros((0, 2 * n), dtype=np.int64)
        self.mirror_table = np.zeros((0, size), dtype=np.int64)
        self.edges = np.zeros((0, 4), dtype=np.int64)  # source, dropped, target, added
        self.edge_length = np.zeros(0)

    def reserve(self, vertices: int, edges: int):
        """Room for ``vertices`` more vertices (and as many mirror tables) and ``edges``
        more edges."""
        c = self.counts
        need = int(c[N_VERTICES]) + vertices
        if need > self._vertex_capacity:
            cap = max(need, 2 * self._vertex_capacity, 64)
            for name in ("positions", "mirrored", "active", "forces", "kind", "energy", "key",
                         "next_key", "next_level", "symmetric", "traced"):
                setattr(self, name, _grown(getattr(self, name), cap))
            self._vertex_capacity = cap
        if 2 * need > self.key_head.shape[1]:  # each index at most half full
            size = 1 << int(4 * need - 1).bit_length()
            self.key_head = _rehashed(self.key_head, size)
            self.level_head = _rehashed(self.level_head, size)
        need = int(c[N_SYMMETRIC]) + vertices
        if need > self._symmetric_capacity:
            cap = max(need, 2 * self._symmetric_capacity, 16)
            self.mirror_table = _grown(self.mirror_table, cap)
            self._symmetric_capacity = cap
        need = int(c[N_EDGES]) + edges
        if need > self._edge_capacity:
            cap = max(need, 2 * self._edge_capacity, 256)
            self.edges = _grown(self.edges, cap)
            self.edge_length = _grown(self.edge_length, cap)
            self._edge_capacity = cap

    def row_bytes(self) -> int:
        """Bytes a vertex row takes in the arrays (the dictionaries and capacity aside)."""
        names = ("positions", "mirrored", "active", "forces", "kind", "energy", "key",
                 "next_key", "next_level", "symmetric", "traced")
        return sum(getattr(self, name).itemsize * int(np.prod(getattr(self, name).shape[1:]))
                   for name in names)

    def arrays(self) -> tuple:
        """The tables as the kernels take them."""
        return (self.counts, self.key_head, self.level_head, self.positions, self.mirrored,
                self.active, self.forces, self.kind, self.energy, self.key, self.next_key,
                self.next_level, self.symmetric, self.traced, self.mirror_table, self.edges,
                self.edge_length)


def _empty_index(slots):
    """An index of ``slots`` (a power of 2) empty slots: row 0 the keys, row 1 the heads."""
    out = np.empty((2, slots), dtype=np.int64)
    out[1] = -1
    return out


def _rehashed(index, slots):
    out = _empty_index(slots)
    _reinsert(index, out)
    return out


def _grown(array, rows):
    out = np.zeros((rows,) + array.shape[1:], dtype=array.dtype)
    out[:array.shape[0]] = array
    return out


# --- kernels -------------------------------------------------------------------------------

@jit
def _slot(index, key):
    """The slot of ``key`` in an open-addressing index (linear probing, a multiplicative
    hash): where it is, or the empty slot where it goes."""
    mask = index.shape[1] - 1
    i = np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(33)) & mask
    while index[1, i] >= 0 and index[0, i] != key:
        i = (i + 1) & mask
    return i


@jit
def _reinsert(old, new):
    for i in range(old.shape[1]):
        if old[1, i] >= 0:
            j = _slot(new, old[0, i])
            new[0, j], new[1, j] = old[0, i], old[1, i]



@jit
def _position(active_row, k):
    """Index of constraint ``k`` in a vertex's sorted active constraints, or -1."""
    for p in range(active_row.shape[0]):
        if active_row[p] == k:
            return p
    return -1


@jit
def _mark(tables, vid, k, outcome):
    """Constraint ``k`` of vertex ``vid`` and its mirror image traced, unless they were."""
    active, symmetric, traced, mirror_table = tables[5], tables[12], tables[13], tables[14]
    p = _position(active[vid], k)
    if p >= 0 and traced[vid, p] == UNTRACED:
        traced[vid, p] = outcome
    if symmetric[vid] >= 0:
        p = _position(active[vid], mirror_table[symmetric[vid], k])
        if p >= 0 and traced[vid, p] == UNTRACED:
            traced[vid, p] = outcome


@jit
def _chain(head, start_key, links, out, count):
    """Append the ids on the linked list of ``start_key`` to ``out[count:]``; the new count."""
    vid = head[1, _slot(head, start_key)]
    while vid >= 0:
        if count == out.shape[0]:
            grown = np.empty(2 * out.shape[0], dtype=np.int64)
            grown[:count] = out[:count]
            out = grown
        out[count] = vid
        count += 1
        vid = links[vid]
    return out, count


@jit
def _first_match(tables, ids, count, query, mirrored_query, energy_q, species, mirror, perm):
    """The first of ``ids[:count]`` (ascending) that matches the query or its mirror image;
    (vid, mirrored) or (-1, False)."""
    positions, energy = tables[3], tables[8]
    tol2 = MATCH_TOL * MATCH_TOL
    ids[:count].sort()
    for c in range(count):
        vid = ids[c]
        if abs(energy[vid] - energy_q) > SAME_ENERGY:
            continue
        if _match_kernel(positions[vid], query, species, tol2, perm):
            return vid, False
        if mirror and _match_kernel(positions[vid], mirrored_query, species, tol2, perm):
            return vid, True
    return -1, False


@jit
def _find(tables, query, mirrored_query, energy_q, key_q, species, mirror, perm):
    """The vertex a configuration is, up to swaps of equal disks (and the mirror): (vid,
    mirrored), with ``perm`` the match; (-1, False) when it is new."""
    key_head, level_head, key, next_key, next_level = (tables[1], tables[2], tables[9],
                                                       tables[10], tables[11])
    ids = np.empty(8, dtype=np.int64)
    ids, count = _chain(key_head, key_q, next_key, ids, 0)
    vid, mirrored = _first_match(tables, ids, count, query, mirrored_query, energy_q, species,
                                 mirror, perm)
    if vid >= 0:
        return vid, mirrored
    level = np.int64(math.floor(energy_q / SAME_ENERGY))
    count = 0
    for b in range(level - 1, level + 2):
        ids, count = _chain(level_head, b, next_level, ids, count)
    kept = 0
    for c in range(count):  # the bucket's own vertices were compared above
        if key[ids[c]] != key_q:
            ids[kept] = ids[c]
            kept += 1
    return _first_match(tables, ids, kept, query, mirrored_query, energy_q, species, mirror,
                        perm)


@jit
def _add(tables, positions_q, mirrored_q, active_q, forces_q, kind_q, energy_q, key_q,
         species, mirror, geometry):
    """Append a new vertex (room reserved); its id."""
    (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy, key,
     next_key, next_level, symmetric, traced, mirror_table) = tables[:15]
    pair_index, pi, pj, sides_mirrored, n, n_pairs, size = geometry
    vid = counts[N_VERTICES]
    positions[vid] = positions_q
    mirrored[vid] = mirrored_q
    active[vid] = active_q
    forces[vid] = forces_q
    kind[vid] = kind_q
    energy[vid] = energy_q
    key[vid] = key_q
    i = _slot(key_head, key_q)
    next_key[vid] = key_head[1, i]
    key_head[0, i], key_head[1, i] = key_q, vid
    level = np.int64(math.floor(energy_q / SAME_ENERGY))
    i = _slot(level_head, level)
    next_level[vid] = level_head[1, i]
    level_head[0, i], level_head[1, i] = level, vid
    traced[vid] = UNTRACED
    symmetric[vid] = -1
    perm = np.empty(n, dtype=np.int64)
    if mirror and _match_kernel(positions_q, mirrored_q, species, MATCH_TOL * MATCH_TOL, perm):
        row = counts[N_SYMMETRIC]
        mirror_table[row] = _relabel(pair_index, pi, pj, perm, sides_mirrored, n, n_pairs, size)
        symmetric[vid] = row
        counts[N_SYMMETRIC] = row + 1
    counts[N_VERTICES] = vid + 1
    return vid


# The kernels Python calls take the tables and the geometry as separate arrays: numba types a
# tuple of arrays in Python, at a cost of tens of microseconds a call, and an array in C.

@jit
def find_vertex(counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
                key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length,
                query, mirrored_query, energy_q, key_q, species, mirror, pair_index, pi, pj,
                sides_mirrored, n, n_pairs, size):
    """(vid, constraint table from the query's indices to the vertex's), or (-1, empty)."""
    tables = (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
              key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length)
    geometry = (pair_index, pi, pj, sides_mirrored, n, n_pairs, size)
    perm = np.empty(n, dtype=np.int64)
    vid, was_mirrored = _find(tables, query, mirrored_query, energy_q, key_q, species, mirror,
                              perm)
    if vid < 0:
        return vid, np.empty(0, dtype=np.int64)
    return vid, _table(perm, was_mirrored, geometry)


@jit
def _table(perm, was_mirrored, geometry):
    pair_index, pi, pj, sides_mirrored, n, n_pairs, size = geometry
    if was_mirrored:
        return _relabel(pair_index, pi, pj, perm, sides_mirrored, n, n_pairs, size)
    sides = np.arange(sides_mirrored.shape[0])
    return _relabel(pair_index, pi, pj, perm, sides, n, n_pairs, size)


@jit
def add_vertex(counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
               key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length,
               positions_q, mirrored_q, active_q, forces_q, kind_q, energy_q, key_q, species,
               mirror, pair_index, pi, pj, sides_mirrored, n, n_pairs, size):
    """:func:`_add` for Python (a seed, a restored vertex)."""
    tables = (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
              key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length)
    geometry = (pair_index, pi, pj, sides_mirrored, n, n_pairs, size)
    return _add(tables, positions_q, mirrored_q, active_q, forces_q, kind_q, energy_q, key_q,
                species, mirror, geometry)


@jit
def mark(counts, key_head, level_head, positions, mirrored, active, forces, kind, energy, key,
         next_key, next_level, symmetric, traced, mirror_table, edges, edge_length, vid, k,
         outcome):
    """:func:`_mark` for Python (a restored dead end)."""
    tables = (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
              key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length)
    _mark(tables, vid, k, outcome)


@jit
def restore_edges(counts, key_head, level_head, positions, mirrored, active, forces, kind,
                  energy, key, next_key, next_level, symmetric, traced, mirror_table, edges,
                  edge_length, first):
    """Mark both ends of the edges from ``first`` on (a restored walk)."""
    tables = (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
              key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length)
    for e in range(first, counts[N_EDGES]):
        _mark(tables, edges[e, 0], edges[e, 1], e)
        _mark(tables, edges[e, 2], edges[e, 3], e)


@jit
def merge_batch(counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
                key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length,
                end_vertex, source, dropped, status, added, length, positions_b, mirrored_b,
                active_b, forces_b, kind_b, energy_b, key_b, species, mirror, pair_index, pi,
                pj, sides_mirrored, n_disks, n_pairs, size, max_vertices, dead):
    """Process vertices ``next_vertex .. end_vertex - 1`` with the batch's traces.

    The batch's rows are grouped by source vertex in id order. A vertex's untraced
    constraints are merged in index order, each with its row: a dead end (``status`` 1
    degenerate, 2 failed) marks it, an end vertex is found or added, and the edge is added
    unless its far end is traced already. Dead ends are written to ``dead`` as rows
    (source, dropped, batch row, 0 for the trace's own status or 1 for an end that matches a
    vertex in positions but not in active set). Returns (how it ended, dead ends written,
    and for ``MISSING`` the constraint without a trace).
    """
    tables = (counts, key_head, level_head, positions, mirrored, active, forces, kind, energy,
              key, next_key, next_level, symmetric, traced, mirror_table, edges, edge_length)
    geometry = (pair_index, pi, pj, sides_mirrored, n_disks, n_pairs, size)
    n = n_disks
    n_dead = 0
    perm = np.empty(n, dtype=np.int64)
    mapped = np.empty(2 * n, dtype=np.int64)
    row0 = 0
    rows = source.shape[0]
    while counts[NEXT_VERTEX] < end_vertex:
        a = counts[NEXT_VERTEX]
        while row0 < rows and source[row0] < a:
            row0 += 1
        row1 = row0
        while row1 < rows and source[row1] == a:
            row1 += 1
        for p in range(2 * n):
            if traced[a, p] != UNTRACED:
                continue
            k = active[a, p]
            r = row0
            while r < row1 and dropped[r] != k:
                r += 1
            if r == row1:
                return MISSING, n_dead, k
            counts[N_TRACES] += 1
            if status[r] != 0:
                dead[n_dead, 0], dead[n_dead, 1], dead[n_dead, 2], dead[n_dead, 3] = a, k, r, 0
                n_dead += 1
                _mark(tables, a, k, FAILED if status[r] == 2 else DEGENERATE)
                continue
            b, was_mirrored = _find(tables, positions_b[r], mirrored_b[r], energy_b[r], key_b[r],
                                    species, mirror, perm)
            if b < 0:
                if max_vertices >= 0 and counts[N_VERTICES] >= max_vertices:
                    return MAX_VERTICES, n_dead, k
                b = _add(tables, positions_b[r], mirrored_b[r], active_b[r], forces_b[r],
                         kind_b[r], energy_b[r], key_b[r], species, mirror, geometry)
                far = added[r]
            else:
                table = _table(perm, was_mirrored, geometry)
                far = table[added[r]]
                for c in range(2 * n):
                    mapped[c] = table[active_b[r, c]]
                mapped.sort()
                same = True
                for c in range(2 * n):
                    if mapped[c] != active[b, c]:
                        same = False
                if not same:
                    dead[n_dead, 0], dead[n_dead, 1], dead[n_dead, 2], dead[n_dead, 3] = a, k, r, 1
                    n_dead += 1
                    _mark(tables, a, k, DEGENERATE)
                    continue
            e = counts[N_EDGES]
            q = _position(active[b], far)
            outcome = traced[b, q] if traced[b, q] != UNTRACED else e
            _mark(tables, a, k, outcome)
            _mark(tables, b, far, outcome)
            if outcome == e:
                edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3] = a, k, b, far
                edge_length[e] = length[r]
                counts[N_EDGES] = e + 1
        counts[NEXT_VERTEX] = a + 1
    return DONE, n_dead, -1
