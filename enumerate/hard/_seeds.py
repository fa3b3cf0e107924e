"""Seeds of the walk: first vertices by sequential deposition of hard disks, or near a packing.

The deposition asks the cell where a centre may be (``Scene.cell.centre_range``); the
constraints it closes are numbered as in :mod:`._constraints`.
"""

from __future__ import annotations

import math

import numpy as np

from .._scene import Scene
from ._constraints import RANK_TOL, geometry, side_constraint
from ._vertex import vertex_from_positions

__all__ = ["seed_vertex", "deposit_hard", "seed_from_packing"]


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
    scene, n = geom.scene, geom.n
    r = 0.5 * scene.diameters[i]
    x_low, x_high, y_low = scene.cell.centre_range(r)
    left, right, floor = (side_constraint(n, side, i) for side in ("left", "right", "bottom"))
    reach = {j: r + 0.5 * scene.diameters[j] for j in placed}
    cx = x0
    for _ in range(4 * n + 8):
        # fall straight down onto the floor or the highest disk below
        support, cy = None, y_low
        for j in placed:
            dx = cx - pos[j, 0]
            if abs(dx) < reach[j] - 1e-12 and pos[j, 1] + math.sqrt(reach[j]**2 - dx * dx) > cy:
                support, cy = j, pos[j, 1] + math.sqrt(reach[j]**2 - dx * dx)
        if support is None:           # flat floor: slide left to the wall or a disk
            hit, stop = left, x_low
            for j in placed:
                dy = pos[j, 1] - y_low
                if abs(dy) < reach[j] and pos[j, 0] < cx and pos[j, 0] + math.sqrt(reach[j]**2 - dy * dy) > stop:
                    hit, stop = geom.pair_index[i, j], pos[j, 0] + math.sqrt(reach[j]**2 - dy * dy)
            return (stop, y_low), (floor, hit)
        j, pair = support, geom.pair_index[i, support]
        direction = 1 if cx > pos[j, 0] else -1
        if (direction < 0 and cx - x_low < 1e-12) or (direction > 0 and x_high - cx < 1e-12):
            return (cx, cy), (pair, left if direction < 0 else right)
        theta0 = math.atan2(cy - pos[j, 1], cx - pos[j, 0])
        span = theta0 if direction > 0 else math.pi - theta0
        obstacles = [("x", x_low, left), ("x", x_high, right), ("y", y_low, floor)]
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
    geom = geometry(scene, ceiling)
    n = scene.n
    order = list(range(n)) if order is None else [int(k) for k in order]
    if sorted(order) != list(range(n)):
        raise ValueError(f"order must be a permutation of 0..{n - 1}, got {order!r}")
    if x is None:
        low, high, _ = scene.cell.centre_range(0.5)
        x = [low + (high - low) * ((k + 1) * 0.6180339887498949 % 1.0) for k in range(n)]
    pos, placed, active = np.zeros((n, 2)), [], []
    for disk, x0 in zip(order, x):
        low, high, _ = scene.cell.centre_range(0.5 * scene.diameters[disk])
        centre, contacts = _deposit_one(geom, disk, min(max(float(x0), low), high), placed, pos)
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
    geom = geometry(scene, ceiling)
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
