"""The Newton finish of a deposition trial, compiled: Newton's method on the contact network,
and the test that damped dynamics could only settle at the point it found (docs/model.md,
*Newton finish*).

The integrator (:mod:`._integrator`) asks :func:`_newton` for the balanced point x* of a network
that has lasted, :func:`_basin` for what x*'s harmonic basin looks like (once per point),
:func:`_heads_to` whether Newton's step from the present point still leads to x*, and
:func:`_settles` whether the motion left is too small to change the network before it dies out.
The structure arguments are those of :mod:`._forcefield`.
"""

from __future__ import annotations

import math

import numpy as np

from ._arrays import copy_into
from ._boundary import displacement, wall_gaps, wall_normals
from ._eigen import symmetric_eigen, symmetric_eigenvalues
from ._forcefield import (EPS, _conservative_forces, _hessian, _mass_weighted_hessian,
                          _overlaps, zero_tolerance)
from ._jit import jit, jit_borrowing
from ._model import pair_touches

#: Newton's solve leaves out eigenvalues of H below this fraction of the largest (2n eps for
#: n <= 30: the rounding of H's entries, which least squares with rcond = eps also drops).
NEWTON_RCOND = 64.0 * EPS
#: Newton keeps H's eigendecomposition while the largest force falls at least this much a step.
NEWTON_REFRESH = 1e-2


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


@jit_borrowing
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


@jit_borrowing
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
    (``tests/test_finish.py``).

    Built from :func:`_basin` (once per point) and :func:`_settles` (cheap, at every check
    of the integrator).
    """
    (saddle, lam, vec, lam0, size, root_stiff, root_free, sliding, room,
     reach) = _basin(target, p, geometry, walls, gravity, damping)
    if saddle:
        return False  # no basin to settle in
    offset = _offsets(pos, target, p, vec, np.empty(2 * pos.shape[0]))
    return _settles(offset, vel, p, time_left, lam, vec, lam0, size, root_stiff, root_free,
                    sliding, room, reach)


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
            copy_into(x, pos)
            return True
        fresh = not worst <= NEWTON_REFRESH * NEWTON_REFRESH * before
    return False
