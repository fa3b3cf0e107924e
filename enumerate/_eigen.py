"""Eigenvalues and eigenvectors of a small real symmetric matrix, compiled, in a fixed order.

``np.linalg.eigh`` (in NumPy and inside numba alike) calls LAPACK through the BLAS build that
SciPy ships, and that build picks its kernels by CPU at run time (``OPENBLAS_CORETYPE``): the
same matrix then gives eigenvectors that differ in their last bits from one CPU type to
another, and the Newton finish carries those bits into every stored position. The matrices of
this model are small (2N <= about 60), so the classical algorithm written out plainly costs
less than LAPACK's call overhead and gives the same bits on every host: Householder reduction
to tridiagonal form and the implicit QL iteration with Wilkinson-type shifts (Wilkinson and
Reinsch, *Handbook for Automatic Computation II* (1971), procedures tred2 and tql2; EISPACK).
Every sum runs in one fixed order, with no fastmath and no BLAS, so the result depends only on
IEEE double arithmetic.

Accuracy is that of any backward-stable symmetric solver: each eigenvalue within a few
``eps * max|lambda|`` of the exact one, eigenvectors orthonormal to a few ``eps`` (tested
against ``np.linalg.eigh`` and against ``A v = lambda v``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_borrowing, jit_inline

EPS = float(np.finfo(np.float64).eps)
#: QL sweeps allowed per eigenvalue before it is taken as it stands (LAPACK allows 30; a
#: symmetric tridiagonal matrix converges cubically, in two or three).
MAX_SWEEPS = 60


@jit
def _hypot(a, b):
    """sqrt(a^2 + b^2) without overflow, by IEEE operations alone (libm's hypot may differ
    between builds in its last bit)."""
    x = abs(a)
    y = abs(b)
    big = max(x, y)
    if big == 0.0:
        return 0.0
    small = min(x, y) / big
    return big * math.sqrt(1.0 + small * small)


@jit_borrowing
def _tridiagonalize(v, d, e):
    """Householder reduction of the symmetric ``v`` (n, n) in place: on return ``v`` holds the
    orthogonal transformation, ``d`` the diagonal and ``e[1:]`` the subdiagonal (tred2)."""
    n = v.shape[0]
    for j in range(n):
        d[j] = v[n - 1, j]
    for i in range(n - 1, 0, -1):
        scale = 0.0
        h = 0.0
        for k in range(i):
            scale += abs(d[k])
        if scale == 0.0:
            e[i] = d[i - 1]
            for j in range(i):
                d[j] = v[i - 1, j]
                v[i, j] = 0.0
                v[j, i] = 0.0
        else:
            for k in range(i):
                d[k] /= scale
                h += d[k] * d[k]
            f = d[i - 1]
            g = math.sqrt(h)
            if f > 0.0:
                g = -g
            e[i] = scale * g
            h -= f * g
            d[i - 1] = f - g
            for j in range(i):
                e[j] = 0.0
            for j in range(i):
                f = d[j]
                v[j, i] = f
                g = e[j] + v[j, j] * f
                for k in range(j + 1, i):
                    g += v[k, j] * d[k]
                    e[k] += v[k, j] * f
                e[j] = g
            f = 0.0
            for j in range(i):
                e[j] /= h
                f += e[j] * d[j]
            hh = f / (h + h)
            for j in range(i):
                e[j] -= hh * d[j]
            for j in range(i):
                f = d[j]
                g = e[j]
                for k in range(j, i):
                    v[k, j] -= f * e[k] + g * d[k]
                d[j] = v[i - 1, j]
                v[i, j] = 0.0
        d[i] = h
    # accumulate the transformations
    for i in range(n - 1):
        v[n - 1, i] = v[i, i]
        v[i, i] = 1.0
        h = d[i + 1]
        if h != 0.0:
            for k in range(i + 1):
                d[k] = v[k, i + 1] / h
            for j in range(i + 1):
                g = 0.0
                for k in range(i + 1):
                    g += v[k, i + 1] * v[k, j]
                for k in range(i + 1):
                    v[k, j] -= g * d[k]
        for k in range(i + 1):
            v[k, i + 1] = 0.0
    for j in range(n):
        d[j] = v[n - 1, j]
        v[n - 1, j] = 0.0
    v[n - 1, n - 1] = 1.0
    e[0] = 0.0


@jit_borrowing
def _tridiagonal_ql(v, d, e):
    """Implicit QL iteration on the tridiagonal (``d``, ``e[1:]``), rotations accumulated into
    ``v``; eigenvalues into ``d``, sorted ascending with their columns of ``v`` (tql2)."""
    n = d.shape[0]
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    f = 0.0
    tst1 = 0.0
    for low in range(n):
        tst1 = max(tst1, abs(d[low]) + abs(e[low]))
        m = low
        while m < n - 1 and not abs(e[m]) <= EPS * tst1:  # e[n - 1] is 0; NaN runs to the end
            m += 1
        if m > low:
            for _ in range(MAX_SWEEPS):
                g = d[low]
                p = (d[low + 1] - g) / (2.0 * e[low])
                r = _hypot(p, 1.0)
                if p < 0.0:
                    r = -r
                d[low] = e[low] / (p + r)
                d[low + 1] = e[low] * (p + r)
                dl1 = d[low + 1]
                h = g - d[low]
                for i in range(low + 2, n):
                    d[i] -= h
                f += h
                p = d[m]
                c = 1.0
                c2 = 1.0
                c3 = 1.0
                el1 = e[low + 1]
                s = 0.0
                s2 = 0.0
                for i in range(m - 1, low - 1, -1):
                    c3 = c2
                    c2 = c
                    s2 = s
                    g = c * e[i]
                    h = c * p
                    r = _hypot(p, e[i])
                    e[i + 1] = s * r
                    s = e[i] / r
                    c = p / r
                    p = c * d[i] - s * g
                    d[i + 1] = h + s * (c * g + s * d[i])
                    for k in range(n):
                        h = v[k, i + 1]
                        v[k, i + 1] = s * v[k, i] + c * h
                        v[k, i] = c * v[k, i] - s * h
                p = -s * s2 * c3 * el1 * e[low] / dl1
                e[low] = s * p
                d[low] = c * p
                if not abs(e[low]) > EPS * tst1:
                    break
        d[low] += f
        e[low] = 0.0
    for i in range(n - 1):  # selection sort: ascending, stable for ties
        k = i
        p = d[i]
        for j in range(i + 1, n):
            if d[j] < p:
                k = j
                p = d[j]
        if k != i:
            d[k] = d[i]
            d[i] = p
            for j in range(n):
                p = v[j, i]
                v[j, i] = v[j, k]
                v[j, k] = p


@jit_inline
def symmetric_eigen(a):
    """Eigenvalues (ascending) and orthonormal eigenvectors (columns) of the symmetric ``a``.

    The contract of ``np.linalg.eigh(a)`` (only the lower triangle of ``a`` is read), with bits
    that depend on neither the CPU nor the BLAS build; ``a`` is left as it is. An empty matrix
    gives empty arrays.
    """
    n = a.shape[0]
    v = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            v[i, j] = a[i, j]
    d = np.empty(n)
    e = np.empty(n)
    if n == 0:
        return d, v
    _tridiagonalize(v, d, e)
    _tridiagonal_ql(v, d, e)
    return d, v


@jit_inline
def symmetric_eigenvalues(a):
    """Eigenvalues (ascending) of the symmetric ``a``: :func:`symmetric_eigen`'s first half."""
    return symmetric_eigen(a)[0]
