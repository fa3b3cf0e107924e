"""Compiled kernels of the disk model: forces, energy, Hessian, Newton polish, damped dynamics.

Pure functions over arrays. The scene's *structure* (its boundary's key ``geometry``, and
whether walls, gravity and damping are present) is passed as an integer and three booleans that
:func:`kernels` freezes into compile-time literals: each structure gets its own machine code,
and a kernel without walls carries no wall terms, while every numeric parameter travels at run
time in one :class:`~._model.Params` bundle (``Scene.params``), so a sweep over gamma compiles
nothing new. No fastmath and no parallel reductions: a trial is bit-identical wherever it runs.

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
from ._jit import jit, jit_borrowing
from ._model import (pair_energy, pair_force, pair_stiffness, pair_stress, pair_touches,
                     wall_energy, wall_force, wall_stiffness)
from ._start import _sample
from ._stream import stream_for

CONVERGED, BUDGET, BLOWUP = 0, 1, 2
#: Zero tolerance lambda_0 = max(ZERO_TOLERANCE_GAMMA gamma, ZERO_TOLERANCE_EPS eps_mach lambda_max).
ZERO_TOLERANCE_GAMMA = 1e-3
ZERO_TOLERANCE_EPS = 1e3
EPS = float(np.finfo(np.float64).eps)
#: Steps between two energy checks of the integrator (blow-up detection).
ENERGY_CHECK_EVERY = 1024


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
                r = math.sqrt(r2)
                nx = dx / r
                ny = dy / r
                f = pair_force(r, s)
                fc[i, 0] += f * nx
                fc[i, 1] += f * ny
                fc[j, 0] -= f * nx
                fc[j, 1] -= f * ny
                if damping:
                    vn = b * ((vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny)
                    ft[i, 0] -= vn * nx
                    ft[i, 1] -= vn * ny
                    ft[j, 0] += vn * nx
                    ft[j, 1] += vn * ny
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
    """
    mass, diam = p.mass, p.diam
    n = pos.shape[0]
    lam, vec = np.linalg.eigh(_mass_weighted_hessian(target, p, geometry, walls, gravity, damping))
    lam0 = zero_tolerance(p.g, max(abs(lam[0]), abs(lam[-1])))
    if lam[0] < -lam0:
        return False  # a saddle: no basin to settle in
    energy = 0.0
    drift2 = 0.0
    for k in range(2 * n):
        c = 0.0
        q = 0.0
        for a in range(2 * n):
            w = math.sqrt(mass[a // 2])
            c += vec[a, k] * w * vel[a // 2, a % 2]
            q += vec[a, k] * w * (pos[a // 2, a % 2] - target[a // 2, a % 2])
        if lam[k] <= lam0:
            drift2 += c * c
        else:
            energy += 0.5 * (c * c + lam[k] * q * q)
    bounce = math.sqrt(2.0 * max(energy, 0.0))
    slide = math.sqrt(drift2) * time_left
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
            if not 2.0 * (bounce * math.sqrt(stiff) + slide * math.sqrt(free)) < \
                    abs(r - ai - 0.5 * diam[j]):
                return False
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
                if not 2.0 * (bounce * math.sqrt(stiff) + slide * math.sqrt(free)) < abs(h - ai):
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
    :func:`_settles_at` looks at the same spectrum anyway).
    """
    n = pos.shape[0]
    x = pos.copy()
    fc = np.empty((n, 2))
    hess = np.empty((2 * n, 2 * n))
    pairs0 = np.zeros((n, n), dtype=np.bool_)
    n_walls = len(wall_normals(geometry, p.cell))
    wall0 = np.zeros((n, n_walls), dtype=np.bool_)
    pairs = np.zeros((n, n), dtype=np.bool_)
    wall = np.zeros((n, n_walls), dtype=np.bool_)
    keep = np.ones(n, dtype=np.bool_)
    fmax = p.fmax
    _overlaps(x, p, pairs0, wall0, geometry, walls, gravity, damping)
    for _ in range(max_iter):
        _hessian(x, p, 0.0, keep, hess, geometry, walls, gravity, damping)
        _conservative_forces(x, p, fc, geometry, walls, gravity, damping)
        step = np.linalg.lstsq(hess, fc.reshape(2 * n), -1.0)[0]
        if not np.all(np.isfinite(step)) or np.max(np.abs(step)) > 0.05:
            return False
        for i in range(n):
            x[i, 0] += step[2 * i]
            x[i, 1] += step[2 * i + 1]
        _overlaps(x, p, pairs, wall, geometry, walls, gravity, damping)
        if np.any(pairs != pairs0) or np.any(wall != wall0):
            return False
        worst = _conservative_forces(x, p, fc, geometry, walls, gravity, damping)
        if worst < fmax * fmax:
            if minimum_only:
                dmat = _mass_weighted_hessian(x, p, geometry, walls, gravity, damping)
                lam = np.linalg.eigvalsh(dmat)
                if lam[0] < -zero_tolerance(p.g, max(abs(lam[0]), abs(lam[-1]))):
                    return False
            pos[:, :] = x
            return True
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


@jit
def _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, newton_every, newton_iter,
               geometry, walls, gravity, damping):
    """Damped velocity Verlet from (pos, vel) until every conservative force is below p.fmax.

    ``pos`` and ``vel`` are updated in place. Once the largest force is below
    ``newton_force`` (and at most every ``newton_every`` steps) Newton's method on the
    current contact network is tried; the trajectory up to that point is the plain one.
    Its result x* is taken only if it is a minimum (see :func:`_newton`) and the motion left
    is too small to change the contact network before it dies out (:func:`_settles_at`), so
    that plain dynamics could only end at x* too. Otherwise the dynamics goes on from where
    it was, unchanged.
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
    last_try = -newton_every
    for step in range(1, max_steps + 1):
        _kick_drift(pos, vel, ft, inv_m, dt)
        worst = _forces(pos, vel, p, fc, ft, 0.0, 0.0, geometry, walls, gravity, damping)
        _kick(vel, ft, inv_m, dt)
        if worst < fmax * fmax:
            return CONVERGED, step, worst
        if worst < newton_force * newton_force and step - last_try >= newton_every:
            last_try = step
            trial = pos.copy()
            if _newton(trial, p, newton_iter, False, geometry, walls, gravity, damping) and \
                    _settles_at(pos, vel, trial, p, (max_steps - step) * dt,
                                geometry, walls, gravity, damping):
                pos[:, :] = trial
                vel[:, :] = 0.0
                worst = _conservative_forces(pos, p, fc, geometry, walls, gravity, damping)
                return CONVERGED, step, worst
        if step % ENERGY_CHECK_EVERY == 0:
            e = _mechanical_energy(pos, vel, p, 0.0, geometry, walls, gravity, damping)
            if not e <= energy_limit:
                return BLOWUP, step, worst
    return BUDGET, max_steps, worst


@jit
def _deposit(seed_words, trials, p, height, max_attempts, dt, max_steps, newton_force,
             newton_every, newton_iter, positions, converged, max_force, steps,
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
                                      newton_every, newton_iter, geometry, walls, gravity, damping)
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
    def newton(pos, p, max_iter):
        return _newton(pos, p, max_iter, True, K, W, G, D)

    @jit
    def integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, newton_every,
                  newton_iter):
        return _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, newton_every,
                          newton_iter, K, W, G, D)

    @jit
    def deposit(seed_words, trials, p, height, max_attempts, dt, max_steps, newton_force,
                newton_every, newton_iter, positions, converged, max_force, steps):
        return _deposit(seed_words, trials, p, height, max_attempts, dt, max_steps,
                        newton_force, newton_every, newton_iter, positions, converged,
                        max_force, steps, K, W, G, D)

    @jit
    def vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase):
        return _vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase, K, W, G, D)

    return SimpleNamespace(forces=forces, vibrate=vibrate, conservative_forces=conservative_forces,
                           potential_energy=potential_energy, hessian=hessian, overlaps=overlaps,
                           contact_list=contact_list, newton=newton, integrate=integrate,
                           deposit=deposit)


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
        ``newton(pos, p, max_iter)``, ``integrate(pos, vel, p, dt, max_steps, energy_limit,
        newton_force, newton_every, newton_iter)``, ``deposit(seed_words, trials, p, height,
        max_attempts, dt, max_steps, newton_force, newton_every, newton_iter, positions,
        converged, max_force, steps)`` (a batch of trials, :func:`_deposit`) and ``vibrate(pos,
        vel, p, dt, n_steps, amplitude, omega, phase)``, where ``p`` is the scene's
        :class:`~._model.Params` (``scene.params``).
    """
    return kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity, scene.damping > 0.0)
