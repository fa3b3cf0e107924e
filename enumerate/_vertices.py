"""Mechanically stable packings of hard disks as vertices of the constraint polytope.

Model (the hard-disk limit, gamma -> 0): N disks in a cell with walls at ``x = 0`` and
``x = width``, a floor at ``y = 0`` and gravity along ``-y``. A configuration is feasible when
every constraint ``g >= 0`` holds:

* pair ``(i, j)``: ``|r_i - r_j| - (d_i + d_j) / 2``;
* left wall ``x_i - d_i / 2``, right wall ``width - x_i - d_i / 2``, floor ``y_i - d_i / 2``;
* an artificial ceiling ``ceiling - y_i - d_i / 2`` that keeps upward edges finite.

Constraints are numbered: the pairs ``(0, 1), (0, 2), ..., (n-2, n-1)`` first, then the left
walls, right walls, floors and ceilings of disks ``0..n-1`` (:func:`constraint_labels`).

A *vertex* is a feasible configuration where exactly ``2N`` constraints are active with a
non-singular Jacobian. The contact forces solve ``J_A^T f = grad H`` with ``H = sum m_i y_i``.
A vertex is an MS packing (a strict local minimum of H) when every force is positive. An *edge*
is the curve on which ``2N - 1`` of the active constraints stay active; it is traced by
predictor-corrector continuation until another constraint closes. A *walk* is a breadth-first
search over vertices along all edges.

Decisions:

* Forces within ``FORCE_TOL`` (relative to the largest) of zero make a vertex *marginal*: it is
  counted separately and never MS (a disk on the floor at a wall carries zero wall force). The
  exploration carries marginal vertices to the soft scene all the same: there the soft disks
  decide (the ``explore`` command).
* A vertex with an active ceiling is of kind ``"ceiling"``, never MS, and is walked like any other.
* The ceiling defaults to the sum of the diameters plus one: above any stack of the disks.
* With ``mirror=True`` (the default) a configuration and its mirror image ``x -> width - x`` are
  one state; swaps of equal disks are always one state.
* An edge ending where a further constraint is within ``GAP_TOL`` of closing ends at a
  *degenerate* vertex; it is recorded as a dead end and not walked on. An edge along which the
  Jacobian loses rank, or whose continuation fails, is recorded as a failed trace.
"""

from __future__ import annotations

import functools
import math
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ._boundary import BOUNDARIES
from ._jit import jit
from ._scene import Scene

__all__ = ["Vertex", "Edge", "Trace", "DeadEnd", "Walk", "Walker", "constraint_labels",
           "constraints", "vertex_forces", "classify_vertex", "vertex_from_positions",
           "seed_vertex", "deposit_hard", "seed_from_packing", "trace_edge", "walk",
           "default_ceiling", "GAP_TOL", "FORCE_TOL", "MATCH_TOL"]

#: A gap below this (in units of sigma_s) counts as a contact: it is 1e4 times the Newton residual
#: and far below any gap a soft-disk packing resolves (overlaps there are of order gamma).
GAP_TOL = 1e-9
#: Newton stops when every active gap is below this (coordinates are O(1), so ~1e3 ulp).
NEWTON_TOL = 1e-12
#: Rows of the Jacobian are unit vectors; a singular value below this ratio means lost rank.
RANK_TOL = 1e-8
#: A force below this fraction of the largest force is zero (noise is ~1e-14 of it).
FORCE_TOL = 1e-9
#: Two configurations are one when every disk matches within this distance.
MATCH_TOL = 1e-8
#: Continuation: first, largest, smallest step; step floor under the closing-gap cap.
STEP_START, STEP_MAX, STEP_MIN, STEP_FLOOR = 0.02, 0.1, 1e-7, 1e-3
#: Bisection on the crossing stops when the bracket on the predictor step is below this.
BISECT_TOL = 1e-12
MAX_STEPS = 20000

def default_ceiling(scene: Scene) -> float:
    """Height of the artificial ceiling: all diameters stacked, plus one."""
    return float(np.sum(scene.diameters)) + 1.0


@functools.lru_cache(maxsize=None)
def constraint_labels(n: int) -> tuple:
    """Names of the constraints in index order: ``("pair", i, j)`` then ``(side, i)``.

    Examples
    --------
    >>> constraint_labels(2)
    (('pair', 0, 1), ('left', 0), ('left', 1), ('right', 0), ('right', 1), ('floor', 0), ('floor', 1), ('ceiling', 0), ('ceiling', 1))
    """
    pairs = [("pair", i, j) for i in range(n) for j in range(i + 1, n)]
    sides = [(side, i) for side in ("left", "right", "floor", "ceiling") for i in range(n)]
    return tuple(pairs + sides)


class _Geometry:
    """Index arrays and the constant part of the Jacobian of one scene and ceiling."""

    def __init__(self, scene: Scene, ceiling: float):
        n = scene.n
        self.scene, self.ceiling, self.n = scene, float(ceiling), n
        self.labels = constraint_labels(n)
        self.i, self.j = (np.array(a, dtype=np.intp) for a in np.triu_indices(n, 1))
        self.n_pairs = len(self.i)
        self.size = self.n_pairs + 4 * n
        radius = 0.5 * scene.diameters
        self.contact = 0.5 * (scene.diameters[self.i] + scene.diameters[self.j])
        # the boundary's walls (gap of a centre: sign x[axis] + origin), then the ceiling
        planes = scene.cell.wall_planes() + ((1, -1.0, float(ceiling)),)
        self.offset = np.concatenate([origin - radius if origin else -radius
                                      for _, _, origin in planes])
        self.wall_jac = np.zeros((4 * n, 2 * n))
        disks = np.arange(n)
        for side, (axis, sign, _) in enumerate(planes):
            self.wall_jac[side * n + disks, 2 * disks + axis] = sign
        self.wall_coord = np.concatenate([2 * disks + axis for axis, _, _ in planes])
        self.wall_sign = np.repeat([sign for _, sign, _ in planes], n)
        self.pair_index = -np.ones((n, n), dtype=np.intp)
        self.pair_index[self.i, self.j] = self.pair_index[self.j, self.i] = np.arange(self.n_pairs)
        self.grad_energy = np.zeros(2 * n)
        self.grad_energy[1::2] = scene.masses

    def evaluate(self, x):
        """Gaps (size,) and Jacobian (size, 2n) at flat coordinates ``x``."""
        p = x.reshape(-1, 2)
        delta = p[self.i] - p[self.j]
        dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        unit = delta / dist[:, None]
        gaps = np.concatenate([dist - self.contact, self.wall_sign * x[self.wall_coord] + self.offset])
        jac = np.zeros((self.size, 2 * self.n))
        rows = np.arange(self.n_pairs)
        jac[rows, 2 * self.i], jac[rows, 2 * self.i + 1] = unit[:, 0], unit[:, 1]
        jac[rows, 2 * self.j], jac[rows, 2 * self.j + 1] = -unit[:, 0], -unit[:, 1]
        jac[self.n_pairs:] = self.wall_jac
        return gaps, jac

    def relabel(self, perm, mirrored):
        """Map constraint indices under disk ``i -> perm[i]`` and, if mirrored, left <-> right."""
        n, table = self.n, np.empty(self.size, dtype=np.intp)
        table[:self.n_pairs] = self.pair_index[perm[self.i], perm[self.j]]
        swap = self.scene.cell.mirror_walls
        for side in range(4):
            target = swap[side] if (mirrored and side < len(swap)) else side
            table[self.n_pairs + side * n + np.arange(n)] = self.n_pairs + target * n + perm
        return table


@functools.lru_cache(maxsize=64)
def _geometry(scene, ceiling):
    if not scene.cell.explorable:
        raise ValueError(f"boundary: the hard-disk vertex walk needs plane walls and plain pair "
                         f"differences; {scene.boundary!r} is not explorable (valid: "
                         f"{tuple(k for k, c in BOUNDARIES.items() if c.explorable)})")
    return _Geometry(scene, default_ceiling(scene) if ceiling is None else ceiling)


def constraints(scene: Scene, positions, ceiling: float | None = None):
    """Gaps and their gradients for every constraint.

    Parameters
    ----------
    scene : Scene
    positions : array_like, shape (n, 2)
    ceiling : float or None
        Height of the artificial ceiling; ``None`` gives :func:`default_ceiling`.

    Returns
    -------
    gaps : ndarray, shape (m,)
        ``g`` of each constraint in the order of :func:`constraint_labels`.
    jacobian : ndarray, shape (m, 2n)
        ``dg / dx`` with coordinates ordered ``x_0, y_0, x_1, y_1, ...``.
    """
    x = np.asarray(positions, dtype=float).ravel()
    return _geometry(scene, ceiling).evaluate(x)


@dataclass(frozen=True, eq=False)
class Vertex:
    """A vertex: positions (n, 2), sorted active constraints, their forces, kind and energy.

    ``forces[a]`` belongs to constraint ``active[a]``; ``kind`` is one of ``"ms"``,
    ``"marginal"``, ``"unstable"``, ``"ceiling"`` (:func:`classify_vertex`); ``energy`` is
    ``sum m_i y_i``. Arrays are read-only.
    """

    positions: np.ndarray
    active: tuple
    forces: np.ndarray
    kind: str
    energy: float

    @property
    def is_ms(self) -> bool:
        return self.kind == "ms"


def vertex_forces(scene: Scene, positions, active, ceiling: float | None = None):
    """Contact forces ``f`` solving ``J_A^T f = grad H`` at a vertex.

    Parameters
    ----------
    scene : Scene
    positions : array_like, shape (n, 2)
    active : sequence of int
        The ``2n`` active constraints.
    ceiling : float or None

    Returns
    -------
    ndarray, shape (2n,)
        One force per active constraint (in the order of ``active``); positive pushes apart.
    """
    geom = _geometry(scene, ceiling)
    _, jac = geom.evaluate(np.asarray(positions, dtype=float).ravel())
    return np.linalg.solve(jac[list(active)].T, geom.grad_energy)


def classify_vertex(forces, active, n: int, force_tol: float = FORCE_TOL) -> str:
    """Kind of a vertex: ``"ceiling"``, ``"unstable"``, ``"marginal"`` or ``"ms"``.

    A ceiling contact makes it ``"ceiling"``; else a force below ``-force_tol * max|f|`` makes it
    ``"unstable"``, a force within that of zero ``"marginal"``, and all forces above it ``"ms"``.
    """
    n_pairs = n * (n - 1) // 2
    if any(k >= n_pairs + 3 * n for k in active):
        return "ceiling"
    forces = np.asarray(forces)
    tol = force_tol * np.abs(forces).max()
    if (forces < -tol).any():
        return "unstable"
    return "marginal" if (forces <= tol).any() else "ms"


def _make_vertex(geom, x, active, gaps, jac):
    """A Vertex from a converged point, or None when it is degenerate or singular."""
    active = tuple(sorted(int(k) for k in active))
    others = np.ones(geom.size, dtype=bool)
    others[list(active)] = False
    jac_a = jac[list(active)]
    sv = np.linalg.svd(jac_a, compute_uv=False)
    if gaps[others].min() < GAP_TOL or np.abs(gaps[list(active)]).max() > GAP_TOL \
            or sv[-1] < RANK_TOL * sv[0]:
        return None
    forces = np.linalg.solve(jac_a.T, geom.grad_energy)
    positions = x.reshape(-1, 2).copy()
    positions.setflags(write=False)
    forces.setflags(write=False)
    kind = classify_vertex(forces, active, geom.n)
    return Vertex(positions, active, forces, kind, float(geom.scene.masses @ positions[:, 1]))


def _newton(geom, x, rows, square, max_iter):
    """Newton (square) or minimum-norm Gauss-Newton onto ``g[rows] = 0``; (x, gaps, jac) or None."""
    x = x.copy()
    for _ in range(max_iter):
        gaps, jac = geom.evaluate(x)
        residual = gaps[rows]
        if np.abs(residual).max() < NEWTON_TOL:
            return x, gaps, jac
        j_rows = jac[rows]
        try:
            if square:
                dx = np.linalg.solve(j_rows, residual)
            else:
                dx = j_rows.T @ np.linalg.solve(j_rows @ j_rows.T, residual)
        except np.linalg.LinAlgError:
            return None
        norm = np.linalg.norm(dx)
        if not np.isfinite(norm):
            return None
        x -= dx if norm < 0.5 else dx * (0.5 / norm)
    return None


def vertex_from_positions(scene: Scene, positions, active, ceiling: float | None = None):
    """Newton-solve ``g_A = 0`` from approximate positions; the Vertex, or None if that fails.

    Fails (None) when Newton does not converge, the Jacobian is singular, a constraint outside
    ``active`` is violated or within :data:`GAP_TOL` of contact (degenerate), or ``len(active)``
    is not ``2n``.
    """
    geom = _geometry(scene, ceiling)
    rows = sorted(int(k) for k in active)
    if len(set(rows)) != 2 * scene.n:
        return None
    solved = _newton(geom, np.asarray(positions, dtype=float).ravel(), rows, True, 50)
    return None if solved is None else _make_vertex(geom, solved[0], rows, *solved[1:])


# --- seeds: sequential deposition of hard disks ---------------------------------------------

def _first_on_arc(center, radius, theta0, direction, span, obstacles):
    """First (angle travelled in (0, span], constraint) where an obstacle is met, or None.

    The centre moves on the circle (center, radius) from angle theta0, clockwise when direction
    is positive. Obstacles: ("x", value, k) the line x = value, ("y", value, k) the line
    y = value, ("disk", (point, distance), k) the circle of that radius about point.
    """
    best = None
    for kind, value, constraint in obstacles:
        if kind in ("x", "y"):
            c = (value - center[0 if kind == "x" else 1]) / radius
            if abs(c) > 1:
                continue
            thetas = [math.acos(c), -math.acos(c)] if kind == "x" else [math.asin(c), math.pi - math.asin(c)]
        else:
            point, dist = value
            delta = np.asarray(point) - center
            far = math.hypot(*delta)
            if far > radius + dist or far < abs(radius - dist):
                continue
            cos_a = (radius**2 - dist**2 + far**2) / (2 * far * radius)
            alpha, beta = math.atan2(delta[1], delta[0]), math.acos(min(1.0, max(-1.0, cos_a)))
            thetas = [alpha + beta, alpha - beta]
        for theta in thetas:
            phi = ((theta0 - theta) if direction > 0 else (theta - theta0)) % (2 * math.pi)
            if 1e-12 < phi <= span + 1e-12 and (best is None or phi < best[0]):
                best = (phi, constraint)
    return best


def _deposit_one(geom, i, x0, placed, pos):
    """Drop disk i at x0 onto the placed disks; its centre and its two constraint indices."""
    scene, n, n_pairs = geom.scene, geom.n, geom.n_pairs
    r, width = 0.5 * scene.diameters[i], scene.width
    left, right, floor = n_pairs + i, n_pairs + n + i, n_pairs + 2 * n + i
    reach = {j: r + 0.5 * scene.diameters[j] for j in placed}
    cx = x0
    for _ in range(4 * n + 8):
        # fall straight down onto the floor or the highest disk below
        support, cy = None, r
        for j in placed:
            dx = cx - pos[j, 0]
            if abs(dx) < reach[j] - 1e-12 and pos[j, 1] + math.sqrt(reach[j]**2 - dx * dx) > cy:
                support, cy = j, pos[j, 1] + math.sqrt(reach[j]**2 - dx * dx)
        if support is None:           # flat floor: slide left to the wall or a disk
            hit, stop = left, r
            for j in placed:
                dy = pos[j, 1] - r
                if abs(dy) < reach[j] and pos[j, 0] < cx and pos[j, 0] + math.sqrt(reach[j]**2 - dy * dy) > stop:
                    hit, stop = geom.pair_index[i, j], pos[j, 0] + math.sqrt(reach[j]**2 - dy * dy)
            return (stop, r), (floor, hit)
        j, pair = support, geom.pair_index[i, support]
        direction = 1 if cx > pos[j, 0] else -1
        if (direction < 0 and cx - r < 1e-12) or (direction > 0 and width - r - cx < 1e-12):
            return (cx, cy), (pair, left if direction < 0 else right)
        theta0 = math.atan2(cy - pos[j, 1], cx - pos[j, 0])
        span = theta0 if direction > 0 else math.pi - theta0
        obstacles = [("x", r, left), ("x", width - r, right), ("y", r, floor)]
        obstacles += [("disk", (pos[k], reach[k]), geom.pair_index[i, k]) for k in placed if k != j]
        hit = _first_on_arc(pos[j], reach[j], theta0, direction, span, obstacles)
        theta = theta0 - direction * (span if hit is None else hit[0])
        cx, cy = pos[j, 0] + reach[j] * math.cos(theta), pos[j, 1] + reach[j] * math.sin(theta)
        if hit is not None:
            return (cx, cy), (pair, hit[1])
        cx += direction * 1e-12       # rolled to the equator: it falls off
    raise RuntimeError("deposition did not settle")


def seed_vertex(scene: Scene, x=None, order=None, ceiling: float | None = None):
    """A first vertex by sequential deposition of hard disks.

    Disks are placed one at a time in ``order`` at horizontal positions ``x``. Each falls straight
    down onto the floor or a placed disk. On the flat floor it slides left until it meets the
    wall or a disk; on a disk it rolls down (keeping that contact) until it meets a wall, the floor
    or another disk, or falls off at the equator and drops again. Placed disks do not move. Each
    disk ends held by two constraints, so the ``2n`` of them make a vertex (polished by Newton).

    Parameters
    ----------
    scene : Scene
    x : sequence of float or None
        Drop positions, one per disk in ``order``; clipped into the cell. ``None`` uses a golden-
        ratio sequence across the width (no symmetric landings).
    order : sequence of int or None
        Which disk is dropped when; ``None`` is ``0..n-1``.
    ceiling : float or None

    Returns
    -------
    Vertex

    Raises
    ------
    RuntimeError
        When the landing is degenerate (more than ``2n`` constraints close, as for equal disks
        filling the width exactly); :func:`deposit_hard` gives that configuration.
    """
    pos, active = deposit_hard(scene, x, order, ceiling)
    vertex = vertex_from_positions(scene, pos, active, ceiling)
    if vertex is None:
        raise RuntimeError("deposition gave a degenerate configuration; try other x")
    return vertex


def deposit_hard(scene: Scene, x=None, order=None, ceiling: float | None = None):
    """Positions (n, 2) and the ``2n`` constraints of :func:`seed_vertex`'s deposition, unsolved.

    The configuration is returned even when it is degenerate (see :func:`seed_vertex`).
    """
    geom = _geometry(scene, ceiling)
    n = scene.n
    order = list(range(n)) if order is None else [int(k) for k in order]
    if sorted(order) != list(range(n)):
        raise ValueError(f"order must be a permutation of 0..{n - 1}, got {order!r}")
    if x is None:
        x = [0.5 + (scene.width - 1.0) * ((k + 1) * 0.6180339887498949 % 1.0) for k in range(n)]
    pos, placed, active = np.zeros((n, 2)), [], []
    for disk, x0 in zip(order, x):
        r = 0.5 * scene.diameters[disk]
        centre, contacts = _deposit_one(geom, disk, min(max(float(x0), r), scene.width - r), placed, pos)
        pos[disk] = centre
        placed.append(disk)
        active.extend(int(c) for c in contacts)
    return pos, active


def seed_from_packing(scene: Scene, positions, ceiling: float | None = None):
    """A vertex near a packing (e.g. a soft MS packing a trial found), or None.

    The constraints of the packing are ranked by their gap, smallest (most overlapped) first;
    the first ``2n`` of them with independent gradients are solved for by Newton from the
    packing's positions. The result is returned when it is a non-degenerate vertex (feasible,
    every other gap open); a walk from it then reaches every vertex of its connected part of the
    1-skeleton, whatever its own kind.

    Parameters
    ----------
    scene : Scene
    positions : array_like, shape (n, 2)
    ceiling : float or None

    Returns
    -------
    Vertex or None
    """
    geom = _geometry(scene, ceiling)
    x = np.asarray(positions, dtype=float).ravel()
    gaps, jac = geom.evaluate(x)
    chosen = []
    for k in np.argsort(gaps, kind="stable"):
        rows = jac[chosen + [int(k)]]
        sv = np.linalg.svd(rows, compute_uv=False)
        if sv[-1] > RANK_TOL * sv[0] and sv[-1] > 1e-3:
            chosen.append(int(k))
        if len(chosen) == 2 * scene.n:
            return vertex_from_positions(scene, positions, chosen, ceiling)
    return None


# --- edges ----------------------------------------------------------------------------------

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


def _tangent(jac_rows):
    """Unit null vector of a (2n-1, 2n) Jacobian, or None when it has lost rank."""
    _, sv, vt = np.linalg.svd(jac_rows)
    return None if sv[-1] < RANK_TOL * sv[0] else vt[-1]


def trace_edge(scene: Scene, vertex: Vertex, drop: int, ceiling: float | None = None) -> Trace:
    """Follow the edge of ``vertex`` on which constraint ``drop`` opens, to the next vertex.

    Predictor steps along the tangent (sign: ``drop`` opens), a minimum-norm Newton corrector
    back onto the other ``2n - 1`` active constraints, a step halved on corrector failure and
    grown 1.5x on success up to ``STEP_MAX``. While a watched gap is shrinking the step is also
    capped at ``max(STEP_FLOOR, gap / sqrt(2))``: a gap changes by at most sqrt(2) times the step,
    so a closing contact is not stepped over. When a watched (inactive) constraint, the dropped
    one included, turns negative, the crossing is bracketed by bisection on the predictor step
    (to ``BISECT_TOL``) and the new vertex solved by Newton on its ``2n`` equations.

    Parameters
    ----------
    scene : Scene
    vertex : Vertex
    drop : int
        One of ``vertex.active``.
    ceiling : float or None

    Returns
    -------
    Trace
    """
    geom = _geometry(scene, ceiling)
    keep = [k for k in vertex.active if k != drop]
    if len(keep) != len(vertex.active) - 1:
        raise ValueError(f"constraint {drop} is not active at this vertex")
    watched = np.ones(geom.size, dtype=bool)
    watched[keep] = False
    x = vertex.positions.ravel().astype(float)
    gaps, jac = geom.evaluate(x)
    t = _tangent(jac[keep])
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
        solved = _newton(geom, x + h * t, keep, False, 8)
        if solved is not None:
            t_new = _tangent(solved[2][keep])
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
        # a watched constraint crossed: bisect on the predictor step, then solve the vertex
        low, high, x_high, gaps_high = 0.0, h, solved[0], solved[1]
        while high - low > BISECT_TOL:
            mid = 0.5 * (low + high)
            middle = _newton(geom, x + mid * t, keep, False, 8)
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
            solved = _newton(geom, x_high, rows, True, 30)
            if solved is None or solved[1].min() < -GAP_TOL:
                continue
            found = _make_vertex(geom, solved[0], rows, solved[1], solved[2])
            if found is not None:
                return end("vertex", "", solved[0], int(added), found, n_steps)
            near = [int(k) for k in np.flatnonzero(solved[1] < GAP_TOL) if k not in rows]
            reason = f"also within {GAP_TOL:g}: {near}" if near else "singular Jacobian at the vertex"
            return end("degenerate", reason, solved[0], int(added), steps=n_steps)
        return end("degenerate", f"no single closing constraint among {candidates.tolist()}",
                   x_high, steps=n_steps)
    return end("failed", "too many steps", x, steps=MAX_STEPS)


# --- the walk -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Edge:
    """An edge between vertex ids: ``dropped`` opens at ``source``, ``added`` at ``target``."""

    source: int
    dropped: int
    target: int
    added: int
    length: float


@dataclass(frozen=True)
class DeadEnd:
    """A trace from vertex ``source`` dropping ``dropped`` that reached no usable vertex."""

    source: int
    dropped: int
    trace: Trace

    @property
    def status(self) -> str:
        """``"failed"`` or ``"degenerate"`` (a seed or a trace ending where more than 2n close)."""
        return "failed" if self.trace.status == "failed" else "degenerate"


@dataclass(frozen=True, eq=False)
class Walk:
    """Result of :func:`walk`: the distinct vertices and edges found, and the dead ends.

    ``vertices`` (tuple of Vertex, ids are indices), ``edges`` (tuple of Edge, each traced once),
    ``degenerate`` and ``failed`` (tuples of DeadEnd), ``closed`` (every edge of every vertex
    traced and ``max_vertices`` not hit), ``n_traces`` (calls of :func:`trace_edge`) and
    ``seconds`` (wall time).
    """

    scene: Scene
    ceiling: float
    mirror: bool
    vertices: tuple
    edges: tuple
    degenerate: tuple
    failed: tuple
    closed: bool
    n_traces: int
    seconds: float

    def count(self, kind: str) -> int:
        """Number of vertices of one kind (see :func:`classify_vertex`)."""
        return sum(v.kind == kind for v in self.vertices)

    @property
    def ms(self) -> tuple:
        """The MS vertices."""
        return tuple(v for v in self.vertices if v.is_ms)


def _matches(scene, target, query, mirror):
    """All (perm, mirrored) with ``transform(query)[i] == target[perm[i]]`` within MATCH_TOL.

    Disks of a configuration are at least a small diameter apart, far more than MATCH_TOL, so a
    disk has at most one partner within it: each query disk takes the first target disk of its
    species within MATCH_TOL, and a match is a permutation (no target taken twice).
    """
    found = []
    target = np.ascontiguousarray(target, dtype=np.float64)
    query = np.ascontiguousarray(query, dtype=np.float64)
    for mirrored, image in enumerate(scene.cell.images(query, mirror)):
        perm = np.empty(scene.n, dtype=np.intp)
        if _match_kernel(target, image, scene.species, MATCH_TOL**2, perm):
            found.append((perm, bool(mirrored)))
    return found


@jit
def _match_kernel(target, query, species, tol2, perm):
    n = query.shape[0]
    taken = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        qx = query[i, 0]
        qy = query[i, 1]
        perm[i] = -1
        for j in range(n):
            if species[j] == species[i] and not taken[j]:
                dx, dy = qx - target[j, 0], qy - target[j, 1]
                if dx * dx + dy * dy <= tol2:
                    perm[i] = j
                    taken[j] = True
                    break
        if perm[i] < 0:
            return False
    return True


def _signature(geom, active, mirror):
    """Contact types up to swaps of equal disks (and of the walls when mirrored): a hash key."""
    species = geom.scene.species
    names = []
    for k in active:
        label = geom.labels[k]
        if label[0] == "pair":
            names.append(("pair",) + tuple(sorted((species[label[1]], species[label[2]]))))
        else:
            side = "wall" if mirror and label[0] in ("left", "right") else label[0]
            names.append((side, species[label[1]]))
    return tuple(sorted(names))


class Walker:
    """The state of a breadth-first walk, advanced one vertex at a time.

    Vertices get ids in the order they are found; vertex ``a`` is *processed* by tracing each of
    its active constraints in index order, skipping those already traced (from either end, or as
    the image of a traced one under a symmetry of the vertex). Processing vertices strictly in
    id order makes the result a function of the seeds alone: traces may be computed ahead, in
    any order and on any machine (:func:`trace_edge` is a pure function), and merged here.

    Parameters
    ----------
    scene : Scene
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.
    mirror : bool
        Whether a configuration and its mirror image are one vertex.
    """

    def __init__(self, scene: Scene, ceiling: float | None = None, mirror: bool = True):
        self.scene, self.mirror = scene, bool(mirror)
        self.geometry = _geometry(scene, ceiling)
        self.ceiling = self.geometry.ceiling
        self.vertices: list = []
        self.edges: list = []
        self.dead_ends: list = []     # DeadEnd, in the order they were met
        self.next_vertex = 0          # vertices below it are processed
        self.n_traces = 0
        self._symmetries: list = []
        self._traced: list = []       # per vertex: constraint -> edge id or dead-end status
        self._buckets: dict = {}
        self.kind_counts = Counter()  # vertices found, by kind

    @property
    def degenerate(self) -> list:
        """Dead ends at degenerate points (seeds with source -1 included)."""
        return [d for d in self.dead_ends if d.status == "degenerate"]

    @property
    def failed(self) -> list:
        """Traces that failed."""
        return [d for d in self.dead_ends if d.status == "failed"]

    @property
    def closed(self) -> bool:
        """Every edge of every vertex found is traced."""
        return self.next_vertex == len(self.vertices)

    def find(self, vertex):
        """(id, table mapping its constraint indices to the stored vertex's), or None."""
        for vid in self._buckets.get(_signature(self.geometry, vertex.active, self.mirror), ()):
            if abs(self.vertices[vid].energy - vertex.energy) > 1e-6:
                continue
            for perm, mirrored in _matches(self.scene, self.vertices[vid].positions,
                                           vertex.positions, self.mirror):
                return vid, self.geometry.relabel(perm, mirrored)
        return None

    def _add(self, vertex) -> int:
        vid = len(self.vertices)
        self.vertices.append(vertex)
        self.kind_counts[vertex.kind] += 1
        self._symmetries.append([self.geometry.relabel(p, m) for p, m in
                                 _matches(self.scene, vertex.positions, vertex.positions, self.mirror)])
        self._traced.append({})
        self._buckets.setdefault(_signature(self.geometry, vertex.active, self.mirror), []).append(vid)
        return vid

    def _mark(self, vid, k, outcome):
        for table in self._symmetries[vid]:
            self._traced[vid].setdefault(int(table[k]), outcome)

    def add_seed(self, vertex) -> int:
        """Add a start vertex (re-solved with this walk's ceiling) unless known; its id.

        Raises ValueError when it is not a vertex with this ceiling.
        """
        solved = vertex_from_positions(self.scene, vertex.positions, vertex.active, self.ceiling)
        if solved is None:
            raise ValueError("a seed is not a vertex with this ceiling")
        hit = self.find(solved)
        return self._add(solved) if hit is None else hit[0]

    def pending(self, vid: int) -> list:
        """Active constraints of vertex ``vid`` not traced yet (now; merging may trace more)."""
        traced = self._traced[vid]
        return [k for k in self.vertices[vid].active if k not in traced]

    def process(self, traces=None, tracer=None, max_vertices: int | None = None) -> bool:
        """Process vertex ``next_vertex``: merge a trace of each of its untraced constraints.

        ``traces`` maps a constraint to a trace computed ahead (any order); missing ones are
        computed with ``tracer(scene, vertex, drop, ceiling)`` (default :func:`trace_edge`).
        Returns False, leaving the vertex unprocessed, when a new vertex would make more than
        ``max_vertices``; vertices found before that stay.
        """
        a = self.next_vertex
        tracer = tracer or trace_edge
        traces = traces or {}
        for k in self.vertices[a].active:
            if k in self._traced[a]:
                continue
            trace = traces.get(k)
            if trace is None:
                trace = tracer(self.scene, self.vertices[a], k, self.ceiling)
            self.n_traces += 1
            if not self._merge(a, k, trace, max_vertices):
                return False
        self.next_vertex = a + 1
        return True

    def _merge(self, a, k, trace, max_vertices):
        if trace.status != "vertex":
            self.dead_ends.append(DeadEnd(a, k, trace))
            self._mark(a, k, trace.status)
            return True
        hit = self.find(trace.vertex)
        if hit is None:
            if max_vertices is not None and len(self.vertices) >= max_vertices:
                return False
            b, table = self._add(trace.vertex), np.arange(self.geometry.size)
        else:
            b, table = hit
        added = int(table[trace.added])
        if sorted(int(table[c]) for c in trace.vertex.active) != list(self.vertices[b].active):
            self.dead_ends.append(DeadEnd(a, k, trace))
            self._mark(a, k, "degenerate")
            return True
        outcome = self._traced[b].get(added, len(self.edges))
        self._mark(a, k, outcome)
        self._mark(b, added, outcome)
        if outcome == len(self.edges):
            self.edges.append(Edge(a, int(k), b, added, trace.length))
        return True

    def restore_edge(self, edge: Edge):
        """Re-enter an edge traced before (a resumed walk)."""
        self._mark(edge.source, edge.dropped, len(self.edges))
        self._mark(edge.target, edge.added, len(self.edges))
        self.edges.append(edge)

    def restore_dead_end(self, dead: DeadEnd):
        """Re-enter a dead end recorded before (a resumed walk)."""
        self.dead_ends.append(dead)
        if dead.source >= 0:
            self._mark(dead.source, dead.dropped, dead.status)

    def add_degenerate_seed(self, positions, reason: str = "degenerate seed"):
        """Record a start that is no vertex (more than 2n constraints close): a dead end with
        source -1, kept so that its soft relaxation can still be tried."""
        positions = np.array(positions, dtype=float).reshape(-1, 2)
        self.dead_ends.append(DeadEnd(-1, -1, Trace("degenerate", None, None, positions, 0.0, 0,
                                                    reason)))

    def restore_vertex(self, vertex) -> int:
        """Re-enter a vertex found before, in id order (a resumed walk)."""
        return self._add(vertex)

    def result(self, seconds: float = math.nan) -> Walk:
        """The walk so far as a frozen :class:`Walk`."""
        return Walk(self.scene, self.ceiling, self.mirror, tuple(self.vertices), tuple(self.edges),
                    tuple(self.degenerate), tuple(self.failed), self.closed, self.n_traces, seconds)


def walk(scene: Scene, seeds, ceiling: float | None = None, mirror: bool = True,
         max_vertices: int = 20000, tracer=None) -> Walk:
    """Breadth-first search over vertices along every edge, from the seed vertices.

    Parameters
    ----------
    scene : Scene
    seeds : sequence of Vertex
        Start vertices (e.g. from :func:`seed_vertex`); they are re-solved with this ceiling.
    ceiling : float or None
        ``None`` gives :func:`default_ceiling`.
    mirror : bool
        Whether a configuration and its mirror image are one vertex.
    max_vertices : int
        The walk stops (``closed`` False) when a new vertex would exceed this.
    tracer : callable or None
        ``tracer(scene, vertex, drop, ceiling) -> Trace``; default :func:`trace_edge`.

    Returns
    -------
    Walk
        Vertices up to swaps of equal disks (and mirror), edges traced once each, degenerate and
        failed dead ends, and whether every edge of every vertex was traced.
    """
    start = time.perf_counter()
    walker = Walker(scene, ceiling, mirror)
    for seed in seeds:
        walker.add_seed(seed)
    while not walker.closed and walker.process(tracer=tracer, max_vertices=max_vertices):
        pass
    return walker.result(time.perf_counter() - start)
