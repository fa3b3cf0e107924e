"""Compiled kernels of the disk model: forces, energy, Hessian, Newton polish, damped dynamics.

Pure functions over arrays. The scene's *structure* (walls, gravity, damping present or not) is
passed as three booleans that :func:`kernels` freezes into compile-time literals: each structure
gets its own machine code, and a kernel without walls carries no wall terms, while every numeric
parameter (gamma, width, ...) is a run-time argument, so a sweep over gamma compiles nothing new.
No fastmath and no parallel reductions: a trial is bit-identical wherever it runs.

Model (MODEL.md): pair V = (1/2)(1 - r/s)^2 for r < s = (d_i + d_j)/2; wall V = (eps_w/2)(1 - h/a)^2
for h < a = d_i/2; gravity -m_i g y; contact damping -b (v_ij . n) n and -b (v_i . n) n.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np

from ._jit import jit

CONVERGED, BUDGET, BLOWUP = 0, 1, 2
#: Zero tolerance lambda_0 = max(ZERO_TOLERANCE_GAMMA gamma, ZERO_TOLERANCE_EPS eps_mach lambda_max).
ZERO_TOLERANCE_GAMMA = 1e-3
ZERO_TOLERANCE_EPS = 1e3
EPS = float(np.finfo(np.float64).eps)
#: Steps between two energy checks of the integrator (blow-up detection).
ENERGY_CHECK_EVERY = 1024


@jit
def _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, floor_y, floor_v,
            walls, gravity, damping):
    """Conservative forces into ``fc``, conservative plus damping into ``ft``; max |fc|^2.

    The floor lies at ``y = floor_y`` and moves at ``floor_v`` (0 and 0 but for the vibrated
    protocol; ``y - 0.0`` and ``v - 0.0`` are exact, so a still floor changes no bit).
    """
    n = pos.shape[0]
    for i in range(n):
        fc[i, 0] = 0.0
        fc[i, 1] = -mass[i] * g if gravity else 0.0
        ft[i, 0] = 0.0
        ft[i, 1] = 0.0
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < s * s:
                r = math.sqrt(r2)
                nx = dx / r
                ny = dy / r
                f = (1.0 - r / s) / s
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
            if xi < ai:
                fc[i, 0] += eps_w * (1.0 - xi / ai) / ai
                if damping:
                    ft[i, 0] -= b * vel[i, 0]
            h = width - xi
            if h < ai:
                fc[i, 0] -= eps_w * (1.0 - h / ai) / ai
                if damping:
                    ft[i, 0] -= b * vel[i, 0]
            h = yi - floor_y
            if h < ai:
                fc[i, 1] += eps_w * (1.0 - h / ai) / ai
                if damping:
                    ft[i, 1] -= b * (vel[i, 1] - floor_v)
    worst = 0.0
    for i in range(n):
        f2 = fc[i, 0] * fc[i, 0] + fc[i, 1] * fc[i, 1]
        if f2 > worst:
            worst = f2
        ft[i, 0] += fc[i, 0]
        ft[i, 1] += fc[i, 1]
    return worst


@jit
def _conservative_forces(pos, diam, mass, width, g, eps_w, fc, walls, gravity, damping):
    """Forces of springs, walls and gravity into ``fc``; returns max |fc|^2."""
    ft = np.empty_like(fc)
    return _forces(pos, pos, diam, mass, width, g, eps_w, 0.0, fc, ft, 0.0, 0.0,
                   walls, gravity, damping)


@jit
def _potential_energy(pos, diam, mass, width, g, eps_w, floor_y, walls, gravity, damping):
    """Energy of springs, walls and gravity (zero of gravity at y = 0; floor at ``floor_y``)."""
    n = pos.shape[0]
    e = 0.0
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ai = 0.5 * diam[i]
        if gravity:
            e += mass[i] * g * yi
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < s * s:
                u = 1.0 - math.sqrt(r2) / s
                e += 0.5 * u * u
        if walls:
            for h in (xi, width - xi, yi - floor_y):
                if h < ai:
                    u = 1.0 - h / ai
                    e += 0.5 * eps_w * u * u
    return e


@jit
def _hessian(pos, diam, width, eps_w, min_force, keep, out, walls, gravity, damping):
    """Hessian (2n, 2n) of pair and wall energy over contacts whose force exceeds min_force.

    Contacts of disks with ``keep[i]`` False are left out (rattlers removed).
    """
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
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 >= s * s:
                continue
            r = math.sqrt(r2)
            f = (1.0 - r / s) / s
            if f <= min_force:
                continue
            nx = dx / r
            ny = dy / r
            kn = 1.0 / (s * s)
            kt = -f / r  # V'(r)/r: the stress term, a negative transverse stiffness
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
            kw = eps_w / (ai * ai)
            x = pos[i, 0]
            for h, axis in ((x, 0), (width - x, 0), (pos[i, 1], 1)):
                if h < ai and eps_w * (1.0 - h / ai) / ai > min_force:
                    out[2 * i + axis, 2 * i + axis] += kw


@jit
def _overlaps(pos, diam, width, pairs, wall, walls, gravity, damping):
    """Geometric overlaps: pairs (n, n) and wall (n, 3) [left, right, floor] as booleans."""
    n = pos.shape[0]
    for i in range(n):
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            pairs[i, j] = dx * dx + dy * dy < s * s
        if walls:
            wall[i, 0] = pos[i, 0] < ai
            wall[i, 1] = width - pos[i, 0] < ai
            wall[i, 2] = pos[i, 1] < ai


@jit
def _contact_list(pos, diam, width, eps_w, min_force, walls, gravity, damping):
    """Contacts whose normal force exceeds min_force.

    Returns pairs (P, 2), their forces (P,), wall contacts (W, 2) as (disk, 0 left | 1 right |
    2 bottom) and their forces (W,).
    """
    n = pos.shape[0]
    pairs = np.empty((n * (n - 1) // 2, 2), dtype=np.int64)
    pair_force = np.empty(n * (n - 1) // 2)
    wall = np.empty((3 * n, 2), dtype=np.int64)
    wall_force = np.empty(3 * n)
    p = 0
    w = 0
    for i in range(n):
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            s = ai + 0.5 * diam[j]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < s * s:
                f = (1.0 - math.sqrt(r2) / s) / s
                if f > min_force:
                    pairs[p, 0] = i
                    pairs[p, 1] = j
                    pair_force[p] = f
                    p += 1
        if walls:
            x = pos[i, 0]
            for h, k in ((x, 0), (width - x, 1), (pos[i, 1], 2)):
                if h < ai:
                    f = eps_w * (1.0 - h / ai) / ai
                    if f > min_force:
                        wall[w, 0] = i
                        wall[w, 1] = k
                        wall_force[w] = f
                        w += 1
    return pairs[:p].copy(), pair_force[:p].copy(), wall[:w].copy(), wall_force[:w].copy()


@jit
def zero_tolerance(gamma, lambda_max):
    """MODEL.md's zero tolerance lambda_0 = max(1e-3 gamma, 1e3 eps_mach lambda_max).

    Never the spectral tolerance 1e-6, which exceeds 2 gamma for gamma < 5e-7.
    """
    return max(ZERO_TOLERANCE_GAMMA * gamma, ZERO_TOLERANCE_EPS * EPS * lambda_max)


@jit
def _mass_weighted_hessian(pos, diam, mass, width, eps_w, walls, gravity, damping):
    """D = M^(-1/2) H M^(-1/2) (2n, 2n) over all overlaps (the network Newton works on)."""
    n = pos.shape[0]
    hess = np.empty((2 * n, 2 * n))
    keep = np.ones(n, dtype=np.bool_)
    _hessian(pos, diam, width, eps_w, 0.0, keep, hess, walls, gravity, damping)
    for a in range(2 * n):
        for c in range(2 * n):
            hess[a, c] /= math.sqrt(mass[a // 2] * mass[c // 2])
    return hess


@jit
def _smallest_margin(pos, diam, width, walls, gravity, damping):
    """Smallest |gap| or overlap over all pairs and walls: how far the network is from a change."""
    n = pos.shape[0]
    margin = np.inf
    for i in range(n):
        ai = 0.5 * diam[i]
        for j in range(i + 1, n):
            r = math.sqrt((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2)
            margin = min(margin, abs(r - ai - 0.5 * diam[j]))
        if walls:
            margin = min(margin, abs(pos[i, 0] - ai), abs(width - pos[i, 0] - ai),
                         abs(pos[i, 1] - ai))
    return margin


@jit
def _settles_at(pos, vel, target, diam, mass, width, g, eps_w, time_left,
                walls, gravity, damping):
    """Whether damped dynamics from (pos, vel) must end at ``target`` (Newton's balanced point).

    Not at a saddle (an eigenvalue of D below minus the zero tolerance): there is no basin.

    In the harmonic basin of ``target`` (mass-weighted Hessian D, eigenpairs lambda_k, v_k) the
    motion's energy in the stiff modes, ``E = sum_k (c_k^2 + lambda_k p_k^2) / 2`` with
    ``c_k, p_k`` the mass-weighted velocity and displacement along v_k, only decays, so the
    mass-weighted excursion stays below ``sqrt(2 E / lambda_min)``, and no gap or overlap
    changes by more than ``2 sqrt(E / (lambda_min m_min))``. Motion along zero modes (a rattler
    sliding on the frictionless floor) is not damped: over the ``time_left`` that the step
    budget still allows it moves a gap by at most ``sqrt(2 / m_min) |c_0| time_left``. When the
    sum is below the smallest gap or overlap at ``target`` the contact network cannot change on
    the way, and the dynamics can only settle at ``target``. A safety factor of 2 on the bound
    covers what the harmonic picture leaves out (anharmonic terms of order |u| / r, Verlet's
    shadow energy, about 1 % at the scene's time step).
    """
    n = pos.shape[0]
    lam, vec = np.linalg.eigh(_mass_weighted_hessian(target, diam, mass, width, eps_w,
                                                     walls, gravity, damping))
    lam0 = zero_tolerance(g, max(abs(lam[0]), abs(lam[-1])))
    if lam[0] < -lam0:
        return False  # a saddle: no basin to settle in
    energy = 0.0
    lowest = np.inf
    drift2 = 0.0
    for k in range(2 * n):
        c = 0.0
        p = 0.0
        for a in range(2 * n):
            w = math.sqrt(mass[a // 2])
            c += vec[a, k] * w * vel[a // 2, a % 2]
            p += vec[a, k] * w * (pos[a // 2, a % 2] - target[a // 2, a % 2])
        if lam[k] <= lam0:
            drift2 += c * c
            continue
        energy += 0.5 * (c * c + lam[k] * p * p)
        lowest = min(lowest, lam[k])
    m_min = mass.min()
    reach = math.sqrt(2.0 * drift2 / m_min) * time_left
    if energy > 0.0:
        reach += 2.0 * math.sqrt(energy / (lowest * m_min))
    return 2.0 * reach < _smallest_margin(target, diam, width, walls, gravity, damping)


@jit
def _newton(pos, diam, mass, width, g, eps_w, fmax, max_iter, minimum_only,
            walls, gravity, damping):
    """Newton's method on the current contact network; True and ``pos`` updated on success.

    Success means every net force is below ``fmax`` while the set of overlapping pairs and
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
    wall0 = np.zeros((n, 3), dtype=np.bool_)
    pairs = np.zeros((n, n), dtype=np.bool_)
    wall = np.zeros((n, 3), dtype=np.bool_)
    keep = np.ones(n, dtype=np.bool_)
    _overlaps(x, diam, width, pairs0, wall0, walls, gravity, damping)
    for _ in range(max_iter):
        _hessian(x, diam, width, eps_w, 0.0, keep, hess, walls, gravity, damping)
        _conservative_forces(x, diam, mass, width, g, eps_w, fc, walls, gravity, damping)
        step = np.linalg.lstsq(hess, fc.reshape(2 * n), -1.0)[0]
        if not np.all(np.isfinite(step)) or np.max(np.abs(step)) > 0.05:
            return False
        for i in range(n):
            x[i, 0] += step[2 * i]
            x[i, 1] += step[2 * i + 1]
        _overlaps(x, diam, width, pairs, wall, walls, gravity, damping)
        if np.any(pairs != pairs0) or np.any(wall != wall0):
            return False
        worst = _conservative_forces(x, diam, mass, width, g, eps_w, fc, walls, gravity, damping)
        if worst < fmax * fmax:
            if minimum_only:
                lam = np.linalg.eigvalsh(_mass_weighted_hessian(x, diam, mass, width, eps_w,
                                                                walls, gravity, damping))
                if lam[0] < -zero_tolerance(g, max(abs(lam[0]), abs(lam[-1]))):
                    return False
            pos[:, :] = x
            return True
    return False


@jit
def _integrate(pos, vel, diam, mass, width, g, eps_w, b, fmax, dt, max_steps,
               energy_limit, newton_force, newton_every, newton_iter, walls, gravity, damping):
    """Damped velocity Verlet from (pos, vel) until every conservative force is below fmax.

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
    inv_m = 1.0 / mass
    half = 0.5 * dt
    worst = _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, 0.0, 0.0,
                    walls, gravity, damping)
    if worst < fmax * fmax:
        return CONVERGED, 0, worst
    last_try = -newton_every
    for step in range(1, max_steps + 1):
        for i in range(n):
            vel[i, 0] += half * ft[i, 0] * inv_m[i]
            vel[i, 1] += half * ft[i, 1] * inv_m[i]
            pos[i, 0] += dt * vel[i, 0]
            pos[i, 1] += dt * vel[i, 1]
        worst = _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, 0.0, 0.0,
                        walls, gravity, damping)
        for i in range(n):
            vel[i, 0] += half * ft[i, 0] * inv_m[i]
            vel[i, 1] += half * ft[i, 1] * inv_m[i]
        if worst < fmax * fmax:
            return CONVERGED, step, worst
        if worst < newton_force * newton_force and step - last_try >= newton_every:
            last_try = step
            trial = pos.copy()
            if _newton(trial, diam, mass, width, g, eps_w, fmax, newton_iter, False,
                       walls, gravity, damping) and \
                    _settles_at(pos, vel, trial, diam, mass, width, g, eps_w,
                                (max_steps - step) * dt, walls, gravity, damping):
                pos[:, :] = trial
                vel[:, :] = 0.0
                worst = _conservative_forces(pos, diam, mass, width, g, eps_w, fc,
                                             walls, gravity, damping)
                return CONVERGED, step, worst
        if step % ENERGY_CHECK_EVERY == 0:
            e = _potential_energy(pos, diam, mass, width, g, eps_w, 0.0, walls, gravity, damping)
            for i in range(n):
                e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
            if not e <= energy_limit:
                return BLOWUP, step, worst
    return BUDGET, max_steps, worst


@jit
def _vibrate(pos, vel, diam, mass, width, g, eps_w, b, dt, n_steps, amplitude, omega, phase,
             walls, gravity, damping):
    """Velocity Verlet for ``n_steps`` with the floor at ``y_f(t) = A (sin(w t + p) - sin p)``.

    ``pos`` and ``vel`` are updated in place (the floor starts at y = 0; with A = 0 it stays
    still). Returns (work, energy): the work the floor's spring and damping forces did on the
    disks, integrated by the trapezoidal rule, and the final mechanical energy of the disks with
    the floor where it is then; energy enters only through that work (tests check the balance).
    """
    n = pos.shape[0]
    fc = np.empty((n, 2))
    ft = np.empty((n, 2))
    inv_m = 1.0 / mass
    half = 0.5 * dt
    s0 = math.sin(phase)
    yf = 0.0
    vf = amplitude * omega * math.cos(phase)
    _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, yf, vf, walls, gravity, damping)
    power_before = _floor_power(pos, vel, diam, eps_w, b, yf, vf, walls, damping)
    work = 0.0
    for step in range(1, n_steps + 1):
        for i in range(n):
            vel[i, 0] += half * ft[i, 0] * inv_m[i]
            vel[i, 1] += half * ft[i, 1] * inv_m[i]
            pos[i, 0] += dt * vel[i, 0]
            pos[i, 1] += dt * vel[i, 1]
        t = step * dt
        yf = amplitude * (math.sin(omega * t + phase) - s0)
        vf = amplitude * omega * math.cos(omega * t + phase)
        # the damping force uses the half-step velocities; the closing half kick is explicit
        _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, yf, vf, walls, gravity, damping)
        for i in range(n):
            vel[i, 0] += half * ft[i, 0] * inv_m[i]
            vel[i, 1] += half * ft[i, 1] * inv_m[i]
        power = _floor_power(pos, vel, diam, eps_w, b, yf, vf, walls, damping)
        work += half * (power_before + power)
        power_before = power
        if not math.isfinite(pos[0, 1]):
            break
    e = _potential_energy(pos, diam, mass, width, g, eps_w, yf, walls, gravity, damping)
    for i in range(n):
        e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
    return work, e


@jit
def _floor_power(pos, vel, diam, eps_w, b, floor_y, floor_v, walls, damping):
    """Power the floor (spring and contact damping) delivers to the disks: sum F_i,y v_floor."""
    p = 0.0
    if not walls:
        return p
    for i in range(pos.shape[0]):
        ai = 0.5 * diam[i]
        h = pos[i, 1] - floor_y
        if h < ai:
            f = eps_w * (1.0 - h / ai) / ai
            if damping:
                f -= b * (vel[i, 1] - floor_v)
            p += f * floor_v
    return p


# --- entry points: one set per structure, the flags frozen in as compile-time constants ----
@functools.cache
def kernels(walls: bool, gravity: bool, damping: bool) -> SimpleNamespace:
    """The kernels of one scene structure (compiled lazily on first call, cached on disk).

    The flags are closure constants, so the implementations are compiled with them as literals
    and their dead branches removed; the closures hold nothing else, which keeps the on-disk
    cache valid across processes.
    """
    W, G, D = bool(walls), bool(gravity), bool(damping)

    @jit
    def forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft):
        return _forces(pos, vel, diam, mass, width, g, eps_w, b, fc, ft, 0.0, 0.0, W, G, D)

    @jit
    def conservative_forces(pos, diam, mass, width, g, eps_w, fc):
        return _conservative_forces(pos, diam, mass, width, g, eps_w, fc, W, G, D)

    @jit
    def potential_energy(pos, diam, mass, width, g, eps_w):
        return _potential_energy(pos, diam, mass, width, g, eps_w, 0.0, W, G, D)

    @jit
    def hessian(pos, diam, width, eps_w, min_force, keep, out):
        return _hessian(pos, diam, width, eps_w, min_force, keep, out, W, G, D)

    @jit
    def overlaps(pos, diam, width, pairs, wall):
        return _overlaps(pos, diam, width, pairs, wall, W, G, D)

    @jit
    def contact_list(pos, diam, width, eps_w, min_force):
        return _contact_list(pos, diam, width, eps_w, min_force, W, G, D)

    @jit
    def newton(pos, diam, mass, width, g, eps_w, fmax, max_iter):
        return _newton(pos, diam, mass, width, g, eps_w, fmax, max_iter, True, W, G, D)

    @jit
    def integrate(pos, vel, diam, mass, width, g, eps_w, b, fmax, dt, max_steps,
                  energy_limit, newton_force, newton_every, newton_iter):
        return _integrate(pos, vel, diam, mass, width, g, eps_w, b, fmax, dt, max_steps,
                          energy_limit, newton_force, newton_every, newton_iter, W, G, D)

    @jit
    def vibrate(pos, vel, diam, mass, width, g, eps_w, b, dt, n_steps, amplitude, omega, phase):
        return _vibrate(pos, vel, diam, mass, width, g, eps_w, b, dt, n_steps, amplitude, omega,
                        phase, W, G, D)

    return SimpleNamespace(forces=forces, vibrate=vibrate, conservative_forces=conservative_forces,
                           potential_energy=potential_energy, hessian=hessian, overlaps=overlaps,
                           contact_list=contact_list,
                           newton=newton, integrate=integrate)


def kernels_for(scene) -> SimpleNamespace:
    """The kernel set for a scene's structure."""
    return kernels(scene.has_walls, scene.has_gravity, scene.damping > 0.0)
