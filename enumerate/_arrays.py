"""Small compiled array helpers that keep numba's costly generic paths out of the kernels.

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
