"""Eigenvector following to an index-1 saddle, compiled (:func:`._saddles.follow_mode`)."""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np

from mspackings.enumerate import jit
from mspackings.enumerate.compiled import conservative_forces, hessian, symmetric_eigen

#: Outcomes of :func:`_follow`.
SADDLE, OTHER_INDEX, NO_CONVERGENCE = 0, 1, 2


@jit
def _follow(start, direction, p, trust, max_iter, force, negative_tol, geometry, walls, gravity,
            damping):
    """Eigenvector following from ``start`` (a point just off a minimum) with ``direction``
    the mode followed first; see :func:`._saddles.follow_mode` for the step.

    Returns (outcome, point (n, 2), iterations): SADDLE when every disk's net force is below
    ``force`` in magnitude
    and exactly one eigenvalue of the Hessian is below ``-negative_tol`` times the largest
    magnitude, OTHER_INDEX when the forces vanish at another index, else NO_CONVERGENCE.
    """
    n = start.shape[0]
    m = 2 * n
    x = start.copy()
    fc = np.empty((n, 2))
    hess = np.empty((m, m))
    keep = np.ones(n, dtype=np.bool_)
    followed = direction.copy()
    step = np.empty(m)
    h = np.empty(m)
    f = np.empty(m)
    for it in range(max_iter):
        worst = conservative_forces(x, p, fc, geometry, walls, gravity, damping)
        hessian(x, p, 0.0, keep, hess, geometry, walls, gravity, damping)
        lam, vec = symmetric_eigen(hess)
        if worst < force * force:
            scale = max(abs(lam[0]), abs(lam[-1]))
            negative = 0
            for i in range(m):
                if lam[i] < -negative_tol * scale:
                    negative += 1
            return (SADDLE if negative == 1 else OTHER_INDEX), x, it
        t = 0
        best = -1.0
        for i in range(m):
            overlap = 0.0
            fi = 0.0
            for a in range(m):
                overlap += vec[a, i] * followed[a]
                fi -= vec[a, i] * fc[a // 2, a % 2]  # the gradient is minus the force
            f[i] = fi
            if abs(overlap) > best:
                best = abs(overlap)
                t = i
        sign = 0.0
        for a in range(m):
            sign += vec[a, t] * followed[a]
        sign = 1.0 if sign >= 0.0 else -1.0
        for i in range(m):
            root = math.sqrt(0.25 * lam[i] * lam[i] + f[i] * f[i])
            if i == t:
                # no gradient along a stiff mode (the start, exactly at the minimum): a full
                # step the way the mode has been followed
                up = root - 0.5 * lam[i]
                h[i] = f[i] / up if up > 0.0 else sign * trust
            else:
                down = root + 0.5 * lam[i]
                h[i] = -f[i] / down if down > 0.0 else 0.0
        size = 0.0
        for a in range(m):
            s = 0.0
            for i in range(m):
                s += vec[a, i] * h[i]
            step[a] = s
            size += s * s
        size = math.sqrt(size)
        cut = trust / size if size > trust else 1.0
        for a in range(m):
            followed[a] = sign * vec[a, t]
            x[a // 2, a % 2] += cut * step[a]
    return NO_CONVERGENCE, x, max_iter


@functools.cache
def saddle_kernels(geometry: int, walls: bool, gravity: bool, damping: bool) -> SimpleNamespace:
    """:func:`_follow` of one scene structure as ``follow(start, direction, p, trust, max_iter,
    force, negative_tol)``, the structure frozen in as compile-time literals."""
    K, W, G, D = int(geometry), bool(walls), bool(gravity), bool(damping)

    @jit
    def follow(start, direction, p, trust, max_iter, force, negative_tol):
        return _follow(start, direction, p, trust, max_iter, force, negative_tol, K, W, G, D)

    return SimpleNamespace(follow=follow)


def saddle_kernels_for(scene) -> SimpleNamespace:
    """:func:`saddle_kernels` of a scene's structure."""
    return saddle_kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity,
                          scene.damping > 0.0)
