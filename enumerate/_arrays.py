"""Small compiled array helpers that keep numba's costly generic paths out of the kernels.

``sort_prefix`` sorts a few entries in place without the allocation of ``np.sort``.

An array assigned to a slice (``a[:, :] = b``) makes numba compile its shape-mismatch error,
whose message is formatted at run time: ``str`` of integers, ``join``, string concatenation,
several seconds of compile time on a machine's first run, linked into every kernel that does
it. The kernels copy element by element instead (the same values, nothing to check: every copy
here is between arrays of one shape).
"""

from __future__ import annotations

from ._jit import jit_borrowing


@jit_borrowing
def copy_into(src, dst):
    """``dst[:, :] = src`` for two 2-d arrays of one shape, element by element."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@jit_borrowing
def sort_prefix(values, count):
    """Insertion sort of ``values[:count]`` in place (a handful of entries)."""
    for i in range(1, count):
        v = values[i]
        j = i - 1
        while j >= 0 and values[j] > v:
            values[j + 1] = values[j]
            j -= 1
        values[j + 1] = v
