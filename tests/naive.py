"""Slow, obvious reference implementations of the model (docs/model.md), for tests only.

Nothing here is shared with the package: plain Python loops over the formulas as written.
"""

import itertools
import math

import numpy as np


def energy(pos, diam, mass, width, g, eps_w=2.0, walls=True):
    """Total potential energy: pair springs, wall springs, gravity."""
    e = 0.0
    n = len(pos)
    for i in range(n):
        if walls:
            e += mass[i] * g * pos[i][1]
        for j in range(i + 1, n):
            s = (diam[i] + diam[j]) / 2
            r = math.dist(pos[i], pos[j])
            if r < s:
                e += 0.5 * (1 - r / s) ** 2
        if walls:
            a = diam[i] / 2
            for h in (pos[i][0], width - pos[i][0], pos[i][1]):
                if h < a:
                    e += 0.5 * eps_w * (1 - h / a) ** 2
    return e


def fd_forces(pos, diam, mass, width, g, eps_w=2.0, h=1e-7, walls=True):
    """Forces as minus central finite differences of :func:`energy`."""
    return fd_minus_gradient(lambda p: energy(p, diam, mass, width, g, eps_w, walls), pos, h)


def fd_minus_gradient(energy_of, pos, h):
    """Minus the central finite differences (n, 2) of a function of positions (n, 2)."""
    pos = np.array(pos, dtype=float)
    out = np.zeros_like(pos)
    for i in range(len(pos)):
        for k in range(2):
            p, m = pos.copy(), pos.copy()
            p[i, k] += h
            m[i, k] -= h
            out[i, k] = -(energy_of(p) - energy_of(m)) / (2 * h)
    return out


def fd_hessian(forces_of, pos, h):
    """Hessian (2n, 2n) as minus central finite differences of a force function (n, 2) -> (n, 2),
    coordinates ordered x_0, y_0, x_1, ..."""
    pos = np.array(pos, dtype=float)
    out = np.empty((pos.size, pos.size))
    for c in range(pos.size):
        p, q = pos.copy(), pos.copy()
        p.flat[c] += h
        q.flat[c] -= h
        out[:, c] = -(forces_of(p) - forces_of(q)).ravel() / (2 * h)
    return out


def rejection_start(rng, diam, width, height):
    """Whole-configuration rejection, literally: draw all centres, reject on any overlap."""
    n = len(diam)
    a = np.asarray(diam) / 2
    while True:
        x = a + (width - 2 * a) * rng.random(n)
        y = a + (height - 2 * a) * rng.random(n)
        ok = all(math.hypot(x[i] - x[j], y[i] - y[j]) >= a[i] + a[j]
                 for i, j in itertools.combinations(range(n), 2))
        if ok:
            return np.stack([x, y], axis=1)


def one_by_one_start(rng, diam, width, height):
    """The biased sampler docs/model.md warns of: re-draw only the disk that overlaps."""
    n = len(diam)
    a = np.asarray(diam) / 2
    pos = np.zeros((n, 2))
    i = tries = 0
    while i < n:
        p = (a[i] + (width - 2 * a[i]) * rng.random(), a[i] + (height - 2 * a[i]) * rng.random())
        tries += 1
        if all(math.dist(p, pos[j]) >= a[i] + a[j] for j in range(i)):
            pos[i] = p
            i, tries = i + 1, 0
        elif tries > 10_000:  # the earlier disks left no room: start again
            i = tries = 0
    return pos


def rejection_starts(rng, diam, width, height, m, chunk=200_000):
    """``m`` starts by whole-configuration rejection, literally, vectorised over ``chunk``
    candidate configurations at a time."""
    a = np.asarray(diam) / 2
    i, j = np.triu_indices(len(a), 1)
    found, count = [], 0
    while count < m:
        x = a + (width - 2 * a) * rng.random((chunk, len(a)))
        y = a + (height - 2 * a) * rng.random((chunk, len(a)))
        ok = ((x[:, i] - x[:, j]) ** 2 + (y[:, i] - y[:, j]) ** 2 >= (a[i] + a[j]) ** 2).all(axis=1)
        found.append(np.stack([x[ok], y[ok]], axis=2))
        count += int(ok.sum())
    return np.concatenate(found)[:m]


def keep_half_starts(rng, diam, width, height, m, first):
    """A biased block sampler: the disks ``first`` are drawn apart once and kept, the others
    re-drawn until they fit among them (starting over only when 100,000 tries fail)."""
    a = np.asarray(diam) / 2
    n = len(a)
    kept = np.asarray(first)
    rest = np.array([k for k in range(n) if k not in set(first)])
    i, j = np.triu_indices(n, 1)
    out = []
    while len(out) < m:
        while True:
            px = a[kept] + (width - 2 * a[kept]) * rng.random(kept.size)
            py = a[kept] + (height - 2 * a[kept]) * rng.random(kept.size)
            if all(math.hypot(px[u] - px[v], py[u] - py[v]) >= a[kept[u]] + a[kept[v]]
                   for u, v in itertools.combinations(range(kept.size), 2)):
                break
        for _ in range(25):
            x = np.empty((4000, n))
            y = np.empty((4000, n))
            x[:, kept], y[:, kept] = px, py
            x[:, rest] = a[rest] + (width - 2 * a[rest]) * rng.random((4000, rest.size))
            y[:, rest] = a[rest] + (height - 2 * a[rest]) * rng.random((4000, rest.size))
            ok = ((x[:, i] - x[:, j]) ** 2 + (y[:, i] - y[:, j]) ** 2 >= (a[i] + a[j]) ** 2).all(
                axis=1)
            if ok.any():
                k = int(np.argmax(ok))
                out.append(np.stack([x[k], y[k]], axis=1))
                break
    return np.array(out)


def brute_distance(pos_a, pos_b, species, width, mirror=True):
    """Delta R by trying every permutation within species (and the mirror image)."""
    pos_a, pos_b = np.asarray(pos_a), np.asarray(pos_b)
    best = math.inf
    images = [pos_b]
    if mirror:
        m = pos_b.copy()
        m[:, 0] = width - m[:, 0]
        images.append(m)
    groups = [np.flatnonzero(species == s) for s in np.unique(species)]
    for image in images:
        for perms in itertools.product(*(itertools.permutations(g) for g in groups)):
            total = 0.0
            for g, p in zip(groups, perms):
                total += float(((pos_a[g] - image[list(p)]) ** 2).sum())
            best = min(best, total)
    return math.sqrt(best)
