"""Slow, obvious reference implementations of the model (docs/model.md), for tests only.

Nothing here is shared with the package: plain Python loops over the formulas as written. The
hard-disk limit's oracles are in :mod:`naive.hard` (re-exported here).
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


# --- analytic rest positions, the plain integrator, the moving floor, estimators, graphs,
# and the random inputs of the finite-difference comparisons ----------------------------------

def floor_rest_height(diam, load, g, eps_w=2.0):
    """Height of the centre of a disk of diameter ``diam`` resting on the floor and carrying
    the weight of the mass ``load`` (its own and what rests on it): the floor's force
    ``eps_w (1 - y / a) / a`` equals ``load g``, a = diam / 2 (elementwise)."""
    a = np.asarray(diam) / 2
    return a * (1 - np.asarray(load) * g * a / eps_w)


def pair_rest_distance(s, load, g):
    """Centre distance of a pair of contact distance ``s`` carrying the weight of the mass
    ``load`` straight down: the pair force ``(1 - r / s) / s`` equals ``load g``."""
    return s * (1 - s * load * g)


def balanced_column(width, g, eps_w=2.0):
    """Two unit disks stacked on the floor at mid-width, exactly in force balance: the floor
    carries both weights, the pair the top one. The top disk balanced on the bottom one is a
    saddle: the pair's stress term gives it a negative lateral stiffness."""
    h = floor_rest_height(1.0, 2.0, g, eps_w)
    x = 0.5 * width
    return np.array([[x, h], [x, h + pair_rest_distance(1.0, 1.0, g)]])


def velocity_verlet(total_force, pos, vel, inv_mass, dt, steps):
    """``steps`` steps of velocity Verlet as one plain loop, the forces after each drift taken
    at the half-kicked velocity (as a damping force must be). ``total_force(x, v)`` returns
    the (n, 2) total force; returns the positions and velocities."""
    x, v = np.array(pos, dtype=float), np.array(vel, dtype=float)
    f = total_force(x, v)
    for _ in range(steps):
        v += 0.5 * dt * f * inv_mass
        x += dt * v
        f = total_force(x, v)
        v += 0.5 * dt * f * inv_mass
    return x, v


def moving_floor_energy(pos, vel, diam, mass, width, g, floor_y, eps_w=2.0):
    """Mechanical energy with the floor at height ``floor_y``: the fixed-floor model with every
    disk lowered by ``floor_y``, plus ``m g floor_y`` for each disk (gravity's zero stays at
    y = 0), plus the kinetic energy."""
    shifted = np.asarray(pos) - [0.0, floor_y]
    mass = np.asarray(mass)
    return (energy(shifted, diam, mass, width, g, eps_w) + floor_y * g * mass.sum()
            + 0.5 * float(np.sum(mass[:, None] * np.asarray(vel) ** 2)))


def wilson_interval(k, n, z):
    """The Wilson score interval of k successes in n trials, in closed form."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def isomorphic(a, b, mirror=True):
    """Whether two contact networks are isomorphic, disks matched by species and walls by name
    (left and right as one, the mirror, when ``mirror``): networkx's VF2 search."""
    import networkx as nx

    def coloured(g):
        h = g.copy()
        for v, d in h.nodes(data=True):
            side = mirror and v in ("left", "right")
            d["_c"] = ("disk", d["species"]) if d["kind"] == "disk" else \
                ("wall", "side" if side else v)
        return h

    return nx.is_isomorphic(coloured(a), coloured(b), node_match=lambda x, y: x["_c"] == y["_c"])


def small_disk_between_walls(g):
    """Whether a small disk (species 0) of a contact network touches both side walls."""
    return any(d["kind"] == "disk" and d["species"] == 0 and {"left", "right"} <= set(g.adj[v])
               for v, d in g.nodes(data=True))


def away_from_edges(rng, diam, width, edge, top, margin, overlaps):
    """A random configuration with at least ``overlaps`` overlapping pairs, every pair distance
    and wall gap farther than ``margin`` from its contact edge (where the forces have a kink,
    which a finite difference must not straddle): x in [edge, width - edge], y in [edge, top]."""
    diam = np.asarray(diam)
    n = diam.size
    s = 0.5 * (diam[:, None] + diam[None])
    iu = np.triu_indices(n, 1)
    while True:
        pos = np.stack([rng.uniform(edge, width - edge, n), rng.uniform(edge, top, n)], axis=1)
        r = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        h = np.concatenate([pos[:, 0], width - pos[:, 0], pos[:, 1]]) - np.tile(diam / 2, 3)
        if np.abs(r - s)[iu].min() > margin and np.abs(h).min() > margin and \
                (r < s)[iu].sum() >= overlaps:
            return pos


def spectral_states(converged, stable, eigenvalues, tol=1e-6):
    """States by the model's (docs/model.md) spectral rule, written plainly: each MS trial joins
    the lowest-numbered state whose first spectrum has its length and every eigenvalue within
    ``tol``; -2 for an unconverged trial, -1 for one not MS. ``eigenvalues`` NaN-padded rows."""
    firsts, out = [], []
    for row in range(len(converged)):
        if not converged[row]:
            out.append(-2)
            continue
        if not stable[row]:
            out.append(-1)
            continue
        lam = eigenvalues[row][~np.isnan(eigenvalues[row])]
        match = [k for k, f in enumerate(firsts)
                 if f.size == lam.size and np.all(np.abs(f - lam) < tol)]
        if not match:
            firsts.append(lam)
            match = [len(firsts) - 1]
        out.append(match[0])
    return np.array(out)
