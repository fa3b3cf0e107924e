"""Compiled helper for Delta R: the row-minimum assignment and whether it is a permutation."""

from __future__ import annotations

import numpy as np

from mspackings.enumerate import jit


@jit
def row_minimum(a, b, ra, rb, species):
    """Sum over non-rattlers of ``a`` of the squared distance to the nearest same-species
    non-rattler of ``b`` (an image of a packing: the caller mirrors it, see
    ``Walls.images``), and whether those nearest disks are all distinct.

    The sum bounds every assignment from below; when the nearest disks are distinct it is the
    optimal assignment itself.
    """
    n = a.shape[0]
    used = np.zeros(n, dtype=np.bool_)
    total = 0.0
    distinct = True
    for i in range(n):
        if ra[i]:
            continue
        best = np.inf
        arg = -1
        for j in range(n):
            if rb[j] or species[j] != species[i]:
                continue
            dx = a[i, 0] - b[j, 0]
            dy = a[i, 1] - b[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                arg = j
        if arg < 0:
            return np.inf, False
        if used[arg]:
            distinct = False
        used[arg] = True
        total += best
    return total, distinct
