"""Vertices of the hard-disk limit: solving for one, its contact forces, and its kind.

A *vertex* is a feasible configuration where exactly ``2N`` constraints are active with a
non-singular Jacobian. Its contact forces solve ``J_A^T f = grad H`` with ``H = sum m_i y_i``;
it is an MS packing (a strict local minimum of ``H``) when every force is positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._constraints import GAP_TOL, NEWTON_TOL, RANK_TOL, geometry, side_constraint

__all__ = ["Vertex", "vertex_forces", "classify_vertex", "vertex_from_positions", "FORCE_TOL",
           "VERTEX_KINDS", "classify_vertices"]

#: The kinds of vertex (:func:`classify_vertex`), in the order of their stored codes.
VERTEX_KINDS = ("ms", "marginal", "unstable", "ceiling")
#: A force below this fraction of the largest force is zero (noise is ~1e-14 of it).
FORCE_TOL = 1e-9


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


def vertex_forces(scene, positions, active, ceiling: float | None = None):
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
    geom = geometry(scene, ceiling)
    _, jac = geom.evaluate(np.asarray(positions, dtype=float).ravel())
    return np.linalg.solve(jac[list(active)].T, geom.grad_energy)


def classify_vertex(forces, active, n: int, force_tol: float = FORCE_TOL) -> str:
    """Kind of a vertex: ``"ceiling"``, ``"unstable"``, ``"marginal"`` or ``"ms"``.

    A ceiling contact makes it ``"ceiling"``; else a force below ``-force_tol * max|f|`` makes it
    ``"unstable"``, a force within that of zero ``"marginal"``, and all forces above it ``"ms"``.
    """
    codes = classify_vertices(np.asarray(forces)[None], np.asarray(active)[None], n, force_tol)
    return VERTEX_KINDS[int(codes[0])]


def classify_vertices(forces, active, n: int, force_tol: float = FORCE_TOL) -> np.ndarray:
    """:func:`classify_vertex` of stacked vertices (forces and active constraints (k, 2n)),
    as codes of :data:`VERTEX_KINDS` (int8)."""
    forces = np.asarray(forces)
    tol = force_tol * np.abs(forces).max(axis=1, keepdims=True)
    out = np.where((forces <= tol).any(axis=1), VERTEX_KINDS.index("marginal"),
                   VERTEX_KINDS.index("ms"))
    out = np.where((forces < -tol).any(axis=1), VERTEX_KINDS.index("unstable"), out)
    ceiling = (np.asarray(active) >= side_constraint(n, "ceiling", 0)).any(axis=1)
    return np.where(ceiling, VERTEX_KINDS.index("ceiling"), out).astype(np.int8)


def make_vertex(geom, x, active, gaps, jac):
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


def degenerate_reason(gaps, rows) -> str:
    """Why a converged point on ``rows`` is no vertex: the further gaps within ``GAP_TOL``, or a
    singular Jacobian."""
    near = [int(k) for k in np.flatnonzero(gaps < GAP_TOL) if k not in rows]
    return f"also within {GAP_TOL:g}: {near}" if near else "singular Jacobian at the vertex"


def newton(geom, x, rows, max_iter):
    """Newton's method for ``g[rows] = 0`` with ``2n`` rows; (x, gaps, jac), or None.

    Seeds and vertices near a packing are solved here, in NumPy; the tracer solves the vertex
    at an edge's end with :func:`._projection.correct`, the same iteration on the tracer's own
    LU. The two round differently, so solving seeds with the tracer's would change the last
    bits of every seed and, through the edges traced from them, of every explored vertex.
    """
    x = x.copy()
    for _ in range(max_iter):
        gaps, jac = geom.evaluate(x)
        residual = gaps[rows]
        if np.abs(residual).max() < NEWTON_TOL:
            return x, gaps, jac
        try:
            dx = np.linalg.solve(jac[rows], residual)
        except np.linalg.LinAlgError:
            return None
        norm = np.linalg.norm(dx)
        if not np.isfinite(norm):
            return None
        x -= dx if norm < 0.5 else dx * (0.5 / norm)
    return None


def vertex_from_positions(scene, positions, active, ceiling: float | None = None):
    """Newton-solve ``g_A = 0`` from approximate positions; the Vertex, or None if that fails.

    Fails (None) when Newton does not converge, the Jacobian is singular, a constraint outside
    ``active`` is violated or within :data:`GAP_TOL` of contact (degenerate), or ``len(active)``
    is not ``2n``.
    """
    geom = geometry(scene, ceiling)
    rows = sorted(int(k) for k in active)
    if len(set(rows)) != 2 * scene.n:
        return None
    solved = newton(geom, np.asarray(positions, dtype=float).ravel(), rows, 50)
    return None if solved is None else make_vertex(geom, solved[0], rows, *solved[1:])
