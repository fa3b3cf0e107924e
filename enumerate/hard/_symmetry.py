"""Symmetries of the hard-disk walk: configurations equal up to swaps of equal disks and the
mirror image, and what such a map does to constraint indices.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ._constraints import SIDES

__all__ = ["matches", "signature", "relabel", "MATCH_TOL"]

#: Two configurations are one when every disk matches within this distance.
MATCH_TOL = 1e-8


def relabel(geom, perm, mirrored):
    """Map constraint indices under disk ``i -> perm[i]`` and, if mirrored, the cell's walls
    under its mirror (``Scene.cell.mirror_walls``); the ceiling stays."""
    n, table = geom.n, np.empty(geom.size, dtype=np.intp)
    table[:geom.n_pairs] = geom.pair_index[perm[geom.i], perm[geom.j]]
    swap = geom.scene.cell.mirror_walls
    for side in range(len(SIDES)):
        target = swap[side] if (mirrored and side < len(swap)) else side
        table[geom.n_pairs + side * n + np.arange(n)] = geom.n_pairs + target * n + perm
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


def signature(geom, active, mirror):
    """Contact types up to swaps of equal disks (and of the walls when mirrored): a hash key."""
    species = geom.scene.species
    names = []
    for k in active:
        label = geom.labels[k]
        if label[0] == "pair":
            names.append(("pair",) + tuple(sorted((species[label[1]], species[label[2]]))))
        else:
            side = "wall" if mirror and label[0] in ("left", "right") else label[0]
            names.append((side, species[label[1]]))
    return tuple(sorted(names))
