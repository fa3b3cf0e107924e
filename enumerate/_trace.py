"""Compiled edge tracing: the continuation of :func:`._vertices.trace_edge` in one numba kernel.

:func:`trace_edge_compiled` takes the same arguments and returns the same :class:`Trace` as
:func:`trace_edge`; the work is done by :func:`_trace_kernel`, which sees only arrays and
scalars (the geometry of :class:`._vertices._Geometry` flattened into index and offset arrays)
and preallocates its work arrays once per call. The final vertex is built by the same
:func:`._vertices._make_vertex`, so kinds, forces and the degenerate test are the NumPy ones.

Algorithm
---------
The decision rules are those of :func:`trace_edge`, step for step; only the linear algebra and
the location of the crossing differ.

* Start tangent: ``t = J_A^{-1} e_drop / |J_A^{-1} e_drop|`` from the ``2n`` square Jacobian of
  the start vertex: it keeps the other active gaps at zero to first order and opens ``drop``
  (``J_drop . t > 0`` by construction), the NumPy SVD null vector up to rounding.
* Predictor ``x + h t`` with ``h = min(step, cap)``, ``cap = max(STEP_FLOOR, g / sqrt 2)`` over
  the closing watched gaps ``g`` (as in NumPy: a gap moves by at most ``sqrt 2`` times the step).
  A pair closes when ``(r_i - r_j) . (t_i - t_j) < 0``: the sign needs no square root.
* Corrector: minimum-norm Gauss-Newton onto the ``2n - 1`` kept constraints, ``dx = J^T y`` with
  ``(J J^T) y = g``, the normal equations solved by a hand-written Cholesky (an LU with partial
  pivoting if Cholesky meets a non-positive pivot, so that only an exactly singular matrix stops
  it, as ``np.linalg.solve`` does); at most 8 iterations, steps clipped to length 0.5.
* Tangent along the edge: the square augmented system ``[J_keep; t_prev^T] t = e_last`` solved by
  LU with partial pivoting, then normalised. ``t . t_prev = 1 / |t|`` comes out positive, so
  the sign rule of NumPy (``t_new . t > 0``) holds by construction.
* Acceptance, step halving (failure below ``STEP_MIN``), growth by 1.5 up to ``STEP_MAX``: as in
  NumPy.
* Crossing (a watched gap negative after a step from ``x`` to ``x1``): each crossed gap's
  crossing is estimated by the secant on the chord, ``theta = g(x) / (g(x) - g(x1))``; from the
  earliest, ``x + theta (x1 - x)``, Newton solves the square ``2n`` system of the kept constraints
  and that one. The result is taken when it is plainly a vertex: Newton converged within one
  step of the chord point, every other gap is at least ``GAP_TOL`` and the LU pivots of ``J_A``
  are not suspect (below). Then no other constraint closed first (its gap would be negative),
  NumPy's bisection would have found this constraint, and :func:`_make_vertex` accepts the
  point. The arc length of the last partial step is the projection ``t . (x_vertex - x)`` of
  the vertex on the predictor line: it equals the predictor parameter NumPy bisects for up to
  ``O(h^3 kappa^2)`` (the Gauss-Newton correction is orthogonal to the tangent at the corrected
  point, and crossing steps are at most ``STEP_FLOOR`` long because of the cap). Anything else
  (Newton fails, another constraint is violated or within ``GAP_TOL``, a near-singular
  ``J_A``) falls back to NumPy's own procedure: bisection on the predictor step to
  ``BISECT_TOL``, then Newton on each constraint negative there, most negative first, taking
  the first solution with no gap below ``-GAP_TOL``. So a degenerate end is resolved exactly as
  NumPy resolves it (same added constraint, same reason), and the secant never decides a
  close call.
* The status and positions go back to Python, where :func:`_make_vertex` accepts the vertex or
  makes it degenerate (a further gap within ``GAP_TOL``, or a singular ``J_A``), with NumPy's
  reason strings.

Tolerances
----------
``GAP_TOL``, ``NEWTON_TOL``, ``RANK_TOL``, the step sizes, ``BISECT_TOL`` and ``MAX_STEPS`` are
imported from :mod:`._vertices` and used in the same tests, so that a vertex found by one tracer is
found by the other: the end vertex solves the same ``2n`` equations to ``NEWTON_TOL``, so the two
agree to the conditioning of ``J_A`` times ``NEWTON_TOL`` (about 1e-12 here).

The one tolerance of this module is :data:`RANK_SUSPECT`. NumPy's rank test is the singular
value ratio ``s_min / s_max < RANK_TOL`` of ``J_keep``, at the start and after every corrector
step. An SVD costs far more than the LU the kernel needs anyway, so the kernel reads the ratio of
the smallest to the largest LU pivot first, and only when that is below ``RANK_SUSPECT`` computes
the SVD and applies NumPy's test (and then uses the SVD null vector, exactly as NumPy). The
augmented matrix is at least as badly conditioned as ``J_keep`` (its smallest singular value is
at most that of ``J_keep``, its largest at least), and ``J_A`` at least as badly as ``J_keep``
(interlacing), so rank loss of ``J_keep`` shows in the matrix factored. Partial-pivoting LU can
under-report ill-conditioning, by up to about ``2^(2n)`` on contrived triangular matrices; on
these Jacobians (unit rows, at most four entries each) the pivot ratio is 1 to 17 times the
singular value ratio (measured over ``J_A`` and the augmented matrices of 150 vertices each of
N = 4, N = 7 and a degenerate equal-disk cell whose ratios reach 1e-8). So 1e-4 runs the SVD
for every matrix with a singular value ratio below about 6e-6, nearly three decades above
``RANK_TOL`` = 1e-8, while a well-conditioned step never pays for an SVD.

Differences from NumPy that remain come from rounding. Tangents and corrected points agree to
about 1e-15, so a decision on a quantity that is exactly zero in exact arithmetic can go either
way in either tracer: the sign of the slope of a gap between two disks that do not move on this
edge, which decides whether that gap caps the step. A flip changes the step sequence, hence
``steps`` and ``length`` (a sum of predictor steps, within a few per cent of the arc length: up
to 1e-2 relative between the tracers at N = 7, where one edge in ten is affected), never the end
vertex. (With "closing" read as ``slope < -1e-12`` in both tracers every step sequence agrees and
``length`` to 1e-8; that rule would be a change to :mod:`._vertices`.) Where a Jacobian along the
edge has a singular value ratio within a small factor of ``RANK_TOL`` (equal disks filling the
width exactly), the rank decision itself rests on rounding and the two tracers can end the edge
differently; such vertices are within rounding of singular ones.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ._jit import jit
from ._vertices import (BISECT_TOL, GAP_TOL, MAX_STEPS, NEWTON_TOL, RANK_TOL, STEP_FLOOR,
                        STEP_MAX, STEP_MIN, STEP_START, Trace, _geometry, _make_vertex)

__all__ = ["trace_edge_compiled", "RANK_SUSPECT"]

#: Pivot ratio of an LU below which the exact SVD rank test of NumPy is run (see the docstring).
RANK_SUSPECT = 1e-4

#: Kernel status codes.
VERTEX, NO_SINGLE, SINGULAR_START, LOST_RANK, UNDERFLOW, BISECT_FAILED, TOO_MANY = range(7)
#: Kernel flags: which slow paths a trace took.
USED_SVD, USED_BISECTION = 1, 2
_FAILED = {SINGULAR_START: "singular at the start",
           LOST_RANK: "Jacobian lost rank along the edge",
           UNDERFLOW: "continuation step underflow",
           BISECT_FAILED: "corrector failed in bisection",
           TOO_MANY: "too many steps"}


# --- small dense linear algebra ------------------------------------------------------------

@jit
def _lu(a, k, piv):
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
def _lu_solve(a, k, piv, b):
    """Solve with the factors of :func:`_lu`; ``b[:k]`` is overwritten by the solution."""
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
def _cholesky(a, k):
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
def _cholesky_solve(a, k, b):
    """Solve ``L L^T y = b`` with the factor of :func:`_cholesky`; ``b[:k]`` becomes ``y``."""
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


# --- the constraints ----------------------------------------------------------------------

@jit
def _all_gaps(x, pi, pj, contact, offset, wall_coord, wall_sign, out):
    """Every gap at flat positions ``x`` into ``out``, in constraint order (as ``evaluate``)."""
    n_pairs = pi.shape[0]
    for k in range(n_pairs):
        a = 2 * pi[k]
        b = 2 * pj[k]
        dx = x[a] - x[b]
        dy = x[a + 1] - x[b + 1]
        out[k] = math.sqrt(dx * dx + dy * dy) - contact[k]
    for w in range(offset.shape[0]):
        out[n_pairs + w] = wall_sign[w] * x[wall_coord[w]] + offset[w]


@jit
def _rows(x, rows, n_rows, pi, pj, contact, offset, wall_coord, wall_sign, jac, res):
    """Gradients ``jac[:n_rows]`` and gaps ``res[:n_rows]`` of ``rows[:n_rows]``; max |gap|.

    The maximum is NaN when a gap is.
    """
    n_pairs = pi.shape[0]
    dim = x.shape[0]
    worst = 0.0
    for a in range(n_rows):
        k = rows[a]
        for c in range(dim):
            jac[a, c] = 0.0
        if k < n_pairs:
            i2 = 2 * pi[k]
            j2 = 2 * pj[k]
            dx = x[i2] - x[j2]
            dy = x[i2 + 1] - x[j2 + 1]
            dist = math.sqrt(dx * dx + dy * dy)
            if dist > 0.0:
                ux = dx / dist
                uy = dy / dist
            else:                        # coincident centres: no direction, a singular row
                ux = 0.0
                uy = 0.0
            jac[a, i2] = ux
            jac[a, i2 + 1] = uy
            jac[a, j2] = -ux
            jac[a, j2 + 1] = -uy
            g = dist - contact[k]
        else:
            w = k - n_pairs
            jac[a, wall_coord[w]] = wall_sign[w]
            g = wall_sign[w] * x[wall_coord[w]] + offset[w]
        res[a] = g
        if abs(g) > worst or g != g:
            worst = abs(g)
    return worst


@jit
def _correct(x, rows, n_rows, square, max_iter, newton_tol, pi, pj, contact, offset,
             wall_coord, wall_sign, jac, res, work, piv, dx):
    """Newton (square) or minimum-norm Gauss-Newton onto ``g[rows] = 0``, in place on ``x``.

    The iteration of ``_vertices._newton``. True when converged; then ``jac[:n_rows]`` and
    ``res[:n_rows]`` hold the gradients and gaps at ``x``.
    """
    dim = x.shape[0]
    for _ in range(max_iter):
        worst = _rows(x, rows, n_rows, pi, pj, contact, offset, wall_coord, wall_sign, jac, res)
        if worst < newton_tol:
            return True
        if square:
            for a in range(dim):
                for c in range(dim):
                    work[a, c] = jac[a, c]
                dx[a] = res[a]
            if _lu(work, dim, piv) == 0.0:
                return False
            _lu_solve(work, dim, piv, dx)
        else:
            for a in range(n_rows):
                for b in range(a + 1):
                    s = 0.0
                    for c in range(dim):
                        s += jac[a, c] * jac[b, c]
                    work[a, b] = s
                dx[a] = res[a]
            if not _cholesky(work, n_rows):
                for a in range(n_rows):
                    for b in range(n_rows):
                        s = 0.0
                        for c in range(dim):
                            s += jac[a, c] * jac[b, c]
                        work[a, b] = s
                    dx[a] = res[a]
                if _lu(work, n_rows, piv) == 0.0:
                    return False
                _lu_solve(work, n_rows, piv, dx)
            else:
                _cholesky_solve(work, n_rows, dx)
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
def _svd_null(jac, n_rows, dim, rank_tol, out):
    """NumPy's test: the last right singular vector of ``jac[:n_rows, :dim]`` into ``out``.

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
def _tangent(jac, n_keep, t_prev, work, piv, out, rank_tol, rank_suspect):
    """Unit null vector of ``jac[:n_keep]`` with ``out . t_prev > 0`` into ``out``.

    Returns 1 (solved by LU), 2 (the LU pivots were suspect: NumPy's SVD test passed and its
    null vector is used) or 0 (the rank is lost).
    """
    dim = n_keep + 1
    for a in range(n_keep):
        for c in range(dim):
            work[a, c] = jac[a, c]
    for c in range(dim):
        work[n_keep, c] = t_prev[c]
    used = 1
    if _lu(work, dim, piv) >= rank_suspect:
        for c in range(dim):
            out[c] = 0.0
        out[n_keep] = 1.0
        _lu_solve(work, dim, piv, out)
    else:
        used = 2
        if not _svd_null(jac, n_keep, dim, rank_tol, out):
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


@jit
def _watched_negative(gaps, watched):
    """Whether any watched gap is negative (or not a number, as ``(g >= 0).all()`` reads it)."""
    for k in range(gaps.shape[0]):
        if watched[k] and not gaps[k] >= 0.0:
            return True
    return False


@jit
def _any_negative(gaps, watched):
    """Whether any watched gap is negative (NaN is not, as ``(g < 0).any()`` reads it)."""
    for k in range(gaps.shape[0]):
        if watched[k] and gaps[k] < 0.0:
            return True
    return False


@jit
def _with_added(keep, n_keep, added, rows):
    """``sorted(keep + [added])`` into ``rows`` (insertion sort; n_keep + 1 entries)."""
    for a in range(n_keep):
        rows[a] = keep[a]
    rows[n_keep] = added
    for a in range(1, n_keep + 1):
        v = rows[a]
        b = a - 1
        while b >= 0 and rows[b] > v:
            rows[b + 1] = rows[b]
            b -= 1
        rows[b + 1] = v


# --- the kernel ---------------------------------------------------------------------------

@jit
def _trace_kernel(pi, pj, contact, offset, wall_coord, wall_sign, size, x0, active, drop,
                  gap_tol, newton_tol, rank_tol, rank_suspect, step_start, step_max, step_min,
                  step_floor, bisect_tol, max_steps, secant):
    """Trace the edge of the vertex ``(x0, active)`` on which constraint ``drop`` opens.

    Parameters
    ----------
    pi, pj : int64 arrays (n_pairs,)
        Disks of each pair constraint (``i < j``).
    contact : float64 array (n_pairs,)
        Contact distance ``(d_i + d_j) / 2`` of each pair.
    offset, wall_sign : float64 arrays (4n,); wall_coord : int64 array (4n,)
        Wall constraint ``w`` is ``wall_sign[w] * x[wall_coord[w]] + offset[w]``.
    size : int
        Number of constraints, ``n_pairs + 4n``.
    x0 : float64 array (2n,)
        Flat start positions.
    active : int64 array (2n,)
        Active constraints of the start vertex; ``drop`` must be one of them.
    gap_tol, ..., max_steps
        The tolerances and step sizes of :mod:`._vertices`, and :data:`RANK_SUSPECT`.
    secant : bool
        Locate a crossing by the secant and Newton (else always by NumPy's bisection).

    Returns
    -------
    status : int
        :data:`VERTEX` (a converged point with every gap above ``-gap_tol``, for Python's
        :func:`_make_vertex`), :data:`NO_SINGLE` or one of the failure codes.
    x : float64 array (2n,)
        Where the trace ended.
    rows : int64 array (2n,)
        Sorted active constraints of the end point (status VERTEX).
    added : int
        The constraint that closed (status VERTEX), else -1.
    length : float
        Arc length along the predictor steps.
    steps : int
    candidates : int64 array
        The constraints negative at the bisected crossing, most negative first (NO_SINGLE).
    flags : int
        :data:`USED_SVD` if NumPy's SVD rank test was run, plus :data:`USED_BISECTION` if a
        crossing fell back to bisection.
    """
    dim = x0.shape[0]
    n_keep = dim - 1
    # work arrays, once per call
    keep = np.empty(n_keep, dtype=np.int64)
    rows = np.empty(dim, dtype=np.int64)
    watched = np.ones(size, dtype=np.bool_)
    jac = np.empty((dim, dim))
    work = np.empty((dim, dim))
    piv = np.empty(dim, dtype=np.int64)
    res = np.empty(dim)
    dx = np.empty(dim)
    x = x0.copy()
    xs = np.empty(dim)
    xv = np.empty(dim)
    xh = np.empty(dim)
    t = np.empty(dim)
    t_new = np.empty(dim)
    gaps = np.empty(size)
    gs = np.empty(size)
    gv = np.empty(size)
    gh = np.empty(size)
    no_candidates = np.empty(0, dtype=np.int64)
    flags = 0

    a = 0
    drop_at = -1
    for b in range(dim):
        if active[b] == drop:
            drop_at = b
        else:
            keep[a] = active[b]
            watched[active[b]] = False
            a += 1

    # start tangent: J_A^{-1} e_drop, or NumPy's SVD when J_A looks singular
    _rows(x, active, dim, pi, pj, contact, offset, wall_coord, wall_sign, jac, res)
    for b in range(dim):
        for c in range(dim):
            work[b, c] = jac[b, c]
    if _lu(work, dim, piv) >= rank_suspect:
        for c in range(dim):
            t[c] = 0.0
        t[drop_at] = 1.0
        _lu_solve(work, dim, piv, t)
        sign = 1.0
    else:
        flags |= USED_SVD
        _rows(x, keep, n_keep, pi, pj, contact, offset, wall_coord, wall_sign, jac, res)
        if not _svd_null(jac, n_keep, dim, rank_tol, t):
            return SINGULAR_START, x, rows, -1, 0.0, 0, no_candidates, flags
        rows[0] = drop                           # the dropped row, for NumPy's sign rule
        _rows(x, rows, 1, pi, pj, contact, offset, wall_coord, wall_sign, work, res)
        slope = 0.0
        for c in range(dim):
            slope += work[0, c] * t[c]
        sign = 1.0 if slope > 0.0 else -1.0
    norm = 0.0
    for c in range(dim):
        norm += t[c] * t[c]
    norm = sign * math.sqrt(norm)
    for c in range(dim):
        t[c] /= norm

    _all_gaps(x, pi, pj, contact, offset, wall_coord, wall_sign, gaps)
    n_pairs = pi.shape[0]
    step = step_start
    length = 0.0
    for n_steps in range(1, max_steps + 1):
        # cap: the smallest closing watched gap over sqrt 2 (the slope's sign needs no sqrt)
        closing = False
        g_min = np.inf
        for k in range(size):
            if not watched[k]:
                continue
            if k < n_pairs:
                i2 = 2 * pi[k]
                j2 = 2 * pj[k]
                slope = ((x[i2] - x[j2]) * (t[i2] - t[j2])
                         + (x[i2 + 1] - x[j2 + 1]) * (t[i2 + 1] - t[j2 + 1]))
            else:
                slope = wall_sign[k - n_pairs] * t[wall_coord[k - n_pairs]]
            if slope < 0.0:
                closing = True
                if gaps[k] < g_min:
                    g_min = gaps[k]
        h = step
        if closing:
            h = min(step, max(step_floor, g_min / math.sqrt(2.0)))
        for c in range(dim):
            xs[c] = x[c] + h * t[c]
        ok = _correct(xs, keep, n_keep, False, 8, newton_tol, pi, pj, contact, offset,
                      wall_coord, wall_sign, jac, res, work, piv, dx)
        dot = 0.0
        if ok:
            used = _tangent(jac, n_keep, t, work, piv, t_new, rank_tol, rank_suspect)
            if used == 2:
                flags |= USED_SVD
            if used == 0:
                return LOST_RANK, xs.copy(), rows, -1, length, n_steps, no_candidates, flags
            dist = 0.0
            for c in range(dim):
                dot += t_new[c] * t[c]
                e = xs[c] - x[c] - h * t[c]
                dist += e * e
            ok = dot >= 0.95 and math.sqrt(dist) <= 0.5 * h
        if not ok:
            step = 0.5 * h
            if step < step_min:
                return UNDERFLOW, x.copy(), rows, -1, length, n_steps, no_candidates, flags
            continue
        _all_gaps(xs, pi, pj, contact, offset, wall_coord, wall_sign, gs)
        if not _watched_negative(gs, watched):
            x, xs = xs, x
            gaps, gs = gs, gaps
            t, t_new = t_new, t
            length += h
            step = min(step_max, 1.5 * h)
            continue

        # a watched constraint crossed. Fast path: the earliest secant crossing on the chord
        theta = np.inf
        added = -1
        for k in range(size):
            if watched[k] and not gs[k] >= 0.0:
                g0 = max(gaps[k], 0.0)
                th = g0 / (g0 - gs[k]) if g0 - gs[k] > 0.0 else 0.0
                if th < theta or added < 0:
                    theta = th
                    added = k
        if secant and added >= 0 and math.isfinite(theta):
            for c in range(dim):
                xv[c] = x[c] + theta * (xs[c] - x[c])
            _with_added(keep, n_keep, added, rows)
            for c in range(dim):
                xh[c] = xv[c]                      # the chord point, for the distance test
            if _correct(xv, rows, dim, True, 30, newton_tol, pi, pj, contact, offset,
                        wall_coord, wall_sign, jac, res, work, piv, dx):
                # accepted only if plainly a vertex: every other gap above gap_tol and J_A
                # well conditioned; a degenerate end takes NumPy's path below, so that it ends
                # as NumPy's does (the same added constraint and reason)
                _all_gaps(xv, pi, pj, contact, offset, wall_coord, wall_sign, gv)
                clean = True
                for k in range(size):
                    if watched[k] and k != added and not gv[k] >= gap_tol:
                        clean = False
                moved = 0.0
                along = 0.0
                for c in range(dim):
                    moved += (xv[c] - xh[c]) ** 2
                    along += t[c] * (xv[c] - x[c])
                if clean and math.sqrt(moved) <= h:
                    for b in range(dim):
                        for c in range(dim):
                            work[b, c] = jac[b, c]
                    if _lu(work, dim, piv) >= rank_suspect:
                        return (VERTEX, xv.copy(), rows, added, length + along, n_steps,
                                no_candidates, flags)

        # fallback: NumPy's bisection on the predictor step, then Newton on each candidate
        flags |= USED_BISECTION
        low = 0.0
        high = h
        for c in range(dim):
            xh[c] = xs[c]
        for k in range(size):
            gh[k] = gs[k]
        while high - low > bisect_tol:
            mid = 0.5 * (low + high)
            for c in range(dim):
                xv[c] = x[c] + mid * t[c]
            if not _correct(xv, keep, n_keep, False, 8, newton_tol, pi, pj, contact, offset,
                            wall_coord, wall_sign, jac, res, work, piv, dx):
                return BISECT_FAILED, x.copy(), rows, -1, length, n_steps, no_candidates, flags
            _all_gaps(xv, pi, pj, contact, offset, wall_coord, wall_sign, gv)
            if _any_negative(gv, watched):
                high = mid
                xh, xv = xv, xh
                gh, gv = gv, gh
            else:
                low = mid
        length += high
        n_cand = 0
        for k in range(size):
            if watched[k] and gh[k] < 0.0:
                n_cand += 1
        candidates = np.empty(n_cand, dtype=np.int64)
        cand_gaps = np.empty(n_cand)
        b = 0
        for k in range(size):
            if watched[k] and gh[k] < 0.0:
                candidates[b] = k
                cand_gaps[b] = gh[k]
                b += 1
        candidates = candidates[np.argsort(cand_gaps)]
        for b in range(n_cand):
            added = candidates[b]
            _with_added(keep, n_keep, added, rows)
            for c in range(dim):
                xv[c] = xh[c]
            if not _correct(xv, rows, dim, True, 30, newton_tol, pi, pj, contact, offset,
                            wall_coord, wall_sign, jac, res, work, piv, dx):
                continue
            _all_gaps(xv, pi, pj, contact, offset, wall_coord, wall_sign, gv)
            g_low = np.inf
            for k in range(size):
                g_low = min(g_low, gv[k])
            if g_low < -gap_tol:
                continue
            return VERTEX, xv.copy(), rows, added, length, n_steps, no_candidates, flags
        return NO_SINGLE, xh.copy(), rows, -1, length, n_steps, candidates, flags
    return TOO_MANY, x.copy(), rows, -1, length, max_steps, no_candidates, flags


# --- the Python side ----------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def _arrays(scene, ceiling):
    """The geometry of ``(scene, ceiling)`` and its kernel arrays (contiguous, fixed dtypes)."""
    geom = _geometry(scene, ceiling)
    arrays = (np.ascontiguousarray(geom.i, dtype=np.int64),
              np.ascontiguousarray(geom.j, dtype=np.int64),
              np.ascontiguousarray(geom.contact, dtype=np.float64),
              np.ascontiguousarray(geom.offset, dtype=np.float64),
              np.ascontiguousarray(geom.wall_coord, dtype=np.int64),
              np.ascontiguousarray(geom.wall_sign, dtype=np.float64),
              int(geom.size))
    return geom, arrays


def trace_edge_compiled(scene, vertex, drop: int, ceiling: float | None = None) -> Trace:
    """:func:`._vertices.trace_edge` compiled: the same arguments, rules and :class:`Trace`.

    Parameters
    ----------
    scene : Scene
    vertex : Vertex
    drop : int
        One of ``vertex.active``.
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.

    Returns
    -------
    Trace
        ``status`` "vertex", "degenerate" or "failed" with the reason strings of
        :func:`trace_edge`; the vertex is built by :func:`._vertices._make_vertex`.
    """
    return _trace(scene, vertex, drop, ceiling)[0]


def _trace(scene, vertex, drop, ceiling=None, rank_suspect=RANK_SUSPECT, secant=True):
    """:func:`trace_edge_compiled` and the kernel's flags; the switches force the slow paths."""
    geom, arrays = _arrays(scene, ceiling)
    active = tuple(vertex.active)
    keep = [k for k in active if k != drop]
    if len(keep) != len(active) - 1:
        raise ValueError(f"constraint {drop} is not active at this vertex")
    x0 = np.array(vertex.positions, dtype=np.float64).ravel()
    status, x, rows, added, length, steps, candidates, flags = _trace_kernel(
        *arrays, x0, np.array(active, dtype=np.int64), int(drop), GAP_TOL, NEWTON_TOL, RANK_TOL,
        float(rank_suspect), STEP_START, STEP_MAX, STEP_MIN, STEP_FLOOR, BISECT_TOL, MAX_STEPS,
        bool(secant))
    positions = x.reshape(-1, 2)
    length, steps, flags = float(length), int(steps), int(flags)
    if status == VERTEX:
        rows = rows.tolist()
        gaps, jac = geom.evaluate(x)
        found = _make_vertex(geom, x, rows, gaps, jac)
        if found is not None:
            return Trace("vertex", found, int(added), positions, length, steps, ""), flags
        near = [int(k) for k in np.flatnonzero(gaps < GAP_TOL) if k not in rows]
        reason = f"also within {GAP_TOL:g}: {near}" if near else "singular Jacobian at the vertex"
        return Trace("degenerate", None, int(added), positions, length, steps, reason), flags
    if status == NO_SINGLE:
        return Trace("degenerate", None, None, positions, length, steps,
                     f"no single closing constraint among {candidates.tolist()}"), flags
    return Trace("failed", None, None, positions, length, steps, _FAILED[int(status)]), flags
