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
  counted separately and never MS (a disk on the floor at a wall carries zero wall force).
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
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ._scene import Scene

__all__ = ["Vertex", "Edge", "Trace", "DeadEnd", "Walk", "constraint_labels", "constraints",
           "vertex_forces", "classify_vertex", "vertex_from_positions", "seed_vertex",
           "trace_edge", "walk", "default_ceiling", "GAP_TOL", "FORCE_TOL", "MATCH_TOL"]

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
        self.offset = np.concatenate([-radius, scene.width - radius, -radius, ceiling - radius])
        self.wall_jac = np.zeros((4 * n, 2 * n))
        disks = np.arange(n)
        for side, sign, axis in ((0, 1.0, 0), (1, -1.0, 0), (2, 1.0, 1), (3, -1.0, 1)):
            self.wall_jac[side * n + disks, 2 * disks + axis] = sign
        self.wall_coord = np.concatenate([2 * disks, 2 * disks, 2 * disks + 1, 2 * disks + 1])
        self.wall_sign = np.repeat([1.0, -1.0, 1.0, -1.0], n)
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
        for side in range(4):
            target = (1 - side) if (mirrored and side < 2) else side
            table[self.n_pairs + side * n + np.arange(n)] = self.n_pairs + target * n + perm
        return table


@functools.lru_cache(maxsize=64)
def _geometry(scene, ceiling):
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
    vertex = vertex_from_positions(scene, pos, active, ceiling)
    if vertex is None:
        raise RuntimeError("deposition gave a degenerate configuration; try other x")
    return vertex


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
    """All (perm, mirrored) with ``transform(query)[i] == target[perm[i]]`` within MATCH_TOL."""
    found = []
    for mirrored in ((False, True) if mirror else (False,)):
        q = np.array(query, dtype=float)
        if mirrored:
            q[:, 0] = scene.width - q[:, 0]
        perm = np.empty(scene.n, dtype=np.intp)
        for s in np.unique(scene.species):
            idx = np.flatnonzero(scene.species == s)
            cost = ((q[idx, None, :] - target[None, idx, :]) ** 2).sum(-1)
            rows, cols = linear_sum_assignment(cost)
            if cost[rows, cols].max() > MATCH_TOL**2:
                break
            perm[idx[rows]] = idx[cols]
        else:
            found.append((perm, mirrored))
    return found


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


def walk(scene: Scene, seeds, ceiling: float | None = None, mirror: bool = True,
         max_vertices: int = 20000) -> Walk:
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

    Returns
    -------
    Walk
        Vertices up to swaps of equal disks (and mirror), edges traced once each, degenerate and
        failed dead ends, and whether every edge of every vertex was traced.
    """
    start = time.perf_counter()
    geom = _geometry(scene, ceiling)
    vertices, symmetries, traced, buckets = [], [], [], {}
    edges, degenerate, failed, queue = [], [], [], deque()
    n_traces, truncated = 0, False

    def find(vertex):
        """(id, table mapping its constraint indices to the stored vertex's) or None."""
        for vid in buckets.get(_signature(geom, vertex.active, mirror), ()):
            if abs(vertices[vid].energy - vertex.energy) > 1e-6:
                continue
            for perm, mirrored in _matches(scene, vertices[vid].positions, vertex.positions, mirror):
                return vid, geom.relabel(perm, mirrored)
        return None

    def add(vertex):
        vid = len(vertices)
        vertices.append(vertex)
        symmetries.append([geom.relabel(p, m) for p, m in
                           _matches(scene, vertex.positions, vertex.positions, mirror)])
        traced.append({})
        buckets.setdefault(_signature(geom, vertex.active, mirror), []).append(vid)
        queue.append(vid)
        return vid

    def mark(vid, k, outcome):
        for table in symmetries[vid]:
            traced[vid].setdefault(int(table[k]), outcome)

    for seed in seeds:
        vertex = vertex_from_positions(scene, seed.positions, seed.active, geom.ceiling)
        if vertex is None:
            raise ValueError("a seed is not a vertex with this ceiling")
        if find(vertex) is None:
            add(vertex)
    while queue and not truncated:
        a = queue.popleft()
        for k in vertices[a].active:
            if k in traced[a]:
                continue
            trace = trace_edge(scene, vertices[a], k, geom.ceiling)
            n_traces += 1
            if trace.status != "vertex":
                (failed if trace.status == "failed" else degenerate).append(DeadEnd(a, k, trace))
                mark(a, k, trace.status)
                continue
            hit = find(trace.vertex)
            if hit is None:
                if len(vertices) >= max_vertices:
                    truncated = True
                    break
                b, table = add(trace.vertex), np.arange(geom.size)
            else:
                b, table = hit
            added = int(table[trace.added])
            if sorted(int(table[c]) for c in trace.vertex.active) != list(vertices[b].active):
                degenerate.append(DeadEnd(a, k, trace))
                mark(a, k, "degenerate")
                continue
            outcome = traced[b].get(added, len(edges))
            mark(a, k, outcome)
            mark(b, added, outcome)
            if outcome == len(edges):
                edges.append(Edge(a, int(k), b, added, trace.length))
    return Walk(scene, geom.ceiling, mirror, tuple(vertices), tuple(edges), tuple(degenerate),
                tuple(failed), not truncated and not queue, n_traces, time.perf_counter() - start)
