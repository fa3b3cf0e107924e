"""Compiled kernels of the disk model: forces, energy, Hessian, Newton polish, damped dynamics.

Pure functions over arrays. The scene's *structure* (its boundary's key ``geometry``, and
whether walls, gravity and damping are present) is passed as an integer and three booleans that
:func:`kernels` freezes into compile-time literals: each structure gets its own machine code,
and a kernel without walls carries no wall terms, while every numeric parameter travels at run
time in one :class:`~._model.Params` bundle (``Scene.params``), so a sweep over gamma compiles
nothing new. No fastmath, no parallel reductions and no LAPACK (the eigenproblems are
:mod:`._eigen`'s): a trial's bits follow from IEEE double arithmetic alone (docs/model.md,
*Reproducibility*).

Model (docs/model.md, *Interactions*): the pair and wall laws are those of :mod:`._model`, the
geometry (displacements, wall gaps and normals) the scene's boundary's, through the compiled
dispatch of :mod:`._boundary` (the literal ``geometry`` key picks the boundary's compiled
functions, ``p.cell`` holds its numbers); gravity -m_i g y; contact damping
-b (v_ij . n) n and -b (v_i . n) n. Forces are accumulated disk by disk, each disk's pairs
``j > i`` first and its walls after them.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np

from ._boundary import displacement, wall_gaps, wall_normals
from ._eigen import symmetric_eigen, symmetric_eigenvalues
from ._jit import jit, jit_borrowing
from ._model import (pair_energy, pair_force, pair_push, pair_stiffness, pair_stress,
                     pair_touches, wall_energy, wall_force, wall_stiffness)
from ._start import _sample
from ._stream import stream_for

CONVERGED, BUDGET, BLOWUP = 0, 1, 2
#: Zero tolerance lambda_0 = max(ZERO_TOLERANCE_GAMMA gamma, ZERO_TOLERANCE_EPS eps_mach lambda_max).
ZERO_TOLERANCE_GAMMA = 1e-3
ZERO_TOLERANCE_EPS = 1e3
EPS = float(np.finfo(np.float64).eps)
#: Steps between two energy checks of the integrator (blow-up detection).
ENERGY_CHECK_EVERY = 1024
#: Newton's solve leaves out eigenvalues of H below this fraction of the largest (2n eps for
#: n <= 30: the rounding of H's entries, which least squares with rcond = eps also drops).
NEWTON_RCOND = 64.0 * EPS
#: Newton keeps H's eigendecomposition while the largest force falls at least this much a step.
NEWTON_REFRESH = 1e-2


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

    Damping is left out (``damping=False``): it never enters ``fc``.
    """
    ft = np.empty_like(fc)
    return _forces(pos, pos, p, fc, ft, 0.0, 0.0, geometry, walls, gravity, False)


@jit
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


@jit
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


@jit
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


@jit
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


#: Outcomes of :func:`_stability`: MS, and why not (the strings are ``stability.analyze``'s).
MS, NOT_BALANCED, NEGATIVE, ZERO_MODE, NO_DISK = 0, 1, 2, 3, 4


@jit
def _stability(pos, p, root_mass, gamma, contact_force, force_tolerance, rattler_weight,
               geometry, walls, gravity, damping):
    """The MS test of docs/model.md for a boundary without trivial zero modes, compiled.

    Returns (outcome, max |F|, pairs, wall contacts, rattlers (n,), eigenvalues of D over the
    non-rattlers): the contacts are :func:`_contact_list`'s at ``contact_force``; not
    balanced when the largest net force is not below ``force_tolerance``; a negative eigenvalue
    of D over all disks means not MS; rattlers (fewer than three contacts, walls included, and a
    weight above ``rattler_weight`` in the zero modes, ``|lambda| < lambda_0``) are removed
    round by round with D rebuilt over the rest; MS when the smallest eigenvalue left is above
    lambda_0. ``root_mass`` is ``m_i^(-1/2)`` per coordinate, D = H * outer(root_mass, root_mass).
    ``stability.analyze`` does the same in NumPy for boundaries with trivial modes, and is the
    reference the tests hold this kernel to.
    """
    n = pos.shape[0]
    fc = np.empty((n, 2))
    worst = math.sqrt(_conservative_forces(pos, p, fc, geometry, walls, gravity, damping))
    pairs, _, wall, _ = _contact_list(pos, p, contact_force, geometry, walls, gravity, damping)
    rattler = np.zeros(n, dtype=np.bool_)
    if not worst < force_tolerance:
        return NOT_BALANCED, worst, pairs, wall, rattler, np.zeros(0)
    hess = np.empty((2 * n, 2 * n))
    count = np.zeros(n, dtype=np.int64)
    lam = np.zeros(0)
    for _ in range(n + 1):
        active = ~rattler
        m = 0
        for i in range(n):
            m += active[i]
        if m == 0:
            return NO_DISK, worst, pairs, wall, rattler, np.zeros(0)
        _hessian(pos, p, contact_force, active, hess, geometry, walls, gravity, damping)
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
            if weight_x + weight_y > rattler_weight:
                rattler[i] = True
                new = True
        if not new:
            break
    lam0 = zero_tolerance(gamma, max(abs(lam[0]), abs(lam[-1])))
    if lam[0] < -lam0:
        return NEGATIVE, worst, pairs, wall, rattler, lam
    if lam[0] <= lam0:
        return ZERO_MODE, worst, pairs, wall, rattler, lam
    return MS, worst, pairs, wall, rattler, lam


@jit
def _stability_batch(positions, use, p, root_mass, gamma, contact_force, force_tolerance,
                     rattler_weight, outcome, max_force, rattlers, eigenvalues, pair_start, pairs,
                     wall_start, wall, geometry, walls, gravity, damping):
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
            geometry, walls, gravity, damping)
        outcome[b] = code
        max_force[b] = worst
        rattlers[b] = rattler
        eigenvalues[b, :lam.shape[0]] = lam
        pairs[n_pairs:n_pairs + pp.shape[0]] = pp
        n_pairs += pp.shape[0]
        wall[n_wall:n_wall + ww.shape[0]] = ww
        n_wall += ww.shape[0]
    pair_start[positions.shape[0]] = n_pairs
    wall_start[positions.shape[0]] = n_wall
    return n_pairs, n_wall


#: A zero mode is a free slide when its weight outside the sliders' x coordinates is below this.
SLIDE_WEIGHT = 1e-12


@jit
def _basin(target, p, geometry, walls, gravity, damping):
    """What :func:`_settles` needs of a balanced point ``target``, computed once per point.

    Returns (saddle, lam, vec, lam0, size, root_stiff, root_free, sliding, room, reach):
    whether some eigenvalue of the mass-weighted Hessian D is below minus the zero tolerance
    ``lam0`` (a saddle: no basin to settle in), the eigenpairs of D, and for every gap and
    overlap of the network (each pair ``i < j``, then each wall of each disk) its size ``|g|``
    at ``target``, the square roots of ``sum_k a_k^2 / lambda_k`` over the stiff modes and of
    ``sum_k a_k^2`` over the zero modes (``a_k`` the component of its mass-weighted gradient
    along mode k), and whether a free slider may close it. A *slider* touches no disk and only
    walls whose normal is vertical (a disk on the frictionless floor): its x is free. When every
    zero mode lies on the sliders' x coordinates, ``room`` is the least slack a slider has along
    x before it touches anything (infinite if nothing is in its way) and ``reach`` the longest
    contact distance of a slider (``s_ij``, or ``a_i / sqrt(eps_w)`` for a wall); otherwise
    ``room`` is -1.
    """
    mass, diam = p.mass, p.diam
    n = target.shape[0]
    lam, vec = symmetric_eigen(_mass_weighted_hessian(target, p, geometry, walls, gravity, damping))
    lam0 = zero_tolerance(p.g, max(abs(lam[0]), abs(lam[-1])))
    n_walls = len(wall_normals(geometry, p.cell)) if walls else 0
    m = n * (n - 1) // 2 + n * n_walls
    size = np.empty(m)
    root_stiff = np.empty(m)
    root_free = np.empty(m)
    sliding = np.zeros(m, dtype=np.bool_)
    slider = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        ai = 0.5 * diam[i]
        touches_disk = False
        for j in range(n):
            if j != i:
                dx, dy = displacement(geometry, p.cell, target[i, 0], target[i, 1], target[j, 0],
                                      target[j, 1])
                touches_disk |= pair_touches(dx * dx + dy * dy, ai + 0.5 * diam[j])
        floor = side = False
        if walls:
            for h, (axis, _, _) in zip(wall_gaps(geometry, p.cell, target[i, 0], target[i, 1],
                                                 0.0), wall_normals(geometry, p.cell)):
                if h < ai:
                    floor |= axis == 1
                    side |= axis == 0
        slider[i] = floor and not side and not touches_disk
    g = 0
    for i in range(n):
        ai = 0.5 * diam[i]
        wi = 1.0 / math.sqrt(mass[i])
        for j in range(i + 1, n):
            dx, dy = displacement(geometry, p.cell, target[i, 0], target[i, 1], target[j, 0],
                                  target[j, 1])
            r = math.sqrt(dx * dx + dy * dy)
            nx = dx / r
            ny = dy / r
            wj = 1.0 / math.sqrt(mass[j])
            stiff = 0.0
            free = 0.0
            for k in range(2 * n):
                ak = nx * (vec[2 * i, k] * wi - vec[2 * j, k] * wj) + \
                    ny * (vec[2 * i + 1, k] * wi - vec[2 * j + 1, k] * wj)
                if lam[k] <= lam0:
                    free += ak * ak
                else:
                    stiff += ak * ak / lam[k]
            size[g] = abs(r - ai - 0.5 * diam[j])
            root_stiff[g] = math.sqrt(stiff)
            root_free[g] = math.sqrt(free)
            sliding[g] = slider[i] or slider[j]
            g += 1
        if walls:
            for h, (axis, sign, _) in zip(wall_gaps(geometry, p.cell, target[i, 0], target[i, 1],
                                                    0.0), wall_normals(geometry, p.cell)):
                stiff = 0.0
                free = 0.0
                for k in range(2 * n):
                    ak = sign * vec[2 * i + axis, k] * wi
                    if lam[k] <= lam0:
                        free += ak * ak
                    else:
                        stiff += ak * ak / lam[k]
                size[g] = abs(h - ai)
                root_stiff[g] = math.sqrt(stiff)
                root_free[g] = math.sqrt(free)
                sliding[g] = slider[i] and axis == 0
                g += 1
    # the zero modes: free slides of the sliders alone?
    room = np.inf
    reach = 0.0
    for k in range(2 * n):
        if lam[k] <= lam0:
            other = 0.0
            for a in range(2 * n):
                if a % 2 == 1 or not slider[a // 2]:
                    other += vec[a, k] * vec[a, k]
            if not other < SLIDE_WEIGHT:
                room = -1.0
    if room > 0.0:
        for i in range(n):
            if not slider[i]:
                continue
            ai = 0.5 * diam[i]
            left = np.inf
            right = np.inf
            for j in range(n):
                if j == i:
                    continue
                s = ai + 0.5 * diam[j]
                reach = max(reach, s)
                dx, dy = displacement(geometry, p.cell, target[j, 0], target[j, 1], target[i, 0],
                                      target[i, 1])
                if abs(dy) < s:  # in the way of a slide along x
                    clear = abs(dx) - math.sqrt(s * s - dy * dy)
                    if dx > 0.0:
                        right = min(right, clear)
                    else:
                        left = min(left, clear)
            if walls:
                reach = max(reach, ai / math.sqrt(p.eps_w))
                for h, (axis, sign, _) in zip(wall_gaps(geometry, p.cell, target[i, 0],
                                                        target[i, 1], 0.0),
                                              wall_normals(geometry, p.cell)):
                    if axis == 0:
                        if sign > 0.0:
                            left = min(left, h - ai)
                        else:
                            right = min(right, h - ai)
            room = min(room, left + right)
    return (lam[0] < -lam0, lam, vec, lam0, size, root_stiff, root_free, sliding, room, reach)


@jit
def _offsets(pos, target, p, vec, out):
    """``out[k] = v_k . M^(1/2) (pos - target)``: the mass-weighted displacement from
    ``target`` along each mode of D there (what :func:`_settles` and :func:`_heads_to` share)."""
    mass = p.mass
    n = pos.shape[0]
    for k in range(2 * n):
        q = 0.0
        for a in range(2 * n):
            w = math.sqrt(mass[a // 2])
            q += vec[a, k] * w * (pos[a // 2, a % 2] - target[a // 2, a % 2])
        out[k] = q
    return out


@jit
def _settles(offset, vel, p, time_left, lam, vec, lam0, size, root_stiff, root_free,
             sliding, room, reach):
    """Whether damped dynamics from a point at ``offset`` (:func:`_offsets`) from ``target``
    with velocities ``vel`` must end at ``target``, whose basin (:func:`_basin`, not a saddle)
    is given: the bound of :func:`_settles_at`, gap by gap.

    Free slides (every zero mode a slider's x, ``room`` >= 0) are not held against the time
    left. The motion's whole harmonic energy ``E_all`` (stiff modes and slides) bounds every
    gap that no slider closes, since the mechanical energy only decays and a slider's own terms
    (its floor spring and gravity at their minimum, the springs of the disks it runs into) are
    never negative: so the network of everything but the sliders cannot change, and a slider
    keeps its floor. It may run into a disk or a side wall and bounce back (a touch that has no
    force left once every force is below fmax). At rest the others are back at ``target``, so
    it can be held from both sides only if its slack along x there, ``room``, is not positive;
    ``room`` must exceed ``4 reach sqrt(2 E_all)`` (a bound on any overlap it can make, twice),
    that condition with a margin; then it stays a rattler. Where this fails the slides count
    against ``time_left``.
    """
    mass = p.mass
    n = vel.shape[0]
    energy = 0.0
    drift2 = 0.0
    for k in range(2 * n):
        c = 0.0
        for a in range(2 * n):
            c += vec[a, k] * math.sqrt(mass[a // 2]) * vel[a // 2, a % 2]
        q = offset[k]
        if lam[k] <= lam0:
            drift2 += c * c
        else:
            energy += 0.5 * (c * c + lam[k] * q * q)
    if drift2 > 0.0 and room >= 0.0:
        bounce = math.sqrt(2.0 * max(energy + 0.5 * drift2, 0.0))
        held = 4.0 * reach * bounce < room
        for g in range(size.shape[0]):
            if held and not sliding[g] and not 2.0 * bounce * root_stiff[g] < size[g]:
                held = False
        if held:
            return True
    bounce = math.sqrt(2.0 * max(energy, 0.0))
    slide = math.sqrt(drift2) * time_left
    for g in range(size.shape[0]):
        if not 2.0 * (bounce * root_stiff[g] + slide * root_free[g]) < size[g]:
            return False
    return True


#: The cached x* is used only while Newton's step from the present point, in x*'s stiff modes,
#: lands within this fraction of the way to x* (the point is in x*'s Newton basin) ...
HEADING_AGREEMENT = 0.1
#: ... or within this (mass-weighted) distance of it: closer than the 1e-9 at which two
#: packings' positions are called the same.
HEADING_FLOOR = 1e-9


@jit
def _heads_to(offset, force, p, lam, vec, lam0):
    """Whether Newton's step from a point at ``offset`` (:func:`_offsets`) from ``target``,
    with conservative forces ``force``, leads to ``target``: in the stiff modes of D at
    ``target``, with ``q`` the mass-weighted displacement from it (``offset``) and ``y = (v_k . M^(-1/2) F) / lambda_k`` the step, ``|q + y| <= HEADING_AGREEMENT |q|``
    (or ``|q + y| <= HEADING_FLOOR``). Near ``target`` F = -H q to first order and ``q + y``
    is of order ``|q|^2``; near another balanced point of the same network (a second minimum
    on the far side of a saddle) the step leads there and ``|q + y|`` is about ``|q|``."""
    mass = p.mass
    n = force.shape[0]
    miss = 0.0
    way = 0.0
    for k in range(2 * n):
        if lam[k] <= lam0:
            continue
        q = offset[k]
        f = 0.0
        for a in range(2 * n):
            f += vec[a, k] * force[a // 2, a % 2] / math.sqrt(mass[a // 2])
        y = f / lam[k]
        miss += (q + y) * (q + y)
        way += q * q
    return miss <= HEADING_AGREEMENT * HEADING_AGREEMENT * way or miss <= HEADING_FLOOR ** 2


@jit
def _settles_at(pos, vel, target, p, time_left, geometry, walls, gravity, damping):
    """Whether damped dynamics from (pos, vel) must end at ``target`` (Newton's balanced point).

    Not at a saddle (an eigenvalue of D below minus the zero tolerance): there is no basin.

    In the harmonic basin of ``target`` (mass-weighted Hessian D, eigenpairs lambda_k, v_k) the
    motion's energy in the stiff modes, ``E = sum_k (c_k^2 + lambda_k q_k^2) / 2`` with
    ``c_k, q_k`` the mass-weighted velocity and displacement along v_k, only decays. A gap or
    overlap ``g`` of the contact network (every pair, every wall) changes to first order by
    ``a . q`` with ``a`` its gradient in mass-weighted coordinates, ``a_k = a . v_k``; by
    Cauchy-Schwarz over the stiff modes ``|sum_k a_k q_k| <= sqrt(2 E sum_k a_k^2 / lambda_k)``
    at every later time. Motion along zero modes (a rattler sliding on the frictionless floor)
    is not damped: over the ``time_left`` that the step budget still allows it moves ``g`` by at
    most ``sqrt(sum_k a_k^2) |c_0| time_left`` (zero modes only). When for every gap and
    overlap the sum is below its own size at ``target``, the contact network cannot change on
    the way and the dynamics can only settle at ``target``. A safety factor of 2 on the bound
    covers what the harmonic picture leaves out (anharmonic terms of order |u| / r, Verlet's
    shadow energy). For one disk on the floor the bound is the exact amplitude of its bounce
    (``tests/test_engine.py``).

    Built from :func:`_basin` (once per point) and :func:`_settles` (cheap, at every check
    of the integrator).
    """
    basin = _basin(target, p, geometry, walls, gravity, damping)
    if basin[0]:
        return False  # a saddle: no basin to settle in
    offset = _offsets(pos, target, p, basin[2], np.empty(2 * pos.shape[0]))
    return _settles(offset, vel, p, time_left, *basin[1:])


@jit_borrowing
def _same_network(pairs, wall, other_pairs, other_wall):
    """Whether two overlap sets (:func:`_overlaps`' arrays) are the same."""
    for i in range(pairs.shape[0]):
        for j in range(i + 1, pairs.shape[1]):
            if pairs[i, j] != other_pairs[i, j]:
                return False
        for w in range(wall.shape[1]):
            if wall[i, w] != other_wall[i, w]:
                return False
    return True


@jit
def _newton(pos, p, max_iter, minimum_only, geometry, walls, gravity, damping):
    """Newton's method on the current contact network; True and ``pos`` updated on success.

    Success means every net force is below ``p.fmax`` while the set of overlapping pairs and
    wall contacts never changed, *and* the point is a minimum: no eigenvalue of the
    mass-weighted Hessian there is below minus the zero tolerance. Newton's method converges to
    any stationary point of the network's energy; damped dynamics that lingers near an unstable
    balance (a saddle between a state and its mirror image) would otherwise be stopped on the
    saddle, where plain dynamics rolls off into a state. On failure ``pos`` is left as it was.
    ``minimum_only`` False leaves the curvature to the caller (the integrator's
    :func:`_basin` looks at the same spectrum anyway).

    Each iteration takes the minimum-norm solution of ``H dx = F`` (H over all overlaps, its
    eigenvalues below ``NEWTON_RCOND`` times the largest left out, as least squares does: a
    rattler's free directions get no step). H's eigendecomposition is kept from one iteration
    to the next while the largest force falls by ``NEWTON_REFRESH`` or more (a chord step:
    near the solution H changes by parts in 1e4 and each step still gains four digits), and
    computed afresh when the force falls more slowly.
    """
    n = pos.shape[0]
    x = pos.copy()
    fc = np.empty((n, 2))
    hess = np.empty((2 * n, 2 * n))
    step = np.empty(2 * n)
    pairs0 = np.zeros((n, n), dtype=np.bool_)
    n_walls = len(wall_normals(geometry, p.cell))
    wall0 = np.zeros((n, n_walls), dtype=np.bool_)
    pairs = np.zeros((n, n), dtype=np.bool_)
    wall = np.zeros((n, n_walls), dtype=np.bool_)
    keep = np.ones(n, dtype=np.bool_)
    fmax = p.fmax
    _overlaps(x, p, pairs0, wall0, geometry, walls, gravity, damping)
    worst = _conservative_forces(x, p, fc, geometry, walls, gravity, damping)
    lam, vec = np.empty(2 * n), np.empty((2 * n, 2 * n))
    cut = 0.0
    fresh = True
    for _ in range(max_iter):
        if fresh:
            _hessian(x, p, 0.0, keep, hess, geometry, walls, gravity, damping)
            lam, vec = symmetric_eigen(hess)
            cut = NEWTON_RCOND * max(abs(lam[0]), abs(lam[-1]))
        step[:] = 0.0
        for k in range(2 * n):
            if abs(lam[k]) > cut:
                c = 0.0
                for a in range(2 * n):
                    c += vec[a, k] * fc[a // 2, a % 2]
                c /= lam[k]
                for a in range(2 * n):
                    step[a] += c * vec[a, k]
        largest = 0.0
        for a in range(2 * n):
            largest = max(largest, abs(step[a]))
        if not largest <= 0.05:  # also NaN
            return False
        for i in range(n):
            x[i, 0] += step[2 * i]
            x[i, 1] += step[2 * i + 1]
        _overlaps(x, p, pairs, wall, geometry, walls, gravity, damping)
        if not _same_network(pairs, wall, pairs0, wall0):
            return False
        before = worst
        worst = _conservative_forces(x, p, fc, geometry, walls, gravity, damping)
        if worst < fmax * fmax:
            if minimum_only:
                dmat = _mass_weighted_hessian(x, p, geometry, walls, gravity, damping)
                lam = symmetric_eigenvalues(dmat)
                if lam[0] < -zero_tolerance(p.g, max(abs(lam[0]), abs(lam[-1]))):
                    return False
            pos[:, :] = x
            return True
        fresh = not worst <= NEWTON_REFRESH * NEWTON_REFRESH * before
    return False


@jit_borrowing
def _kick_drift(pos, vel, ft, inv_m, dt):
    """Velocity Verlet's opening half kick and drift of every disk, in place."""
    half = 0.5 * dt
    for i in range(pos.shape[0]):
        vel[i, 0] += half * ft[i, 0] * inv_m[i]
        vel[i, 1] += half * ft[i, 1] * inv_m[i]
        pos[i, 0] += dt * vel[i, 0]
        pos[i, 1] += dt * vel[i, 1]


@jit_borrowing
def _kick(vel, ft, inv_m, dt):
    """Velocity Verlet's closing half kick of every disk, in place."""
    half = 0.5 * dt
    for i in range(vel.shape[0]):
        vel[i, 0] += half * ft[i, 0] * inv_m[i]
        vel[i, 1] += half * ft[i, 1] * inv_m[i]


@jit
def _mechanical_energy(pos, vel, p, floor_y, geometry, walls, gravity, damping):
    """Potential plus kinetic energy (floor at ``floor_y``)."""
    e = _potential_energy(pos, p, floor_y, geometry, walls, gravity, damping)
    for i in range(pos.shape[0]):
        e += 0.5 * p.mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
    return e


@jit_borrowing
def _advance(pos, vel, fc, ft, inv_m, p, dt, count, stop_force, geometry, walls, gravity,
             damping):
    """Up to ``count`` velocity Verlet steps in place; stops after the first step whose largest
    conservative force is below ``p.fmax`` or ``stop_force``. Returns (steps, max |F|^2).

    ``ft`` holds the total forces at the start (and at the end); the integrator's hot loop,
    kept apart so that it compiles as tight as the step itself.
    """
    below = max(p.fmax, stop_force)
    worst = np.inf
    for step in range(1, count + 1):
        _kick_drift(pos, vel, ft, inv_m, dt)
        worst = _forces(pos, vel, p, fc, ft, 0.0, 0.0, geometry, walls, gravity, damping)
        _kick(vel, ft, inv_m, dt)
        if worst < below * below:
            return step, worst
    return count, worst


@jit
def _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, check_every, newton_every,
               newton_iter, geometry, walls, gravity, damping):
    """Damped velocity Verlet from (pos, vel) until every conservative force is below p.fmax.

    ``pos`` and ``vel`` are updated in place. Once the largest force is below
    ``newton_force``, every ``check_every`` steps the contact network (the overlap set) is
    looked at. When it is the one whose balanced point x* Newton's method found earlier, x* is
    a minimum, and Newton's step from here still leads to x* (:func:`_heads_to`: not towards
    another balanced point of the same network), the cheap test :func:`_settles` (x*'s basin,
    :func:`_basin`, computed once) decides whether the motion left is too small to change the
    network before it dies out, so that plain dynamics could only end at x*: then the trial
    ends there. Otherwise, when the network was already there at the check before (it has
    lasted ``check_every`` steps), Newton's method (:func:`_newton`) looks for its balanced
    point: at once for a network not yet tried, and ``newton_every`` steps after the last try
    for the same network (after a failure, a saddle, or an x* the motion no longer heads to).
    A saddle x* is never taken. The trajectory up to the step that ends the trial is the plain
    one.
    Returns (status, steps, max |F|^2): status CONVERGED, BUDGET or BLOWUP.
    """
    n = pos.shape[0]
    fc = np.empty((n, 2))
    ft = np.empty((n, 2))
    inv_m = 1.0 / p.mass
    fmax = p.fmax
    worst = _forces(pos, vel, p, fc, ft, 0.0, 0.0, geometry, walls, gravity, damping)
    if worst < fmax * fmax:
        return CONVERGED, 0, worst
    n_walls = len(wall_normals(geometry, p.cell)) if walls else 0
    # the network now, at the check before, at the last Newton try, and of the point x*
    now = (np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls), dtype=np.bool_))
    before = (np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls), dtype=np.bool_))
    tried = (np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls), dtype=np.bool_))
    solved = (np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls), dtype=np.bool_))
    target = np.empty((n, 2))
    offset = np.empty(2 * n)  # from target, along its modes
    have_before = have_tried = have_target = False
    saddle = True
    m = n * (n - 1) // 2 + n * n_walls
    basin = (np.empty(2 * n), np.empty((2 * n, 2 * n)), 0.0, np.empty(m), np.empty(m),
             np.empty(m), np.zeros(m, dtype=np.bool_), 0.0, 0.0)
    last_try = 0
    due = 0  # the first step at which the network may be looked at again
    step = 0
    while step < max_steps:
        # plain steps up to the next event: the budget, an energy check, or (once a look is
        # due) the first step whose largest force is below newton_force
        count = min(max_steps - step, ENERGY_CHECK_EVERY - step % ENERGY_CHECK_EVERY)
        if step + 1 < due:
            done, worst = _advance(pos, vel, fc, ft, inv_m, p, dt, min(count, due - 1 - step),
                                   0.0, geometry, walls, gravity, damping)
        else:
            done, worst = _advance(pos, vel, fc, ft, inv_m, p, dt, count, newton_force,
                                   geometry, walls, gravity, damping)
        step += done
        if worst < fmax * fmax:
            return CONVERGED, step, worst
        if step >= due and worst < newton_force * newton_force:
            due = step + check_every
            _overlaps(pos, p, now[0], now[1], geometry, walls, gravity, damping)
            if have_target and not saddle and _same_network(now[0], now[1], solved[0],
                                                            solved[1]) and \
                    _heads_to(_offsets(pos, target, p, basin[1], offset), fc, p, basin[0],
                              basin[1], basin[2]):
                if _settles(offset, vel, p, (max_steps - step) * dt, *basin):
                    pos[:, :] = target
                    vel[:, :] = 0.0
                    worst = _conservative_forces(pos, p, fc, geometry, walls, gravity, damping)
                    return CONVERGED, step, worst
            elif have_before and _same_network(now[0], now[1], before[0], before[1]) and (
                    not have_tried or step - last_try >= newton_every
                    or not _same_network(now[0], now[1], tried[0], tried[1])):
                last_try = step
                have_tried = True
                tried[0][:, :] = now[0]
                tried[1][:, :] = now[1]
                trial = pos.copy()
                if _newton(trial, p, newton_iter, False, geometry, walls, gravity, damping):
                    target[:, :] = trial
                    solved[0][:, :] = now[0]
                    solved[1][:, :] = now[1]
                    have_target = True
                    found = _basin(target, p, geometry, walls, gravity, damping)
                    saddle = found[0]
                    basin = found[1:]
                    if not saddle and _settles(_offsets(pos, target, p, basin[1], offset), vel,
                                               p, (max_steps - step) * dt, *basin):
                        pos[:, :] = target
                        vel[:, :] = 0.0
                        worst = _conservative_forces(pos, p, fc, geometry, walls, gravity,
                                                     damping)
                        return CONVERGED, step, worst
            before[0][:, :] = now[0]
            before[1][:, :] = now[1]
            have_before = True
        if step % ENERGY_CHECK_EVERY == 0:
            e = _mechanical_energy(pos, vel, p, 0.0, geometry, walls, gravity, damping)
            if not e <= energy_limit:
                return BLOWUP, step, worst
    return BUDGET, max_steps, worst


@jit
def _deposit(seed_words, trials, p, height, max_attempts, dt, max_steps, newton_force,
             check_every, newton_every, newton_iter, positions, converged, max_force, steps,
             geometry, walls, gravity, damping):
    """Deposition trials ``trials`` of a campaign in one call: start, dynamics, result rows.

    Trial k draws its start from the stream of (seed, k) (:func:`._stream.stream_for`, the
    numbers of ``trial_rng(seed, k)``) with :func:`._start._sample`, then relaxes from rest by
    :func:`_integrate` with the energy limit the Python path uses, so a row is bit-identical to
    ``random_start`` + ``relax`` of that trial. Rows whose start hits ``max_attempts`` are left
    as they are (the caller fills them NaN, False, inf, 0). Returns -1, or the row of the first
    trial that blew up (its steps written; the rows after it untouched).
    """
    n = p.diam.shape[0]
    stream = np.empty(4, dtype=np.uint64)
    pos = np.empty((n, 2))
    vel = np.empty((n, 2))
    for row in range(trials.shape[0]):
        stream_for(seed_words, trials[row], stream)
        if _sample(stream, p.diam, geometry, p.cell, height, max_attempts, pos) < 0:
            continue
        vel[:, :] = 0.0
        e0 = _potential_energy(pos, p, 0.0, geometry, walls, gravity, damping)
        energy_limit = e0 + 0.5 * abs(e0) + 1e-9
        status, k, worst = _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force,
                                      check_every, newton_every, newton_iter, geometry, walls,
                                      gravity, damping)
        steps[row] = k
        if status == BLOWUP:
            return row
        positions[row] = pos
        converged[row] = status == CONVERGED
        max_force[row] = math.sqrt(worst)
    return -1


@jit
def _vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase, geometry, walls, gravity, damping):
    """Velocity Verlet for ``n_steps`` with the floor at ``y_f(t) = A (sin(w t + p) - sin p)``.

    ``pos`` and ``vel`` are updated in place (the floor starts at y = 0; with A = 0 it stays
    still). Returns (work, energy): the work the floor's spring and damping forces did on the
    disks, integrated by the trapezoidal rule, and the final mechanical energy of the disks with
    the floor where it is then; energy enters only through that work (tests check the balance).
    """
    n = pos.shape[0]
    fc = np.empty((n, 2))
    ft = np.empty((n, 2))
    inv_m = 1.0 / p.mass
    half = 0.5 * dt
    s0 = math.sin(phase)
    yf = 0.0
    vf = amplitude * omega * math.cos(phase)
    _forces(pos, vel, p, fc, ft, yf, vf, geometry, walls, gravity, damping)
    power_before = _floor_power(pos, vel, p, yf, vf, geometry, walls, damping)
    work = 0.0
    for step in range(1, n_steps + 1):
        # the floor where it is at the end of the step (it does not depend on the disks)
        t = step * dt
        yf = amplitude * (math.sin(omega * t + phase) - s0)
        vf = amplitude * omega * math.cos(omega * t + phase)
        _kick_drift(pos, vel, ft, inv_m, dt)
        # the damping force uses the half-step velocities; the closing half kick is explicit
        _forces(pos, vel, p, fc, ft, yf, vf, geometry, walls, gravity, damping)
        _kick(vel, ft, inv_m, dt)
        power = _floor_power(pos, vel, p, yf, vf, geometry, walls, damping)
        work += half * (power_before + power)
        power_before = power
        if not math.isfinite(pos[0, 1]):
            break
    return work, _mechanical_energy(pos, vel, p, yf, geometry, walls, gravity, damping)


@jit_borrowing
def _floor_power(pos, vel, p, floor_y, floor_v, geometry, walls, damping):
    """Power the floor (spring and contact damping) delivers to the disks: sum F_i,y v_floor."""
    power = 0.0
    if not walls:
        return power
    for i in range(pos.shape[0]):
        ai = 0.5 * p.diam[i]
        gaps = wall_gaps(geometry, p.cell, pos[i, 0], pos[i, 1], floor_y)
        for h, (axis, sign, moves) in zip(gaps, wall_normals(geometry, p.cell)):
            if moves and h < ai:
                f = sign * wall_force(h, ai, p.eps_w)
                if damping:
                    f -= p.b * (vel[i, axis] - floor_v)
                power += f * floor_v
    return power


# --- entry points: one set per structure, the flags frozen in as compile-time constants ----
@functools.cache
def kernels(geometry: int, walls: bool, gravity: bool, damping: bool) -> SimpleNamespace:
    """The kernels of one boundary and scene structure (compiled lazily, cached on disk).

    ``geometry`` is the boundary's key (``Scene.cell.kernel_key``, :func:`._boundary.register`),
    the flags say whether walls, gravity and damping are present. All four are closure
    constants, so the implementations are compiled with them as literals: the boundary's
    compiled geometry is chosen by the key and dead branches are removed. The closures hold
    nothing else, and a signature holds no class of the boundary's module, so the on-disk cache
    stays valid across processes, with or without that module.
    """
    K, W, G, D = int(geometry), bool(walls), bool(gravity), bool(damping)

    @jit
    def forces(pos, vel, p, fc, ft):
        return _forces(pos, vel, p, fc, ft, 0.0, 0.0, K, W, G, D)

    @jit
    def conservative_forces(pos, p, fc):
        return _conservative_forces(pos, p, fc, K, W, G, D)

    @jit
    def potential_energy(pos, p):
        return _potential_energy(pos, p, 0.0, K, W, G, D)

    @jit
    def hessian(pos, p, min_force, keep, out):
        return _hessian(pos, p, min_force, keep, out, K, W, G, D)

    @jit
    def overlaps(pos, p, pairs, wall):
        return _overlaps(pos, p, pairs, wall, K, W, G, D)

    @jit
    def contact_list(pos, p, min_force):
        return _contact_list(pos, p, min_force, K, W, G, D)

    @jit
    def stability(pos, p, root_mass, gamma, contact_force, force_tolerance, rattler_weight):
        return _stability(pos, p, root_mass, gamma, contact_force, force_tolerance,
                          rattler_weight, K, W, G, D)

    @jit
    def stability_batch(positions, use, p, root_mass, gamma, contact_force, force_tolerance,
                        rattler_weight, outcome, max_force, rattlers, eigenvalues, pair_start,
                        pairs, wall_start, wall):
        return _stability_batch(positions, use, p, root_mass, gamma, contact_force,
                                force_tolerance, rattler_weight, outcome, max_force, rattlers,
                                eigenvalues, pair_start, pairs, wall_start, wall, K, W, G, D)

    @jit
    def newton(pos, p, max_iter):
        return _newton(pos, p, max_iter, True, K, W, G, D)

    @jit
    def integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, check_every,
                  newton_every, newton_iter):
        return _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, check_every,
                          newton_every, newton_iter, K, W, G, D)

    @jit
    def deposit(seed_words, trials, p, height, max_attempts, dt, max_steps, newton_force,
                check_every, newton_every, newton_iter, positions, converged, max_force, steps):
        return _deposit(seed_words, trials, p, height, max_attempts, dt, max_steps,
                        newton_force, check_every, newton_every, newton_iter, positions,
                        converged, max_force, steps, K, W, G, D)

    @jit
    def vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase):
        return _vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase, K, W, G, D)

    return SimpleNamespace(forces=forces, vibrate=vibrate, conservative_forces=conservative_forces,
                           potential_energy=potential_energy, hessian=hessian, overlaps=overlaps,
                           contact_list=contact_list, stability=stability,
                           stability_batch=stability_batch, newton=newton,
                           integrate=integrate, deposit=deposit)


def kernels_for(scene) -> SimpleNamespace:
    """The compiled kernels of a scene's structure (docs/model.md, *Interactions*).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    types.SimpleNamespace
        ``forces(pos, vel, p, fc, ft)``, ``conservative_forces(pos, p, fc)``,
        ``potential_energy(pos, p)``, ``hessian(pos, p, min_force, keep, out)``,
        ``overlaps(pos, p, pairs, wall)``, ``contact_list(pos, p, min_force)``,
        ``stability(pos, p, root_mass, gamma, contact_force, force_tolerance, rattler_weight)``
        (the compiled MS test, :func:`_stability`), ``stability_batch(positions, use, p,
        root_mass, gamma, contact_force, force_tolerance, rattler_weight, outcome, max_force,
        rattlers, eigenvalues, pair_start, pairs, wall_start, wall)`` (that of a batch,
        :func:`_stability_batch`),
        ``newton(pos, p, max_iter)``, ``integrate(pos, vel, p, dt, max_steps, energy_limit,
        newton_force, check_every, newton_every, newton_iter)``, ``deposit(seed_words, trials,
        p, height, max_attempts, dt, max_steps, newton_force, check_every, newton_every,
        newton_iter, positions, converged, max_force, steps)`` (a batch of trials, :func:`_deposit`) and ``vibrate(pos,
        vel, p, dt, n_steps, amplitude, omega, phase)``, where ``p`` is the scene's
        :class:`~._model.Params` (``scene.params``).
    """
    return kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity, scene.damping > 0.0)
