"""Distances between packings in configuration space (MODEL.md, Delta R)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from mspackings.enumerate import Scene
from mspackings.stability import analyze

__all__ = ["distance", "nearest", "SAME_MICROSTATE"]

#: Delta R* of MODEL.md: two packings closer than this are one microstate.
SAME_MICROSTATE = 0.01


def _rattlers(scene, positions, rattlers):
    if rattlers is None:
        return analyze(scene, positions).rattlers
    r = np.asarray(rattlers, dtype=bool)
    if r.shape != (scene.n,):
        raise ValueError(f"rattlers must have shape ({scene.n},), got {r.shape}")
    return r


def _squared(scene, a, b, ra, rb, mirror_b: bool) -> float:
    """Smallest squared distance over swaps of equal disks (one assignment per species).

    Fast path: if every disk's nearest candidate of its species in ``b`` is a different disk,
    that assignment attains the sum of row minima, a lower bound of every assignment, so it is
    optimal; otherwise an exact assignment (Hungarian) per species.
    """
    if mirror_b:
        b = b.copy()
        b[:, 0] = scene.width - b[:, 0]
    species = scene.species
    pa, sa = a[~ra], species[~ra]
    pb, sb = b[~rb], species[~rb]
    cost = ((pa[:, None, :] - pb[None, :, :]) ** 2).sum(axis=2)
    cost[sa[:, None] != sb[None, :]] = np.inf
    best = cost.argmin(axis=1)
    if np.unique(best).size == best.size:
        return float(cost[np.arange(best.size), best].sum())
    total = 0.0
    for s in np.unique(sa):
        rows, cols = np.flatnonzero(sa == s), np.flatnonzero(sb == s)
        sub = cost[np.ix_(rows, cols)]
        r, c = linear_sum_assignment(sub)
        total += float(sub[r, c].sum())
    return total


def distance(scene: Scene, a, b, *, rattlers_a=None, rattlers_b=None, mirror: bool = True) -> float:
    """Delta R between two packings, in sigma_s.

    The Euclidean norm of the 2N' coordinate difference over the non-rattlers, minimised over
    swaps of equal disks (an exact assignment problem per species) and, with ``mirror``, over the
    mirror image ``x -> width - x`` of ``b``. Defined when the packings have the same rattlers up
    to swaps of equal disks (the same number of rattlers of each species); infinite otherwise.

    Parameters
    ----------
    scene : Scene
    a, b : array_like
        (n, 2) packings.
    rattlers_a, rattlers_b : array_like of bool, optional
        (n,) rattler masks; ``None`` asks :func:`mspackings.stability.analyze`.
    mirror : bool
        Also minimise over the mirror image.

    Examples
    --------
    >>> from mspackings.enumerate import Scene
    >>> scene = Scene(n=2, width=3.0, ratio=1.0)
    >>> a = [[0.5, 0.5], [2.0, 0.5]]
    >>> b = [[2.0, 0.5], [0.5, 0.6]]
    >>> none = [False, False]
    >>> round(distance(scene, a, b, rattlers_a=none, rattlers_b=none, mirror=False), 12)
    0.1
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    for name, p in (("a", a), ("b", b)):
        if p.shape != (scene.n, 2):
            raise ValueError(f"{name} must have shape ({scene.n}, 2), got {p.shape}")
    ra = _rattlers(scene, a, rattlers_a)
    rb = _rattlers(scene, b, rattlers_b)
    species = scene.species
    if np.any(np.bincount(species[ra], minlength=2) != np.bincount(species[rb], minlength=2)):
        return math.inf
    best = _squared(scene, a, b, ra, rb, False)
    if mirror:
        best = min(best, _squared(scene, a, b, ra, rb, True))
    return math.sqrt(best)


def nearest(scene: Scene, packing, packings, k: int = 2, *, rattlers=None, rattlers_of=None,
            mirror: bool = True):
    """The ``k`` packings of ``packings`` nearest to ``packing`` in Delta R.

    Parameters
    ----------
    scene : Scene
    packing : array_like
        (n, 2).
    packings : array_like
        (M, n, 2).
    k : int
        How many; fewer are returned when M < k.
    rattlers, rattlers_of : array_like of bool, optional
        (n,) and (M, n) rattler masks; ``None`` asks the stability package.
    mirror : bool
        Also minimise over mirror images.

    Returns
    -------
    indices : numpy.ndarray
        (k,) int, nearest first (ties broken by index).
    distances : numpy.ndarray
        (k,) Delta R, ``inf`` where the rattler sets differ.
    """
    packings = np.asarray(packings, dtype=np.float64)
    if packings.ndim != 3 or packings.shape[1:] != (scene.n, 2):
        raise ValueError(f"packings must have shape (M, {scene.n}, 2), got {packings.shape}")
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"k must be an integer >= 1, got {k!r}")
    r = _rattlers(scene, packing, rattlers)
    d = np.array([
        distance(scene, packing, p, rattlers_a=r,
                 rattlers_b=None if rattlers_of is None else rattlers_of[m], mirror=mirror)
        for m, p in enumerate(packings)])
    order = np.argsort(d, kind="stable")[:k]
    return order, d[order]
