"""Moving on the constraint manifold: the Newton projection onto ``g[rows] = 0`` and the unit
tangent of an edge, compiled for the tracer.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ._constraints import gap_rows
from ._linalg import cholesky, cholesky_solve, lu, lu_solve

__all__ = ["correct", "tangent", "svd_null"]


@jit
def correct(x, rows, n_rows, square, max_iter, newton_tol, cons, jac, res, work, piv, dx):
    """Newton (square) or minimum-norm Gauss-Newton onto ``g[rows] = 0``, in place on ``x``.

    The square iteration is the NumPy ``_vertex.newton``'s, on this module's LU; the other is
    minimum-norm Gauss-Newton on its Cholesky. True when converged; then ``jac[:n_rows]`` and
    ``res[:n_rows]`` hold the gradients and gaps at ``x``.
    """
    dim = x.shape[0]
    for _ in range(max_iter):
        worst = gap_rows(x, rows, n_rows, cons, jac, res)
        if worst < newton_tol:
            return True
        if square:
            for a in range(dim):
                for c in range(dim):
                    work[a, c] = jac[a, c]
                dx[a] = res[a]
            if lu(work, dim, piv) == 0.0:
                return False
            lu_solve(work, dim, piv, dx)
        else:
            for a in range(n_rows):
                for b in range(a + 1):
                    s = 0.0
                    for c in range(dim):
                        s += jac[a, c] * jac[b, c]
                    work[a, b] = s
                dx[a] = res[a]
            if not cholesky(work, n_rows):
                for a in range(n_rows):
                    for b in range(n_rows):
                        s = 0.0
                        for c in range(dim):
                            s += jac[a, c] * jac[b, c]
                        work[a, b] = s
                    dx[a] = res[a]
                if lu(work, n_rows, piv) == 0.0:
                    return False
                lu_solve(work, n_rows, piv, dx)
            else:
                cholesky_solve(work, n_rows, dx)
            # dx[:n_rows] holds y; dx = J^T y, written from the top (row dim-1 of work is free)
            for c in range(dim):
                s = 0.0
                for a in range(n_rows):
                    s += jac[a, c] * dx[a]
                work[dim - 1, c] = s
            for c in range(dim):
                dx[c] = work[dim - 1, c]
        norm = 0.0
        for c in range(dim):
            norm += dx[c] * dx[c]
        norm = math.sqrt(norm)
        if not math.isfinite(norm):
            return False
        if norm < 0.5:
            for c in range(dim):
                x[c] -= dx[c]
        else:
            scale = 0.5 / norm
            for c in range(dim):
                x[c] -= dx[c] * scale
    return False


@jit
def svd_null(jac, n_rows, dim, rank_tol, out):
    """The exact rank test: the last right singular vector of ``jac[:n_rows, :dim]`` into ``out``.

    False when ``s_min < rank_tol s_max`` (lost rank) or the matrix is not finite.
    """
    sub = np.empty((n_rows, dim))
    for a in range(n_rows):
        for c in range(dim):
            v = jac[a, c]
            if not math.isfinite(v):
                return False
            sub[a, c] = v
    _, sv, vt = np.linalg.svd(sub)
    if sv[n_rows - 1] < rank_tol * sv[0]:
        return False
    for c in range(dim):
        out[c] = vt[dim - 1, c]
    return True


@jit
def tangent(jac, n_keep, t_prev, work, piv, out, rank_tol, rank_suspect):
    """Unit null vector of ``jac[:n_keep]`` with ``out . t_prev > 0`` into ``out``.

    Returns 1 (solved by LU), 2 (the LU pivots were suspect: the SVD rank test passed and its
    null vector is used) or 0 (the rank is lost).
    """
    dim = n_keep + 1
    for a in range(n_keep):
        for c in range(dim):
            work[a, c] = jac[a, c]
    for c in range(dim):
        work[n_keep, c] = t_prev[c]
    used = 1
    if lu(work, dim, piv) >= rank_suspect:
        for c in range(dim):
            out[c] = 0.0
        out[n_keep] = 1.0
        lu_solve(work, dim, piv, out)
    else:
        used = 2
        if not svd_null(jac, n_keep, dim, rank_tol, out):
            return 0
    norm = 0.0
    dot = 0.0
    for c in range(dim):
        norm += out[c] * out[c]
        dot += out[c] * t_prev[c]
    norm = math.sqrt(norm)
    if dot < 0.0:
        norm = -norm
    if not (math.isfinite(norm) and norm != 0.0):
        return 0
    for c in range(dim):
        out[c] /= norm
    return used
