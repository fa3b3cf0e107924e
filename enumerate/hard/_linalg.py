"""Small dense linear algebra for the compiled tracer: LU with partial pivoting and Cholesky.

The matrices are at most ``2N x 2N`` (a vertex's active Jacobian), so plain loops in a fixed
order of operations beat a call into LAPACK and give the same bits on every host. The factors
are written in place into work arrays the caller owns; only the leading ``k x k`` block is read.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["lu", "lu_solve", "cholesky", "cholesky_solve"]


@jit
def lu(a, k, piv):
    """LU with partial pivoting of ``a[:k, :k]`` in place; smallest / largest |pivot|.

    Returns 0.0 when a pivot is exactly zero or not a number (singular: no solve possible).
    """
    small = np.inf
    large = 0.0
    for c in range(k):
        p = c
        best = abs(a[c, c])
        for r in range(c + 1, k):
            v = abs(a[r, c])
            if v > best:
                best = v
                p = r
        piv[c] = p
        if not best > 0.0:
            return 0.0
        if p != c:
            for q in range(k):
                tmp = a[c, q]
                a[c, q] = a[p, q]
                a[p, q] = tmp
        small = min(small, best)
        large = max(large, best)
        inv = 1.0 / a[c, c]
        for r in range(c + 1, k):
            lrc = a[r, c] * inv
            a[r, c] = lrc
            if lrc != 0.0:
                for q in range(c + 1, k):
                    a[r, q] -= lrc * a[c, q]
    return small / large


@jit
def lu_solve(a, k, piv, b):
    """Solve with the factors of :func:`lu`; ``b[:k]`` is overwritten by the solution."""
    for c in range(k):
        p = piv[c]
        if p != c:
            tmp = b[c]
            b[c] = b[p]
            b[p] = tmp
    for r in range(k):
        s = b[r]
        for q in range(r):
            s -= a[r, q] * b[q]
        b[r] = s
    for r in range(k - 1, -1, -1):
        s = b[r]
        for q in range(r + 1, k):
            s -= a[r, q] * b[q]
        b[r] = s / a[r, r]


@jit
def cholesky(a, k):
    """Lower Cholesky factor of ``a[:k, :k]`` in place (lower triangle); False if not positive."""
    for c in range(k):
        s = a[c, c]
        for q in range(c):
            s -= a[c, q] * a[c, q]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        a[c, c] = d
        for r in range(c + 1, k):
            s = a[r, c]
            for q in range(c):
                s -= a[r, q] * a[c, q]
            a[r, c] = s / d
    return True


@jit
def cholesky_solve(a, k, b):
    """Solve ``L L^T y = b`` with the factor of :func:`cholesky`; ``b[:k]`` becomes ``y``."""
    for r in range(k):
        s = b[r]
        for q in range(r):
            s -= a[r, q] * b[q]
        b[r] = s / a[r, r]
    for r in range(k - 1, -1, -1):
        s = b[r]
        for q in range(r + 1, k):
            s -= a[q, r] * b[q]
        b[r] = s / a[r, r]
