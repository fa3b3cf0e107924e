"""Symmetries of the hard-disk walk: configurations equal up to swaps of equal disks and the
mirror image, what such a map does to constraint indices, and a key that symmetric vertices
share.
"""

from __future__ import annotations

import functools

import numpy as np

from .._arrays import sort_prefix
from .._jit import jit
from ._constraints import SIDES, geometry

__all__ = ["matches", "relabel", "vertex_key", "side_colours", "VertexKeys", "MATCH_TOL"]

#: Two configurations are one when every disk matches within this distance.
MATCH_TOL = 1e-8


def relabel(geom, perm, mirrored):
    """Map constraint indices under disk ``i -> perm[i]`` and, if mirrored, the cell's walls
    under its mirror (``Scene.cell.mirror_walls``); the ceiling stays."""
    return _relabel(geom.pair_index, geom.arrays.pi, geom.arrays.pj,
                    np.asarray(perm, dtype=np.int64),
                    _side_images(tuple(geom.scene.cell.mirror_walls), bool(mirrored)), geom.n,
                    geom.n_pairs, geom.size)


@functools.lru_cache(maxsize=None)
def _side_images(mirror_walls: tuple, mirrored: bool) -> np.ndarray:
    """Where each side of :data:`SIDES` goes: its mirror wall when mirrored, else itself."""
    images = np.array([mirror_walls[s] if (mirrored and s < len(mirror_walls)) else s
                       for s in range(len(SIDES))], dtype=np.int64)
    images.setflags(write=False)  # one cached array for every call
    return images


@jit
def _relabel(pair_index, pi, pj, perm, sides, n, n_pairs, size):
    table = np.empty(size, dtype=np.intp)
    for k in range(n_pairs):
        table[k] = pair_index[perm[pi[k]], perm[pj[k]]]
    for s in range(sides.shape[0]):
        for d in range(n):
            table[n_pairs + s * n + d] = n_pairs + sides[s] * n + perm[d]
    return table


def matches(scene, target, query, mirror):
    """All (perm, mirrored) with ``transform(query)[i] == target[perm[i]]`` within MATCH_TOL.

    Disks of a configuration are at least a small diameter apart, far more than MATCH_TOL, so a
    disk has at most one partner within it: each query disk takes the first target disk of its
    species within MATCH_TOL, and a match is a permutation (no target taken twice).
    """
    found = []
    target = np.ascontiguousarray(target, dtype=np.float64)
    query = np.ascontiguousarray(query, dtype=np.float64)
    for mirrored, image in enumerate(scene.cell.images(query, mirror)):
        perm = np.empty(scene.n, dtype=np.intp)
        if _match_kernel(target, image, scene.species, MATCH_TOL**2, perm):
            found.append((perm, bool(mirrored)))
    return found


@jit
def _match_kernel(target, query, species, tol2, perm):
    n = query.shape[0]
    taken = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        qx = query[i, 0]
        qy = query[i, 1]
        perm[i] = -1
        for j in range(n):
            if species[j] == species[i] and not taken[j]:
                dx, dy = qx - target[j, 0], qy - target[j, 1]
                if dx * dx + dy * dy <= tol2:
                    perm[i] = j
                    taken[j] = True
                    break
        if perm[i] < 0:
            return False
    return True


def side_colours(scene, mirror: bool) -> np.ndarray:
    """The colour of each side of :data:`SIDES` in :func:`vertex_key`'s graph: a wall and its
    mirror image share one when ``mirror`` (the ceiling is its own)."""
    swap = scene.cell.mirror_walls
    out = np.arange(len(SIDES), dtype=np.int64)
    if mirror:
        for side, image in enumerate(swap):
            out[side] = min(side, image)
    return out


def vertex_key(geom, active, colours) -> int:
    """A 63-bit integer that a vertex shares with every image of it under swaps of equal disks
    (and the mirror, when ``colours`` from :func:`side_colours` merge the walls it swaps).

    The key is a hash of the active-constraint graph: disks coloured by species, one node per
    side coloured by ``colours``, an edge per active constraint, refined by colour refinement
    (Weisfeiler-Lehman, n rounds) and folded over the sorted colours. Refinement commutes with
    relabelling, so symmetric vertices share the key; distinct vertices may share it too (one
    graph with two embeddings, or a hash collision), which a look-up settles by :func:`matches`.
    The hash is integer arithmetic only, the same on every host.
    """
    return int(_graph_key(np.asarray(active, dtype=np.int64), geom.n, geom.n_pairs,
                          geom.arrays.pi, geom.arrays.pj, geom.scene.species.astype(np.int64),
                          colours))


class VertexKeys:
    """The :func:`vertex_key` of a scene's vertices under one ceiling and mirror setting, as
    ``keys(vertex)`` (the walk's, and its workers', so that a trace's end is keyed where it is
    found)."""

    def __init__(self, scene, ceiling: float | None = None, mirror: bool = True):
        self.geometry = geometry(scene, ceiling)
        self.colours = side_colours(scene, mirror)

    def __call__(self, vertex) -> int:
        return vertex_key(self.geometry, vertex.active, self.colours)


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@jit
def _fold(h, v):
    """splitmix64's finaliser of ``h`` combined with ``v`` (both uint64)."""
    x = h ^ (v + _GOLDEN + (h << np.uint64(6)) + (h >> np.uint64(2)))
    x = (x ^ (x >> np.uint64(30))) * _MIX1
    x = (x ^ (x >> np.uint64(27))) * _MIX2
    return x ^ (x >> np.uint64(31))


@jit
def _graph_key(active, n, n_pairs, pi, pj, species, colours):
    m = n + colours.shape[0]  # disks, then one node per side
    degree = np.zeros(m + 1, dtype=np.int64)
    ends = np.empty((active.shape[0], 2), dtype=np.int64)
    for e in range(active.shape[0]):
        k = active[e]
        if k < n_pairs:
            ends[e, 0], ends[e, 1] = pi[k], pj[k]
        else:
            ends[e, 0], ends[e, 1] = (k - n_pairs) % n, n + (k - n_pairs) // n
        degree[ends[e, 0] + 1] += 1
        degree[ends[e, 1] + 1] += 1
    start = np.cumsum(degree)  # node v's neighbours are adjacent[start[v]:start[v + 1]]
    adjacent = np.empty(start[m], dtype=np.int64)
    filled = start[:m].copy()
    for e in range(active.shape[0]):
        for side in range(2):
            v = ends[e, side]
            adjacent[filled[v]] = ends[e, 1 - side]
            filled[v] += 1
    colour = np.empty(m, dtype=np.uint64)
    for v in range(n):
        colour[v] = np.uint64(species[v])
    for s in range(colours.shape[0]):
        colour[n + s] = np.uint64(2 + colours[s])
    around = np.empty(max(1, start[m]), dtype=np.uint64)
    new = np.empty(m, dtype=np.uint64)
    for _ in range(n):
        for v in range(m):
            count = start[v + 1] - start[v]
            for c in range(count):
                around[c] = colour[adjacent[start[v] + c]]
            sort_prefix(around, count)
            h = _fold(colour[v], np.uint64(count))
            for c in range(count):
                h = _fold(h, around[c])
            new[v] = h
        colour[:] = new
    sort_prefix(colour, m)
    h = np.uint64(m)
    for v in range(m):
        h = _fold(h, colour[v])
    return np.int64(h >> np.uint64(1))
