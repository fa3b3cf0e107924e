"""Eigenvector following written with NumPy's LAPACK eigensolver, an oracle for the compiled
:func:`mspackings.stability.follow_mode`.

The iteration is written again from its formulas (docs/model.md, *Completeness at the scene's
gamma*), vectorised where the kernel loops; the force field and Hessian are the package's
kernels, which the tests check against finite differences of :func:`naive.energy` on their own.
"""

import numpy as np

from mspackings.enumerate import kernels_for


def follow_mode(scene, positions, direction, trust, max_iter, force, start=1e-3):
    """The saddle (n, 2) that the per-mode step reaches, or None (see the package's)."""
    n = scene.n
    k, p = kernels_for(scene), scene.params
    followed = np.asarray(direction, dtype=float).ravel()
    followed = followed / np.linalg.norm(followed)
    x = np.asarray(positions, dtype=float).ravel() + start * followed
    for _ in range(max_iter):
        fc = np.empty((n, 2))
        k.conservative_forces(x.reshape(n, 2), p, fc)
        hess = np.empty((2 * n, 2 * n))
        k.hessian(x.reshape(n, 2), p, 0.0, np.ones(n, dtype=bool), hess)
        lam, vec = np.linalg.eigh(hess)
        grad = -fc.ravel()
        if (fc ** 2).sum(axis=1).max() < force ** 2:  # every disk's net force
            negative = int((lam < -1e-9 * np.abs(lam).max()).sum())
            return x.reshape(n, 2) if negative == 1 else None
        t = int(np.argmax(np.abs(vec.T @ followed)))
        way = 1.0 if vec[:, t] @ followed >= 0 else -1.0
        f = vec.T @ grad
        h = np.zeros(2 * n)
        for i in range(2 * n):
            root = np.sqrt(0.25 * lam[i] ** 2 + f[i] ** 2)
            if i == t:
                h[i] = f[i] / (root - 0.5 * lam[i]) if root - 0.5 * lam[i] > 0 else way * trust
            elif root + 0.5 * lam[i] > 0:
                h[i] = -f[i] / (root + 0.5 * lam[i])
        step = vec @ h
        if np.linalg.norm(step) > trust:
            step *= trust / np.linalg.norm(step)
        followed = way * vec[:, t]
        x = x + step
    return None
