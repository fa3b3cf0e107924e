"""The plain baseline the engine is measured against (benchmark only, never used by campaigns).

Velocity Verlet with contact damping at a fixed dt = 0.05, written the obvious way: a square root
for every pair, the damping in its own pass, every force norm taken with a square root, and MD
alone until every force is below fmax (no Newton finish, no structure specialisation).
"""

from __future__ import annotations

import math

import numba
import numpy as np

BASELINE_DT = 0.05


@numba.njit(cache=False)
def _plain_forces(pos, vel, diam, mass, width, g, eps_w, b, fc, fd):
    n = pos.shape[0]
    for i in range(n):
        fc[i, 0] = 0.0
        fc[i, 1] = -mass[i] * g
        fd[i, 0] = 0.0
        fd[i, 1] = 0.0
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            s = 0.5 * (diam[i] + diam[j])
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r < s:
                f = (1.0 - r / s) / s
                fc[i, 0] += f * dx / r
                fc[i, 1] += f * dy / r
    for i in range(n):
        a = 0.5 * diam[i]
        for h, sign in ((pos[i, 0], 1.0), (width - pos[i, 0], -1.0)):
            if h < a:
                fc[i, 0] += sign * eps_w * (1.0 - h / a) / a
        if pos[i, 1] < a:
            fc[i, 1] += eps_w * (1.0 - pos[i, 1] / a) / a
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            s = 0.5 * (diam[i] + diam[j])
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r < s:
                nx, ny = dx / r, dy / r
                vn = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny
                fd[i, 0] -= b * vn * nx
                fd[i, 1] -= b * vn * ny
        a = 0.5 * diam[i]
        if pos[i, 0] < a or width - pos[i, 0] < a:
            fd[i, 0] -= b * vel[i, 0]
        if pos[i, 1] < a:
            fd[i, 1] -= b * vel[i, 1]


@numba.njit(cache=False)
def plain_relax(pos, diam, mass, width, g, eps_w, b, fmax, dt, max_steps):
    """Relax from rest; returns (converged, steps, max force). ``pos`` is updated in place."""
    n = pos.shape[0]
    vel = np.zeros_like(pos)
    fc = np.zeros_like(pos)
    fd = np.zeros_like(pos)
    _plain_forces(pos, vel, diam, mass, width, g, eps_w, b, fc, fd)
    for step in range(1, max_steps + 1):
        for i in range(n):
            for k in range(2):
                vel[i, k] += 0.5 * dt * (fc[i, k] + fd[i, k]) / mass[i]
                pos[i, k] += dt * vel[i, k]
        _plain_forces(pos, vel, diam, mass, width, g, eps_w, b, fc, fd)
        for i in range(n):
            for k in range(2):
                vel[i, k] += 0.5 * dt * (fc[i, k] + fd[i, k]) / mass[i]
        worst = 0.0
        for i in range(n):
            worst = max(worst, math.sqrt(fc[i, 0] ** 2 + fc[i, 1] ** 2))
        if worst < fmax:
            return True, step, worst
    return False, max_steps, worst
