"""The disk model's force field, compiled: forces, energy, Hessian, overlaps, contacts.

Pure functions over arrays. The scene's *structure* (its boundary's key ``geometry``, and
whether walls, gravity and damping are present) is passed as an integer and three booleans that
:func:`._kernels.kernels` freezes into compile-time literals: each structure gets its own
machine code, and a kernel without walls carries no wall terms, while every numeric parameter
travels at run time in one :class:`~._model.Params` bundle (``Scene.params``), so a sweep over
gamma compiles nothing new. No fastmath, no parallel reductions and no LAPACK (the
eigenproblems are :mod:`._eigen`'s): a trial's bits follow from IEEE double arithmetic alone
(docs/model.md, *Reproducibility*).

Model (docs/model.md, *Interactions*): the pair and wall laws are those of :mod:`._model`, the
geometry (displacements, wall gaps and normals) the scene's boundary's, through the compiled
dispatch of :mod:`._boundary` (the literal ``geometry`` key picks the boundary's compiled
functions, ``p.cell`` holds its numbers); gravity -m_i g y; contact damping
-b (v_ij . n) n and -b (v_i . n) n. Forces are accumulated disk by disk, each disk's pairs
``j > i`` first and its walls after them.
"""

from __future__ import annotations

import math

import numpy as np

from ._boundary import displacement, wall_gaps, wall_normals
from ._jit import jit, jit_borrowing, jit_inline
from ._model import (pair_energy, pair_force, pair_push, pair_stiffness, pair_stress,
                     pair_touches, wall_energy, wall_force, wall_stiffness)

#: Zero tolerance lambda_0 = max(ZERO_TOLERANCE_GAMMA gamma, ZERO_TOLERANCE_EPS eps_mach lambda_max).
ZERO_TOLERANCE_GAMMA = 1e-3
ZERO_TOLERANCE_EPS = 1e3
EPS = float(np.finfo(np.float64).eps)


@jit_borrowing
def _forces(pos, vel, p, fc, ft, floor_y, floor_v, geometry, walls, gravity, damping):
    """Conservative forces into ``fc``, conservative plus damping into ``ft``; max |fc|^2.

    The floor lies at ``y = floor_y`` and moves at ``floor_v`` (0 and 0 but for the vibrated
    protocol; ``y - 0.0`` and ``v - 0.0`` are exact, so a still floor changes no bit).
    """
    diam, mass, b = p.diam, p.mass, p.b
    n = pos.shape[0]
    for i in range(n):
        fc[i, 0] = 0.0
        fc[i, 1] = -mass[i] * p.g if gravity else 0.0
        ft[i, 0] = 0.0
        ft[i, 1] = 0.0
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx, dy = displacement(geometry, p.cell, xi, yi, pos[j, 0], pos[j, 1])
            r2 = dx * dx + dy * dy
            if pair_touches(r2, s):
                push, inv_r = pair_push(r2, s)
                fx = push * dx
                fy = push * dy
                fc[i, 0] += fx
                fc[i, 1] += fy
                fc[j, 0] -= fx
                fc[j, 1] -= fy
                if damping:
                    # b (v_ij . n) n = b (v_ij . d) d / r^2, d = x_i - x_j
                    vn = b * ((vel[i, 0] - vel[j, 0]) * dx + (vel[i, 1] - vel[j, 1]) * dy) * (
                        inv_r * inv_r)
                    ft[i, 0] -= vn * dx
                    ft[i, 1] -= vn * dy
                    ft[j, 0] += vn * dx
                    ft[j, 1] += vn * dy
        if walls:
            # sign * f is exact (sign is +1 or -1) and v - 0.0 is v: the walled cell's bits
            for h, (axis, sign, moves) in zip(wall_gaps(geometry, p.cell, xi, yi, floor_y),
                                              wall_normals(geometry, p.cell)):
                if h < ai:
                    fc[i, axis] += sign * wall_force(h, ai, p.eps_w)
                    if damping:
                        ft[i, axis] -= b * (vel[i, axis] - (floor_v if moves else 0.0))
    worst = 0.0
    for i in range(n):
        f2 = fc[i, 0] * fc[i, 0] + fc[i, 1] * fc[i, 1]
        if f2 > worst:
            worst = f2
        ft[i, 0] += fc[i, 0]
        ft[i, 1] += fc[i, 1]
    return worst


@jit
def _conservative_forces(pos, p, fc, geometry, walls, gravity, damping):
    """Forces of springs, walls and gravity into ``fc``; returns max |fc|^2.

    Damping never enters ``fc``: the force kernel's damping terms (of velocities ``pos``, where
    the scene has damping) land in a scratch array, so that one compiled force kernel serves
    the integrator and this.
    """
    ft = np.empty_like(fc)
    return _forces(pos, pos, p, fc, ft, 0.0, 0.0, geometry, walls, gravity, damping)


@jit_borrowing
def _potential_energy(pos, p, floor_y, geometry, walls, gravity, damping):
    """Energy of springs, walls and gravity (zero of gravity at y = 0; floor at ``floor_y``)."""
    diam = p.diam
    n = pos.shape[0]
    e = 0.0
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ai = 0.5 * diam[i]
        if gravity:
            e += p.mass[i] * p.g * yi
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx, dy = displacement(geometry, p.cell, xi, yi, pos[j, 0], pos[j, 1])
            r2 = dx * dx + dy * dy
            if pair_touches(r2, s):
                e += pair_energy(math.sqrt(r2), s)
        if walls:
            for h in wall_gaps(geometry, p.cell, xi, yi, floor_y):
                if h < ai:
                    e += wall_energy(h, ai, p.eps_w)
    return e


@jit_borrowing
def _hessian(pos, p, min_force, keep, out, geometry, walls, gravity, damping):
    """Hessian (2n, 2n) of pair and wall energy over contacts whose force exceeds min_force.

    Contacts of disks with ``keep[i]`` False are left out (rattlers removed).
    """
    diam = p.diam
    n = pos.shape[0]
    out[:, :] = 0.0
    for i in range(n):
        if not keep[i]:
            continue
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            if not keep[j]:
                continue
            s = ai + 0.5 * diam[j]
            dx, dy = displacement(geometry, p.cell, pos[i, 0], pos[i, 1], pos[j, 0], pos[j, 1])
            r2 = dx * dx + dy * dy
            if not pair_touches(r2, s):
                continue
            r = math.sqrt(r2)
            f = pair_force(r, s)
            if f <= min_force:
                continue
            nx = dx / r
            ny = dy / r
            kn = pair_stiffness(s)
            kt = pair_stress(f, r)  # V'(r)/r: the stress term, a negative transverse stiffness
            kxx = kn * nx * nx + kt * (1.0 - nx * nx)
            kyy = kn * ny * ny + kt * (1.0 - ny * ny)
            kxy = (kn - kt) * nx * ny
            a = 2 * i
            c = 2 * j
            out[a, a] += kxx
            out[a + 1, a + 1] += kyy
            out[a, a + 1] += kxy
            out[a + 1, a] += kxy
            out[c, c] += kxx
            out[c + 1, c + 1] += kyy
            out[c, c + 1] += kxy
            out[c + 1, c] += kxy
            out[a, c] -= kxx
            out[a + 1, c + 1] -= kyy
            out[a, c + 1] -= kxy
            out[a + 1, c] -= kxy
            out[c, a] -= kxx
            out[c + 1, a + 1] -= kyy
            out[c, a + 1] -= kxy
            out[c + 1, a] -= kxy
        if walls:
            kw = wall_stiffness(ai, p.eps_w)
            for h, (axis, _, _) in zip(wall_gaps(geometry, p.cell, pos[i, 0], pos[i, 1], 0.0),
                                       wall_normals(geometry, p.cell)):
                if h < ai and wall_force(h, ai, p.eps_w) > min_force:
                    out[2 * i + axis, 2 * i + axis] += kw


@jit_borrowing
def _overlaps(pos, p, pairs, wall, geometry, walls, gravity, damping):
    """Geometric overlaps: pairs (n, n) and wall (n, walls) as booleans (walls in the order of
    the boundary's ``walls``)."""
    diam = p.diam
    n = pos.shape[0]
    for i in range(n):
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx, dy = displacement(geometry, p.cell, pos[i, 0], pos[i, 1], pos[j, 0], pos[j, 1])
            pairs[i, j] = pair_touches(dx * dx + dy * dy, s)
        if walls:
            w = 0
            for h in wall_gaps(geometry, p.cell, pos[i, 0], pos[i, 1], 0.0):
                wall[i, w] = h < ai
                w += 1


@jit
def _contact_list(pos, p, min_force, geometry, walls, gravity, damping):
    """Contacts whose normal force exceeds min_force.

    Returns pairs (P, 2), their forces (P,), wall contacts (W, 2) as (disk, wall index of the
    boundary's ``walls``: 0 left, 1 right, 2 bottom in the walled cell) and their forces (W,).
    """
    diam, eps_w = p.diam, p.eps_w
    n = pos.shape[0]
    pairs = np.empty((n * (n - 1) // 2, 2), dtype=np.int64)
    pair_f = np.empty(n * (n - 1) // 2)
    n_walls = len(wall_normals(geometry, p.cell)) if walls else 0
    wall = np.empty((n_walls * n, 2), dtype=np.int64)
    wall_f = np.empty(n_walls * n)
    n_pairs = 0
    w = 0
    for i in range(n):
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx, dy = displacement(geometry, p.cell, pos[i, 0], pos[i, 1], pos[j, 0], pos[j, 1])
            r2 = dx * dx + dy * dy
            if pair_touches(r2, s):
                f = pair_force(math.sqrt(r2), s)
                if f > min_force:
                    pairs[n_pairs, 0] = i
                    pairs[n_pairs, 1] = j
                    pair_f[n_pairs] = f
                    n_pairs += 1
        if walls:
            k = -1
            for h in wall_gaps(geometry, p.cell, pos[i, 0], pos[i, 1], 0.0):
                k += 1
                if h < ai:
                    f = wall_force(h, ai, eps_w)
                    if f > min_force:
                        wall[w, 0] = i
                        wall[w, 1] = k
                        wall_f[w] = f
                        w += 1
    return pairs[:n_pairs].copy(), pair_f[:n_pairs].copy(), wall[:w].copy(), wall_f[:w].copy()


@jit
def zero_tolerance(gamma, lambda_max):
    """the model's (docs/model.md) zero tolerance lambda_0 = max(1e-3 gamma, 1e3 eps_mach lambda_max).

    Never the spectral tolerance 1e-6, which exceeds 2 gamma for gamma < 5e-7.
    """
    return max(ZERO_TOLERANCE_GAMMA * gamma, ZERO_TOLERANCE_EPS * EPS * lambda_max)


@jit_inline
def _mass_weighted_hessian(pos, p, geometry, walls, gravity, damping):
    """D = M^(-1/2) H M^(-1/2) (2n, 2n) over all overlaps (the network Newton works on)."""
    mass = p.mass
    n = pos.shape[0]
    hess = np.empty((2 * n, 2 * n))
    keep = np.ones(n, dtype=np.bool_)
    _hessian(pos, p, 0.0, keep, hess, geometry, walls, gravity, damping)
    for a in range(2 * n):
        for c in range(2 * n):
            hess[a, c] /= math.sqrt(mass[a // 2] * mass[c // 2])
    return hess
