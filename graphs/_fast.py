"""Compiled helper for Delta R: the row-minimum assignment and whether it is a permutation."""

from __future__ import annotations

import functools

import numpy as np

from mspackings.enumerate import displacement, jit


@jit
def _row_minimum(geometry, cell, a, b, ra, rb, species):
    """Sum over non-rattlers of ``a`` of the squared distance to the nearest same-species
    non-rattler of ``b`` (an image of a packing: the caller mirrors it, see
    ``Boundary.images``), and whether those nearest disks are all distinct; distances are
    the boundary's (``geometry`` and ``cell`` are ``Scene.cell.kernel_key`` and
    ``Scene.cell.params``; the key must be a compile-time literal: see :func:`row_minimum`).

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
            dx, dy = displacement(geometry, cell, a[i, 0], a[i, 1], b[j, 0], b[j, 1])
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


@functools.cache
def row_minimum(geometry: int):
    """:func:`_row_minimum` with the boundary's key ``geometry`` (``Scene.cell.kernel_key``)
    frozen in as a compile-time literal: ``row_minimum(key)(cell, a, b, ra, rb, species)``."""
    key = int(geometry)

    @jit
    def compiled(cell, a, b, ra, rb, species):
        return _row_minimum(key, cell, a, b, ra, rb, species)

    return compiled


@functools.cache
def rows_minimum(geometry: int):
    """:func:`_row_minimum` over rows: ``rows_minimum(key)(cell, a, b, ra, rb, species, low,
    distinct)`` fills ``low[r]`` and ``distinct[r]`` for each pair of packings ``a[r]``,
    ``b[r]`` (masks ``ra[r]``, ``rb[r]``) in one compiled call."""
    key = int(geometry)

    @jit
    def compiled(cell, a, b, ra, rb, species, low, distinct):
        for r in range(a.shape[0]):
            low[r], distinct[r] = _row_minimum(key, cell, a[r], b[r], ra[r], rb[r], species)

    return compiled
