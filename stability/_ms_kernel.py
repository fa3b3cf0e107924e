"""The MS test of docs/model.md, compiled: one packing, or a batch in one call.

The kernels are specialised on the scene's structure as :mod:`mspackings.enumerate`'s are
(:func:`ms_kernels` freezes the boundary's key, its translations and the walls, gravity and
damping flags into compile-time literals) and build on its compiled force field
(:mod:`mspackings.enumerate.compiled`). ``tests/naive/stability.py`` does the same test in
NumPy, round by round, and is the reference the tests hold these kernels to.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np

from mspackings.enumerate import jit
from mspackings.enumerate.compiled import (conservative_forces, contact_list, hessian, jit_inline,
                                           symmetric_eigen, zero_tolerance)

#: Outcomes of :func:`_stability`: MS, and why not (as reasons in :mod:`._analysis`).
MS, NOT_BALANCED, NEGATIVE, ZERO_MODE, NO_DISK = 0, 1, 2, 3, 4


@jit_inline
def _translation_weights(pairs, active, mass, translations, out):
    """``out[i]``: disk i's weight in the boundary's trivial zero modes, rigid shifts along the
    axes of the bit mask ``translations`` (bit 0 x, bit 1 y), of the heaviest cluster of two
    or more active disks joined by pair contacts (the backbone's frame: a rattler is what
    moves against the rest, and a lone disk is no backbone however heavy; docs/model.md,
    *Rattlers*). Per axis that is ``(sqrt(m_i / M))^2`` for a disk of the cluster (M its mass)
    and 0 elsewhere; all 0 when no two active disks touch. Clusters are taken in the order of
    their lowest disk, the first of equal masses kept.
    """
    n = active.shape[0]
    root = np.arange(n)
    for q in range(pairs.shape[0]):
        a = pairs[q, 0]
        b = pairs[q, 1]
        if active[a] and active[b]:
            while root[a] != a:
                a = root[a]
            while root[b] != b:
                b = root[b]
            if a != b:
                root[max(a, b)] = min(a, b)  # the root of a cluster is its lowest disk
    cluster_mass = np.zeros(n)
    size = np.zeros(n, dtype=np.int64)
    for i in range(n):
        r = i
        while root[r] != r:
            r = root[r]
        root[i] = r
        if active[i]:
            cluster_mass[r] += mass[i]
            size[r] += 1
    heaviest = -1
    for i in range(n):
        if active[i] and root[i] == i and size[i] >= 2 and (
                heaviest < 0 or cluster_mass[i] > cluster_mass[heaviest]):
            heaviest = i
    n_axes = (translations & 1) + ((translations >> 1) & 1)
    for i in range(n):
        out[i] = 0.0
        if heaviest >= 0 and active[i] and root[i] == heaviest:
            out[i] = n_axes * math.sqrt(mass[i] / cluster_mass[heaviest]) ** 2


@jit_inline
def _stability(pos, p, root_mass, gamma, contact_force, force_tolerance, rattler_weight,
               geometry, walls, gravity, damping, translations):
    """The MS test of docs/model.md, compiled.

    Returns (outcome, max |F|, pairs, wall contacts, rattlers (n,), eigenvalues of D over the
    non-rattlers): the contacts are :func:`mspackings.enumerate.compiled.contact_list`'s at ``contact_force``; not
    balanced when the largest net force is not below ``force_tolerance``; a negative eigenvalue
    of D over all disks means not MS; rattlers (fewer than three contacts, walls included, and a
    weight above ``rattler_weight`` in the zero modes, ``|lambda| < lambda_0``) are removed
    round by round with D rebuilt over the rest; MS when the smallest eigenvalue left beyond
    the boundary's trivial zero modes (the rigid shifts of ``translations``, a bit mask, whose
    weight :func:`_translation_weights` takes out of the rattler rule) is above lambda_0.
    ``root_mass`` is ``m_i^(-1/2)`` per coordinate, D = H * outer(root_mass, root_mass).
    """
    n = pos.shape[0]
    fc = np.empty((n, 2))
    worst = math.sqrt(conservative_forces(pos, p, fc, geometry, walls, gravity, damping))
    pairs, _, wall, _ = contact_list(pos, p, contact_force, geometry, walls, gravity, damping)
    rattler = np.zeros(n, dtype=np.bool_)
    if not worst < force_tolerance:
        return NOT_BALANCED, worst, pairs, wall, rattler, np.zeros(0)
    hess = np.empty((2 * n, 2 * n))
    count = np.zeros(n, dtype=np.int64)
    trivial = np.zeros(n)
    n_trivial = (translations & 1) + ((translations >> 1) & 1)
    lam = np.zeros(0)
    for _ in range(n + 1):
        active = np.empty(n, dtype=np.bool_)
        m = 0
        for i in range(n):
            active[i] = not rattler[i]
            m += active[i]
        if m == 0:
            return NO_DISK, worst, pairs, wall, rattler, np.zeros(0)
        hessian(pos, p, contact_force, active, hess, geometry, walls, gravity, damping)
        rows = np.empty(2 * m, dtype=np.int64)
        k = 0
        for i in range(n):
            if active[i]:
                rows[k] = 2 * i
                rows[k + 1] = 2 * i + 1
                k += 2
        dmat = np.empty((2 * m, 2 * m))
        for a in range(2 * m):
            for c in range(2 * m):
                dmat[a, c] = hess[rows[a], rows[c]] * (root_mass[rows[a]] * root_mass[rows[c]])
        lam, vec = symmetric_eigen(dmat)
        lam0 = zero_tolerance(gamma, max(abs(lam[0]), abs(lam[-1])))
        if m == n and lam[0] < -lam0:
            return NEGATIVE, worst, pairs, wall, rattler, np.zeros(0)
        count[:] = 0
        for q in range(pairs.shape[0]):
            if active[pairs[q, 0]] and active[pairs[q, 1]]:
                count[pairs[q, 0]] += 1
                count[pairs[q, 1]] += 1
        for q in range(wall.shape[0]):
            count[wall[q, 0]] += 1
        if translations:
            _translation_weights(pairs, active, p.mass, translations, trivial)
        new = False
        for k in range(m):
            i = rows[2 * k] // 2
            if count[i] >= 3:
                continue
            weight_x = 0.0
            weight_y = 0.0
            for z in range(2 * m):
                if abs(lam[z]) < lam0:
                    weight_x += vec[2 * k, z] ** 2
                    weight_y += vec[2 * k + 1, z] ** 2
            if weight_x + weight_y - trivial[i] > rattler_weight:
                rattler[i] = True
                new = True
        if not new:
            break
    lam0 = zero_tolerance(gamma, max(abs(lam[0]), abs(lam[-1])))
    if lam[0] < -lam0:
        return NEGATIVE, worst, pairs, wall, rattler, lam
    if lam.shape[0] <= n_trivial or lam[n_trivial] <= lam0:
        return ZERO_MODE, worst, pairs, wall, rattler, lam
    return MS, worst, pairs, wall, rattler, lam


@jit_inline
def _stability_batch(positions, use, p, root_mass, gamma, contact_force, force_tolerance,
                     rattler_weight, outcome, max_force, rattlers, eigenvalues, pair_start, pairs,
                     wall_start, wall, geometry, walls, gravity, damping, translations):
    """:func:`_stability` of every row ``b`` of ``positions`` (B, n, 2) with ``use[b]``, into
    the row's ``outcome``, ``max_force``, ``rattlers`` and ``eigenvalues`` (left as they are
    beyond the spectrum's length, and in unused rows). The contacts of row b are
    ``pairs[pair_start[b]:pair_start[b + 1]]`` and ``wall[wall_start[b]:wall_start[b + 1]]``
    (``pairs`` and ``wall`` hold room for every pair and wall of every row); returns the
    number of pair and of wall contacts written."""
    n_pairs = 0
    n_wall = 0
    for b in range(positions.shape[0]):
        pair_start[b] = n_pairs
        wall_start[b] = n_wall
        if not use[b]:
            continue
        code, worst, pp, ww, rattler, lam = _stability(
            positions[b], p, root_mass, gamma, contact_force, force_tolerance, rattler_weight,
            geometry, walls, gravity, damping, translations)
        outcome[b] = code
        max_force[b] = worst
        # element by element: a slice assignment compiles numba's formatted shape error
        for i in range(rattler.shape[0]):
            rattlers[b, i] = rattler[i]
        for k in range(lam.shape[0]):
            eigenvalues[b, k] = lam[k]
        for q in range(pp.shape[0]):
            pairs[n_pairs, 0] = pp[q, 0]
            pairs[n_pairs, 1] = pp[q, 1]
            n_pairs += 1
        for q in range(ww.shape[0]):
            wall[n_wall, 0] = ww[q, 0]
            wall[n_wall, 1] = ww[q, 1]
            n_wall += 1
    pair_start[positions.shape[0]] = n_pairs
    wall_start[positions.shape[0]] = n_wall
    return n_pairs, n_wall


@functools.cache
def ms_kernels(geometry: int, walls: bool, gravity: bool, damping: bool,
               translations: int = 0) -> SimpleNamespace:
    """The compiled MS test of one scene structure: ``stability(pos, p, root_mass, gamma,
    contact_force, force_tolerance, rattler_weight)`` (:func:`_stability`) and
    ``stability_batch(positions, use, p, root_mass, gamma, contact_force, force_tolerance,
    rattler_weight, outcome, max_force, rattlers, eigenvalues, pair_start, pairs, wall_start,
    wall)`` (:func:`_stability_batch`), the structure frozen in as compile-time literals
    (``translations``: the boundary's translation axes as a bit mask, bit 0 x and bit 1 y)."""
    K, W, G, D, T = int(geometry), bool(walls), bool(gravity), bool(damping), int(translations)

    @jit
    def stability(pos, p, root_mass, gamma, contact_force, force_tolerance, rattler_weight):
        return _stability(pos, p, root_mass, gamma, contact_force, force_tolerance,
                          rattler_weight, K, W, G, D, T)

    @jit
    def stability_batch(positions, use, p, root_mass, gamma, contact_force, force_tolerance,
                        rattler_weight, outcome, max_force, rattlers, eigenvalues, pair_start,
                        pairs, wall_start, wall):
        return _stability_batch(positions, use, p, root_mass, gamma, contact_force,
                                force_tolerance, rattler_weight, outcome, max_force, rattlers,
                                eigenvalues, pair_start, pairs, wall_start, wall, K, W, G, D, T)

    return SimpleNamespace(stability=stability, stability_batch=stability_batch)


def ms_kernels_for(scene) -> SimpleNamespace:
    """:func:`ms_kernels` of a scene's structure."""
    return ms_kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity,
                      scene.damping > 0.0, sum(1 << axis for axis in scene.cell.translations))
