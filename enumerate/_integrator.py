"""Damped velocity Verlet, compiled: a deposition trial from its start to force balance, a
batch of trials in one call, and the vibrated bed's driven floor (docs/model.md, *Integrator
and time step*, *Stopping rule*, *Vibrated bed*).

The structure arguments are those of :mod:`._forcefield`; the finish is :mod:`._finish`'s.
"""

from __future__ import annotations

import math

import numpy as np

from ._arrays import copy_into
from ._boundary import wall_gaps, wall_normals
from ._finish import _basin, _heads_to, _newton, _offsets, _same_network, _settles
from ._forcefield import _conservative_forces, _forces, _overlaps, _potential_energy
from ._jit import jit, jit_borrowing, jit_inline
from ._model import wall_force
from ._start import _sample
from ._stream import stream_for

CONVERGED, BUDGET, BLOWUP = 0, 1, 2
#: Steps between two energy checks of the integrator (blow-up detection).
ENERGY_CHECK_EVERY = 1024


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


@jit_borrowing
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


@jit_inline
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
    # the network (pair and wall overlaps) now, at the check before, at the last Newton try,
    # and of the point x*: plain arrays, not tuples of them, which compile to far more code
    now_pairs, now_wall = np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls), dtype=np.bool_)
    before_pairs, before_wall = np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls),
                                                                            dtype=np.bool_)
    tried_pairs, tried_wall = np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls),
                                                                          dtype=np.bool_)
    solved_pairs, solved_wall = np.zeros((n, n), dtype=np.bool_), np.zeros((n, n_walls),
                                                                            dtype=np.bool_)
    target = np.empty((n, 2))
    offset = np.empty(2 * n)  # from target, along its modes
    have_before = have_tried = have_target = False
    saddle = True
    # x*'s basin (:func:`_basin`)
    m = n * (n - 1) // 2 + n * n_walls
    lam, vec, lam0 = np.empty(2 * n), np.empty((2 * n, 2 * n)), 0.0
    size, root_stiff, root_free = np.empty(m), np.empty(m), np.empty(m)
    sliding, room, reach = np.zeros(m, dtype=np.bool_), 0.0, 0.0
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
            _overlaps(pos, p, now_pairs, now_wall, geometry, walls, gravity, damping)
            if have_target and not saddle and _same_network(now_pairs, now_wall, solved_pairs,
                                                            solved_wall) and \
                    _heads_to(_offsets(pos, target, p, vec, offset), fc, p, lam, vec, lam0):
                if _settles(offset, vel, p, (max_steps - step) * dt, lam, vec, lam0, size,
                            root_stiff, root_free, sliding, room, reach):
                    copy_into(target, pos)
                    vel[:, :] = 0.0
                    worst = _conservative_forces(pos, p, fc, geometry, walls, gravity, damping)
                    return CONVERGED, step, worst
            elif have_before and _same_network(now_pairs, now_wall, before_pairs, before_wall) \
                    and (not have_tried or step - last_try >= newton_every
                         or not _same_network(now_pairs, now_wall, tried_pairs, tried_wall)):
                last_try = step
                have_tried = True
                copy_into(now_pairs, tried_pairs)
                copy_into(now_wall, tried_wall)
                trial = pos.copy()
                if _newton(trial, p, newton_iter, False, geometry, walls, gravity, damping):
                    copy_into(trial, target)
                    copy_into(now_pairs, solved_pairs)
                    copy_into(now_wall, solved_wall)
                    have_target = True
                    (saddle, lam, vec, lam0, size, root_stiff, root_free, sliding, room,
                     reach) = _basin(target, p, geometry, walls, gravity, damping)
                    if not saddle and _settles(_offsets(pos, target, p, vec, offset), vel, p,
                                               (max_steps - step) * dt, lam, vec, lam0, size,
                                               root_stiff, root_free, sliding, room, reach):
                        copy_into(target, pos)
                        vel[:, :] = 0.0
                        worst = _conservative_forces(pos, p, fc, geometry, walls, gravity,
                                                     damping)
                        return CONVERGED, step, worst
            copy_into(now_pairs, before_pairs)
            copy_into(now_wall, before_wall)
            have_before = True
        if step % ENERGY_CHECK_EVERY == 0:
            e = _mechanical_energy(pos, vel, p, 0.0, geometry, walls, gravity, damping)
            if not e <= energy_limit:
                return BLOWUP, step, worst
    return BUDGET, max_steps, worst


@jit_inline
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
        copy_into(pos, positions[row])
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
