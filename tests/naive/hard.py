"""The hard-disk limit's oracles: constraints from their definitions, a brute-force vertex
search, and a plain NumPy edge tracer.

These share with the package only the numbering of the constraints (and, for the NumPy tracer,
the constraints and the vertex acceptance it traces between).
"""

import itertools
import math

import numpy as np

from mspackings.enumerate.hard import GAP_TOL, constraint_labels, default_ceiling


def hard_gaps(scene, positions, ceiling):
    """Every constraint's gap, written out from the definitions, in constraint_labels order."""
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    d = scene.diameters
    out = []
    for label in constraint_labels(scene.n):
        kind, i = label[0], label[1]
        if kind == "pair":
            j = label[2]
            out.append(math.dist(p[i], p[j]) - 0.5 * (d[i] + d[j]))
        elif kind == "left":
            out.append(p[i, 0] - 0.5 * d[i])
        elif kind == "right":
            out.append(scene.width - p[i, 0] - 0.5 * d[i])
        elif kind == "bottom":
            out.append(p[i, 1] - 0.5 * d[i])
        else:
            out.append(ceiling - p[i, 1] - 0.5 * d[i])
    return np.array(out)


def hard_fd_jacobian(scene, positions, ceiling, h=1e-6):
    x = np.asarray(positions, dtype=float).ravel()
    cols = []
    for a in range(x.size):
        e = np.zeros_like(x)
        e[a] = h
        cols.append((hard_gaps(scene, x + e, ceiling) - hard_gaps(scene, x - e, ceiling)) / (2 * h))
    return np.array(cols).T


def hard_grad_energy(scene):
    g = np.zeros(2 * scene.n)
    g[1::2] = scene.masses
    return g


def hard_symmetries(scene, p, q, mirror, tol=1e-7):
    """Permutations (within species) and flags with transform(q)[i] == p[perm[i]]."""
    found = []
    for mirrored in ((False, True) if mirror else (False,)):
        qq = np.array(q, dtype=float)
        if mirrored:
            qq[:, 0] = scene.width - qq[:, 0]
        for perm in itertools.permutations(range(scene.n)):
            if all(scene.species[i] == scene.species[perm[i]] for i in range(scene.n)) and \
                    np.abs(qq - p[list(perm)]).max() < tol:
                found.append((perm, mirrored))
    return found


def hard_same_sets(scene, a, b, mirror):
    """Whether two lists of configurations are the same set up to the symmetries."""
    if len(a) != len(b):
        return False
    left = list(b)
    for p in a:
        hit = next((k for k, q in enumerate(left) if hard_symmetries(scene, p, q, mirror)), None)
        if hit is None:
            return False
        left.pop(hit)
    return True


def hard_jacobian(scene, positions):
    """Analytic gradients of :func:`hard_gaps`, written out separately."""
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    rows = []
    for label in constraint_labels(scene.n):
        row, i = np.zeros(2 * scene.n), label[1]
        if label[0] == "pair":
            j = label[2]
            u = (p[i] - p[j]) / math.dist(p[i], p[j])
            row[2 * i:2 * i + 2], row[2 * j:2 * j + 2] = u, -u
        else:
            axis = label[0] in ("bottom", "ceiling")
            row[2 * i + axis] = 1.0 if label[0] in ("left", "bottom") else -1.0
        rows.append(row)
    return np.array(rows)


def brute_force_vertices(scene, starts, rng):
    """Every 2n-subset of constraints that can be full rank, Newton from random starts.

    Independent of the walk: no edges, no continuation. Keeps solutions with every gap >= 0 and
    exactly 2n gaps within GAP_TOL, distinct up to swaps of equal disks.
    """
    c, n, r = default_ceiling(scene), scene.n, scene.diameters / 2
    labels = constraint_labels(n)
    found = []
    for subset in itertools.combinations(range(len(labels)), 2 * n):
        named = [labels[k] for k in subset]
        touched = [sum(i in lab[1:] for lab in named) for i in range(n)]
        if min(touched) < 2 or any((a, i) in named and (b, i) in named
                                   for i in range(n) for a, b in (("left", "right"), ("bottom", "ceiling"))):
            continue                        # a disk held by < 2 constraints, or width/height = d
        rows = list(subset)
        for _ in range(starts):
            x = np.stack([rng.uniform(r, scene.width - r), rng.uniform(r, c - r)], 1).ravel()
            for _ in range(30):
                g = hard_gaps(scene, x, c)[rows]
                p = x.reshape(-1, 2)
                if np.abs(g).max() < 1e-13 or min(math.dist(a, b) for a, b in
                                                  itertools.combinations(p, 2)) < 0.1:
                    break
                try:
                    x = x - np.linalg.solve(hard_jacobian(scene, x)[rows], g)
                except np.linalg.LinAlgError:
                    break
                if not np.isfinite(x).all() or np.abs(x).max() > 100:
                    break
            g = hard_gaps(scene, x, c)
            if np.abs(g[rows]).max() > 1e-12 or g.min() < -1e-12 or (np.abs(g) < GAP_TOL).sum() != 2 * n:
                continue
            if not any(hard_symmetries(scene, q, x.reshape(-1, 2), False) for q in found):
                found.append(x.reshape(-1, 2))
    return found


def gauss_newton(geom, x, rows, square, max_iter):
    """Newton (square: the package's vertex solve, which this tracer shares with it) or
    minimum-norm Gauss-Newton onto ``g[rows] = 0`` (the NumPy tracer's own corrector, written
    from its definition with the package's tolerance); (x, gaps, jac) or None."""
    from mspackings.enumerate.hard._constraints import NEWTON_TOL
    from mspackings.enumerate.hard._vertex import newton
    if square:
        return newton(geom, x, rows, max_iter)
    x = x.copy()
    for _ in range(max_iter):
        gaps, jac = geom.evaluate(x)
        if np.abs(gaps[rows]).max() < NEWTON_TOL:
            return x, gaps, jac
        try:
            dx = jac[rows].T @ np.linalg.solve(jac[rows] @ jac[rows].T, gaps[rows])
        except np.linalg.LinAlgError:
            return None
        if not np.isfinite(np.linalg.norm(dx)):
            return None
        x -= dx if np.linalg.norm(dx) < 0.5 else dx * (0.5 / np.linalg.norm(dx))
    return None


def numpy_trace_edge(scene, vertex, drop, ceiling=None):
    """The edge tracer's rules in plain NumPy: the oracle of the compiled tracer.

    The same steps as ``mspackings.enumerate.hard.trace_edge`` (docs/model.md, *The edge
    tracer*) with LAPACK doing the linear algebra: the tangent is the SVD null vector of the
    kept rows, every crossing is located by bisection on the predictor step, and the vertex is
    solved by Newton on each constraint negative there, most negative first. It uses the
    package's constraints and vertex acceptance (checked against the definitions in
    tests/test_vertices.py), so what it checks is the continuation.
    """
    from mspackings.enumerate.hard._constraints import GAP_TOL, RANK_TOL, geometry
    from mspackings.enumerate.hard._tracer import (BISECT_TOL, MAX_STEPS, STEP_FLOOR, STEP_MAX,
                                                   STEP_MIN, STEP_START, Trace)
    from mspackings.enumerate.hard._vertex import degenerate_reason, make_vertex

    def unit_tangent(jac_rows):
        _, sv, vt = np.linalg.svd(jac_rows)
        return None if sv[-1] < RANK_TOL * sv[0] else vt[-1]

    geom = geometry(scene, ceiling)
    keep = [k for k in vertex.active if k != drop]
    if len(keep) != len(vertex.active) - 1:
        raise ValueError(f"constraint {drop} is not active at this vertex")
    watched = np.ones(geom.size, dtype=bool)
    watched[keep] = False
    x = vertex.positions.ravel().astype(float)
    gaps, jac = geom.evaluate(x)
    t = unit_tangent(jac[keep])
    if t is None:
        return Trace("failed", None, None, x.reshape(-1, 2), 0.0, 0, "singular at the start")
    t = t if jac[drop] @ t > 0 else -t
    step, length = STEP_START, 0.0

    def end(status, reason, at, added=None, found=None, steps=0):
        return Trace(status, found, added, at.reshape(-1, 2).copy(), length, steps, reason)

    for n_steps in range(1, MAX_STEPS + 1):
        slopes = jac[watched] @ t
        closing = slopes < 0
        cap = np.inf if not closing.any() else max(STEP_FLOOR, gaps[watched][closing].min() / math.sqrt(2))
        h = min(step, cap)
        solved = gauss_newton(geom, x + h * t, keep, False, 8)
        if solved is not None:
            t_new = unit_tangent(solved[2][keep])
            if t_new is None:
                return end("failed", "Jacobian lost rank along the edge", solved[0], steps=n_steps)
            t_new = t_new if t_new @ t > 0 else -t_new
        if solved is None or t_new @ t < 0.95 or np.linalg.norm(solved[0] - x - h * t) > 0.5 * h:
            step = 0.5 * h
            if step < STEP_MIN:
                return end("failed", "continuation step underflow", x, steps=n_steps)
            continue
        if (solved[1][watched] >= 0).all():
            x, gaps, jac, t = solved[0], solved[1], solved[2], t_new
            length += h
            step = min(STEP_MAX, 1.5 * h)
            continue
        low, high, x_high, gaps_high = 0.0, h, solved[0], solved[1]
        while high - low > BISECT_TOL:
            mid = 0.5 * (low + high)
            middle = gauss_newton(geom, x + mid * t, keep, False, 8)
            if middle is None:
                return end("failed", "corrector failed in bisection", x, steps=n_steps)
            if (middle[1][watched] < 0).any():
                high, x_high, gaps_high = mid, middle[0], middle[1]
            else:
                low = mid
        length += high
        candidates = np.flatnonzero(watched & (gaps_high < 0))
        candidates = candidates[np.argsort(gaps_high[candidates])]
        for added in candidates:
            rows = sorted(keep + [int(added)])
            solved = gauss_newton(geom, x_high, rows, True, 30)
            if solved is None or solved[1].min() < -GAP_TOL:
                continue
            found = make_vertex(geom, solved[0], rows, solved[1], solved[2])
            if found is not None:
                return end("vertex", "", solved[0], int(added), found, n_steps)
            return end("degenerate", degenerate_reason(solved[1], rows), solved[0], int(added),
                       steps=n_steps)
        return end("degenerate", f"no single closing constraint among {candidates.tolist()}",
                   x_high, steps=n_steps)
    return end("failed", "too many steps", x, steps=MAX_STEPS)
