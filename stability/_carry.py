"""From hard-disk vertices to soft MS packings, and escape moves out of a soft state.

A hard-disk MS vertex (gaps exactly zero, positive contact forces) is the gamma -> 0 limit of a
soft MS packing: at a small gamma each contact overlaps by about its hard force times gamma. To
find the soft packing at the scene's gamma the vertex is relaxed there (:func:`soften`); the
result is then judged by :func:`~mspackings.stability.analyze` exactly as a sampled packing is,
so a vertex whose state does not survive to the scene's gamma (the soft disks rearrange) lands
in whatever state the relaxation reaches, and a vertex that leads to no MS packing is recorded
as such.

States that exist only for soft disks have no hard vertex. :func:`escape_moves` looks for them
next to known soft states: the packing is displaced along its softest modes (the lowest
eigenvectors of the dynamical matrix over the non-rattlers), both ways and at a few amplitudes,
and relaxed by the damped dynamics, as a trial is.
"""

from __future__ import annotations

import itertools

import numpy as np

from mspackings.enumerate import (Relaxed, Scene, minimize, pair_compliance, relax,
                                  symmetric_eigen, wall_compliance)
from mspackings.enumerate.hard import RANK_TOL, constraint_labels, constraints

from ._analysis import _sub, analyze, dynamical_matrix

__all__ = ["soften", "degenerate_bases", "escape_moves", "ESCAPE_MODES", "ESCAPE_AMPLITUDES"]

#: Softest modes an escape move follows, and the largest disk displacements (sigma_s) it tries.
ESCAPE_MODES = 6
ESCAPE_AMPLITUDES = (0.1, 0.3, 0.5)


def soften(scene: Scene, positions, active=None, forces=None) -> Relaxed:
    """Relax a hard-disk packing (e.g. an MS vertex) at the scene's gamma.

    With the vertex's ``active`` constraints and hard-limit ``forces`` (in m_s g), the start is
    first moved to the first-order soft packing: each active contact overlaps by its force at the
    scene's gravity over its stiffness (``gamma f sigma_ij^2 / eps`` for a pair, ``gamma f a_i^2
    / eps_w`` for a wall), reached by solving ``J_A dx = -overlap`` (``J_A`` is non-singular at a
    vertex). Newton on the contact network then converges from there, to the soft packing that
    continues the vertex to the scene's gamma. (Relaxing from the hard positions themselves is not
    safe: there every active gap is zero, the contact network is undefined, and the relaxation
    can end in another state; at N = 7 it did for 23 states that sampling then found.) Without
    them (a degenerate point, more than ``2n`` gaps at zero) the forces are a non-negative least-
    squares balance of gravity over the zero gaps and the first-order step is a least-squares
    one; where no balance exists the relaxation starts at ``positions``.

    Parameters
    ----------
    scene : Scene
        The soft scene (its gamma, stiffness and threshold).
    positions : array_like
        (n, 2) the hard-disk packing: no overlap, contacts at zero gap.
    active : sequence of int, optional
        The ``2n`` active constraints (numbered as :func:`mspackings.enumerate.hard.constraint_labels`).
    forces : array_like, optional
        Their hard-limit forces (:func:`mspackings.enumerate.hard.vertex_forces`).

    Returns
    -------
    Relaxed
        The packing :func:`mspackings.enumerate.minimize` reaches (Newton on the contact
        network, else the damped dynamics from rest).
    """
    pos = np.array(positions, dtype=np.float64)
    gaps, jac = constraints(scene, pos)
    if active is None:
        active, forces = _degenerate_forces(scene, gaps, jac)
    if active is not None:
        active = [int(k) for k in active]
        labels = constraint_labels(scene.n)
        radius = 0.5 * scene.diameters
        compliance = np.array([
            pair_compliance(0.5 * (scene.diameters[labels[k][1]] + scene.diameters[labels[k][2]]))
            if labels[k][0] == "pair" else wall_compliance(radius[labels[k][1]], scene.wall_energy)
            for k in active])
        overlap = scene.gravity * np.asarray(forces, dtype=np.float64) * compliance
        # square and non-singular at a vertex; least squares at a degenerate point
        step = np.linalg.lstsq(jac[active], -overlap - gaps[active], rcond=None)[0]
        pos = pos + step.reshape(-1, 2)
    return minimize(scene, pos)


#: A constraint within this gap of contact takes part in a degenerate point's force balance.
DEGENERATE_GAP = 1e-7


def _degenerate_forces(scene, gaps, jac):
    """(active, forces >= 0) balancing gravity at a point where more than 2n gaps are zero, by
    non-negative least squares; (None, None) when no such balance exists (to 1e-8)."""
    from scipy.optimize import nnls

    n_pairs = scene.n * (scene.n - 1) // 2
    active = [k for k in np.flatnonzero(np.abs(gaps) < DEGENERATE_GAP) if k < n_pairs + 3 * scene.n]
    if not active:
        return None, None
    grad = np.zeros(2 * scene.n)
    grad[1::2] = scene.masses
    forces, residual = nnls(jac[active].T, grad)
    if residual > 1e-8 * np.linalg.norm(grad):
        return None, None
    return active, forces


def degenerate_bases(scene: Scene, positions) -> list:
    """Every basis of a degenerate point: each ``2n`` of its zero gaps with independent gradients,
    with the forces that balance gravity on them (of any sign, as a vertex's).

    At a point where more than ``2n`` constraints are at zero the hard limit does not say which
    of them carry the weight; each independent choice is a vertex of its own that coincides with
    the others, and :func:`soften` carries each to the soft packing it continues.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) the degenerate point (gaps within ``DEGENERATE_GAP`` of zero count).

    Returns
    -------
    list of (list of int, ndarray)
        (active constraints, their forces) for every basis, in lexicographic order.
    """
    pos = np.array(positions, dtype=np.float64)
    gaps, jac = constraints(scene, pos)
    n_pairs = scene.n * (scene.n - 1) // 2
    zero = [int(k) for k in np.flatnonzero(np.abs(gaps) < DEGENERATE_GAP)
            if k < n_pairs + 3 * scene.n]
    grad = np.zeros(2 * scene.n)
    grad[1::2] = scene.masses
    out = []
    for subset in itertools.combinations(zero, 2 * scene.n):
        rows = jac[list(subset)]
        sv = np.linalg.svd(rows, compute_uv=False)
        if sv[-1] < RANK_TOL * sv[0]:  # the walk's rank test
            continue
        out.append((list(subset), np.linalg.solve(rows.T, grad)))
    return out


def escape_moves(scene: Scene, positions, modes: int = ESCAPE_MODES,
                 amplitudes=ESCAPE_AMPLITUDES) -> list:
    """Relax a soft MS packing displaced along each of its softest modes, both ways.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) an MS packing of ``scene``.
    modes : int
        How many of the lowest modes of D over the non-rattlers to follow.
    amplitudes : sequence of float
        Largest disk displacement of a move, in sigma_s; disks are kept inside the walls and
        above the floor.

    Returns
    -------
    list of Relaxed
        ``2 * modes * len(amplitudes)`` relaxations (fewer if there are fewer modes), in the
        order mode, amplitude, sign (+ then -); an empty list when the packing is not MS.
    """
    pos = np.array(positions, dtype=np.float64)
    analysis = analyze(scene, pos)
    if not analysis.stable:
        return []
    keep = ~analysis.rattlers
    dmat = _sub(dynamical_matrix(scene, pos, rattlers=analysis.rattlers), keep)
    _, vectors = symmetric_eigen(dmat)
    mass = np.repeat(scene.masses[keep], 2)
    radius = 0.5 * scene.diameters
    out = []
    first = scene.cell.zero_modes  # the boundary's trivial modes move nothing that matters
    for m in range(first, min(first + int(modes), vectors.shape[1])):
        shape = np.zeros_like(pos)
        shape[keep] = (vectors[:, m] / np.sqrt(mass)).reshape(-1, 2)
        shape /= np.abs(shape).max()
        for amplitude in amplitudes:
            for sign in (1.0, -1.0):
                moved = scene.cell.confine(pos + sign * float(amplitude) * shape, radius)
                out.append(relax(scene, moved))
    return out
