"""The edge tracer: predictor-corrector continuation along an edge to the next vertex, compiled.

:func:`trace_edge` follows the edge of a vertex on which one active constraint opens until
another closes. The work is done by :func:`_trace_kernel`, which sees only arrays and scalars
(the :class:`~._constraints.ConstraintArrays` of the scene) and preallocates its work arrays
once per call; the end point goes back to Python, where :func:`._vertex.make_vertex` accepts the
vertex or finds it degenerate. The rules, step for step, and the reasons for the tolerances are
in docs/model.md, *The edge tracer*; ``tests/naive/hard.py`` holds a plain NumPy tracer of the same
rules, the oracle the tests compare the end vertices with.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from .._arrays import sort_prefix
from .._jit import jit
from ._constraints import GAP_TOL, NEWTON_TOL, RANK_TOL, all_gaps, closing_rate, gap_rows, geometry
from ._linalg import lu, lu_solve
from ._projection import correct, svd_null, tangent
from ._vertex import Vertex, degenerate_reason, make_vertex

__all__ = ["Trace", "trace_edge", "TraceSettings", "SETTINGS", "RANK_SUSPECT"]

#: Continuation: first, largest, smallest step; step floor under the closing-gap cap.
STEP_START, STEP_MAX, STEP_MIN, STEP_FLOOR = 0.02, 0.1, 1e-7, 1e-3
#: Bisection on the crossing stops when the bracket on the predictor step is below this.
BISECT_TOL = 1e-12
MAX_STEPS = 20000
#: Pivot ratio of an LU below which the exact SVD rank test is run (docs/model.md).
RANK_SUSPECT = 1e-4

#: The tracer's tolerances and step sizes, and whether a crossing is located by the secant.
TraceSettings = namedtuple("TraceSettings", ["gap_tol", "newton_tol", "rank_tol", "rank_suspect",
                                             "step_start", "step_max", "step_min", "step_floor",
                                             "bisect_tol", "max_steps", "secant"])
SETTINGS = TraceSettings(GAP_TOL, NEWTON_TOL, RANK_TOL, RANK_SUSPECT, STEP_START, STEP_MAX,
                         STEP_MIN, STEP_FLOOR, BISECT_TOL, MAX_STEPS, True)

#: Kernel status codes.
VERTEX, NO_SINGLE, SINGULAR_START, LOST_RANK, UNDERFLOW, BISECT_FAILED, TOO_MANY = range(7)
#: Kernel flags: which slow paths a trace took.
USED_SVD, USED_BISECTION = 1, 2
#: Why a trace failed, by status code.
FAILED = {SINGULAR_START: "singular at the start",
          LOST_RANK: "Jacobian lost rank along the edge",
          UNDERFLOW: "continuation step underflow",
          BISECT_FAILED: "corrector failed in bisection",
          TOO_MANY: "too many steps"}


@dataclass(frozen=True, eq=False)
class Trace:
    """End of one traced edge: ``status`` is ``"vertex"``, ``"degenerate"`` or ``"failed"``.

    ``vertex`` is the vertex reached (status ``"vertex"``); ``added`` the constraint that closed;
    ``positions`` where the trace ended; ``length`` the arc length in configuration space;
    ``reason`` says why a trace failed or what made a vertex degenerate.
    """

    status: str
    vertex: Vertex | None
    added: int | None
    positions: np.ndarray
    length: float
    steps: int
    reason: str = ""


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
    sort_prefix(rows, n_keep + 1)


@jit
def _trace_kernel(cons, size, x0, active, drop, settings):
    """Trace the edge of the vertex ``(x0, active)`` on which constraint ``drop`` opens.

    Parameters
    ----------
    cons : ConstraintArrays
        The constraints (:mod:`._constraints`).
    size : int
        Number of constraints, ``n_pairs + 4n``.
    x0 : float64 array (2n,)
        Flat start positions.
    active : int64 array (2n,)
        Active constraints of the start vertex; ``drop`` must be one of them.
    settings : TraceSettings
        The tolerances and step sizes, and whether a crossing is located by the secant and
        Newton (else always by bisection).

    Returns
    -------
    status : int
        :data:`VERTEX` (a converged point with every gap above ``-gap_tol``, for Python's
        :func:`._vertex.make_vertex`), :data:`NO_SINGLE` or one of the failure codes.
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
        :data:`USED_SVD` if the SVD rank test was run, plus :data:`USED_BISECTION` if a
        crossing fell back to bisection.
    """
    gap_tol, newton_tol, rank_tol, rank_suspect = (settings.gap_tol, settings.newton_tol,
                                                   settings.rank_tol, settings.rank_suspect)
    step_min, step_floor = settings.step_min, settings.step_floor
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

    # start tangent: J_A^{-1} e_drop, or the SVD null vector when J_A looks singular
    gap_rows(x, active, dim, cons, jac, res)
    for b in range(dim):
        for c in range(dim):
            work[b, c] = jac[b, c]
    if lu(work, dim, piv) >= rank_suspect:
        for c in range(dim):
            t[c] = 0.0
        t[drop_at] = 1.0
        lu_solve(work, dim, piv, t)
        sign = 1.0
    else:
        flags |= USED_SVD
        gap_rows(x, keep, n_keep, cons, jac, res)
        if not svd_null(jac, n_keep, dim, rank_tol, t):
            return SINGULAR_START, x, rows, -1, 0.0, 0, no_candidates, flags
        rows[0] = drop                           # the dropped row, for the sign rule
        gap_rows(x, rows, 1, cons, work, res)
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

    all_gaps(x, cons, gaps)
    step = settings.step_start
    length = 0.0
    for n_steps in range(1, settings.max_steps + 1):
        # cap: the smallest closing watched gap over sqrt 2 (the slope's sign needs no sqrt)
        closing = False
        g_min = np.inf
        for k in range(size):
            if not watched[k]:
                continue
            if closing_rate(x, t, k, cons) < 0.0:
                closing = True
                if gaps[k] < g_min:
                    g_min = gaps[k]
        h = step
        if closing:
            h = min(step, max(step_floor, g_min / math.sqrt(2.0)))
        for c in range(dim):
            xs[c] = x[c] + h * t[c]
        ok = correct(xs, keep, n_keep, False, 8, newton_tol, cons, jac, res, work, piv, dx)
        dot = 0.0
        if ok:
            used = tangent(jac, n_keep, t, work, piv, t_new, rank_tol, rank_suspect)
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
        all_gaps(xs, cons, gs)
        if not _watched_negative(gs, watched):
            x, xs = xs, x
            gaps, gs = gs, gaps
            t, t_new = t_new, t
            length += h
            step = min(settings.step_max, 1.5 * h)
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
        if settings.secant and added >= 0 and math.isfinite(theta):
            for c in range(dim):
                xv[c] = x[c] + theta * (xs[c] - x[c])
            _with_added(keep, n_keep, added, rows)
            for c in range(dim):
                xh[c] = xv[c]                      # the chord point, for the distance test
            if correct(xv, rows, dim, True, 30, newton_tol, cons, jac, res, work, piv, dx):
                # accepted only if plainly a vertex: every other gap above gap_tol and J_A
                # well conditioned; a degenerate end takes the plain path below, so that it ends
                # as the plain rules end it (the same added constraint and reason)
                all_gaps(xv, cons, gv)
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
                    if lu(work, dim, piv) >= rank_suspect:
                        return (VERTEX, xv.copy(), rows, added, length + along, n_steps,
                                no_candidates, flags)

        # the plain path: bisection on the predictor step, then Newton on each candidate
        flags |= USED_BISECTION
        low = 0.0
        high = h
        for c in range(dim):
            xh[c] = xs[c]
        for k in range(size):
            gh[k] = gs[k]
        while high - low > settings.bisect_tol:
            mid = 0.5 * (low + high)
            for c in range(dim):
                xv[c] = x[c] + mid * t[c]
            if not correct(xv, keep, n_keep, False, 8, newton_tol, cons, jac, res, work, piv, dx):
                return BISECT_FAILED, x.copy(), rows, -1, length, n_steps, no_candidates, flags
            all_gaps(xv, cons, gv)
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
            if not correct(xv, rows, dim, True, 30, newton_tol, cons, jac, res, work, piv, dx):
                continue
            all_gaps(xv, cons, gv)
            g_low = np.inf
            for k in range(size):
                g_low = min(g_low, gv[k])
            if g_low < -gap_tol:
                continue
            return VERTEX, xv.copy(), rows, added, length, n_steps, no_candidates, flags
        return NO_SINGLE, xh.copy(), rows, -1, length, n_steps, candidates, flags
    return TOO_MANY, x.copy(), rows, -1, length, settings.max_steps, no_candidates, flags


def trace_edge(scene, vertex, drop: int, ceiling: float | None = None) -> Trace:
    """Follow the edge of ``vertex`` on which constraint ``drop`` opens, to the next vertex.

    Predictor steps along the tangent (sign: ``drop`` opens), a minimum-norm Newton corrector
    back onto the other ``2n - 1`` active constraints, a step halved on corrector failure and
    grown 1.5x on success up to ``STEP_MAX``, and capped while a watched gap is closing so that
    no contact is stepped over. When a watched (inactive) constraint, the dropped one included,
    turns negative, the crossing is located and the new vertex solved by Newton on its ``2n``
    equations (docs/model.md, *The edge tracer*).

    Parameters
    ----------
    scene : Scene
    vertex : Vertex
    drop : int
        One of ``vertex.active``.
    ceiling : float or None
        ``None`` gives :func:`~._constraints.default_ceiling`.

    Returns
    -------
    Trace
        ``status`` "vertex", "degenerate" (a further constraint within ``GAP_TOL`` or a singular
        Jacobian at the end, with the reason) or "failed" (with the reason).
    """
    return trace_with_flags(scene, vertex, drop, ceiling)[0]


def trace_with_flags(scene, vertex, drop, ceiling=None, settings=SETTINGS):
    """:func:`trace_edge` and the kernel's flags (:data:`USED_SVD`, :data:`USED_BISECTION`);
    ``settings`` can force the slow paths."""
    geom = geometry(scene, ceiling)
    active = tuple(vertex.active)
    keep = [k for k in active if k != drop]
    if len(keep) != len(active) - 1:
        raise ValueError(f"drop: constraint {drop} is not active at this vertex (active: {active})")
    x0 = np.array(vertex.positions, dtype=np.float64).ravel()
    status, x, rows, added, length, steps, candidates, flags = _trace_kernel(
        geom.arrays, geom.size, x0, np.array(active, dtype=np.int64), int(drop), settings)
    positions = x.reshape(-1, 2)
    length, steps, flags = float(length), int(steps), int(flags)
    if status == VERTEX:
        rows = rows.tolist()
        gaps, jac = geom.evaluate(x)
        found = make_vertex(geom, x, rows, gaps, jac)
        if found is not None:
            return Trace("vertex", found, int(added), positions, length, steps, ""), flags
        return Trace("degenerate", None, int(added), positions, length, steps,
                     degenerate_reason(gaps, rows)), flags
    if status == NO_SINGLE:
        return Trace("degenerate", None, None, positions, length, steps,
                     f"no single closing constraint among {candidates.tolist()}"), flags
    return Trace("failed", None, None, positions, length, steps, FAILED[int(status)]), flags
