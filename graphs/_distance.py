"""Distances between packings in configuration space (docs/model.md, Delta R)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from mspackings.enumerate import Boundary, Scene
from mspackings.stability import analyze

from ._fast import row_minimum, rows_minimum

__all__ = ["distance", "distance_from", "paired_distances", "nearest", "SAME_MICROSTATE"]

#: Delta R* of docs/model.md: two packings closer than this are one microstate.
SAME_MICROSTATE = 0.01


def _rattlers(scene, positions, rattlers):
    if rattlers is None:
        return analyze(scene, positions).rattlers
    r = np.asarray(rattlers, dtype=bool)
    if r.shape != (scene.n,):
        raise ValueError(f"rattlers must have shape ({scene.n},), got {r.shape}")
    return r


def _rattler_counts(species, rattlers) -> np.ndarray:
    """(..., 2): the rattlers of each species (small, large) of a mask or of a (R, n) stack;
    Delta R is defined between two packings only where these agree."""
    return np.stack([(rattlers & (species == s)).sum(axis=-1) for s in (0, 1)], axis=-1)


def _cost(scene, a, b, ra, rb):
    """Squared distances between non-rattlers of ``a`` and ``b`` (inf across species)."""
    species = scene.species
    sa, sb = species[~ra], species[~rb]
    cost = (scene.cell.displacement(a[~ra][:, None, :], b[~rb][None, :, :]) ** 2).sum(axis=2)
    cost[sa[:, None] != sb[None, :]] = np.inf
    return cost, sa, sb


def _assignment(cost, sa, sb) -> float:
    """Exact smallest assignment cost, one Hungarian problem per species."""
    total = 0.0
    for s in np.unique(sa):
        sub = cost[np.ix_(np.flatnonzero(sa == s), np.flatnonzero(sb == s))]
        r, c = linear_sum_assignment(sub)
        total += float(sub[r, c].sum())
    return total


def _squared_min(scene, a, b, ra, rb, mirror: bool) -> float:
    """Smallest squared distance over swaps of equal disks and, with ``mirror``, the mirror image.

    The sum of row minima of a cost matrix bounds every assignment from below; when the row
    minima fall on distinct disks that assignment attains the bound and is exact (the usual case
    for two packings of one microstate). An exact assignment is solved only for an image whose
    bound could still beat the best exact value found.
    """
    species = scene.species
    best, pending = math.inf, []
    images = scene.cell.images(b, mirror, reference=a)
    nearest = row_minimum(scene.cell.kernel_key)
    for m, image in enumerate(images):
        low, distinct = nearest(scene.cell.params, a, image, ra, rb, species)
        if distinct:
            best = min(best, low)
        else:
            pending.append((low, m))
    for low, m in sorted(pending):
        if low < best:
            best = min(best, _assignment(*_cost(scene, a, images[m], ra, rb)))
    return best


def distance(scene: Scene, a, b, *, rattlers_a=None, rattlers_b=None, mirror: bool = True) -> float:
    """Delta R between two packings, in sigma_s.

    The Euclidean norm of the 2N' coordinate difference over the non-rattlers, minimised over
    swaps of equal disks (an exact assignment problem per species) and, with ``mirror``, over
    the mirror image ``x -> width - x`` of ``b``; distances and images are the boundary's
    (``scene.cell``: a periodic cell adds its translations). Defined when the packings have the
    same rattlers up to swaps of equal disks (the same number of rattlers of each species);
    infinite otherwise.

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
    >>> from mspackings.enumerate import Boundary, Scene
    >>> scene = Scene(n=2, width=3.0, ratio=1.0)
    >>> a = [[0.5, 0.5], [2.0, 0.5]]
    >>> b = [[2.0, 0.5], [0.5, 0.6]]
    >>> none = [False, False]
    >>> round(distance(scene, a, b, rattlers_a=none, rattlers_b=none, mirror=False), 12)
    0.1
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    for name, p in (("a", a), ("b", b)):
        if p.shape != (scene.n, 2):
            raise ValueError(f"{name} must have shape ({scene.n}, 2), got {p.shape}")
    ra = _rattlers(scene, a, rattlers_a)
    rb = _rattlers(scene, b, rattlers_b)
    if np.any(_rattler_counts(scene.species, ra) != _rattler_counts(scene.species, rb)):
        return math.inf
    return math.sqrt(_squared_min(scene, a, b, ra, rb, mirror))


def distance_from(scene: Scene, a, *, rattlers_a=None, mirror: bool = True):
    """Delta R from one packing to many: ``f(b, rattlers_b)`` is ``distance(scene, a, b,
    rattlers_a=rattlers_a, rattlers_b=rattlers_b, mirror=mirror)``, with ``a``'s checks and
    arrays made once (a catalog compares every trial with its state's first packing).

    Examples
    --------
    >>> from mspackings.enumerate import Boundary, Scene
    >>> scene = Scene(n=2, width=3.0, ratio=1.0)
    >>> none = [False, False]
    >>> f = distance_from(scene, [[0.5, 0.5], [2.0, 0.5]], rattlers_a=none, mirror=False)
    >>> round(f([[2.0, 0.5], [0.5, 0.6]], none), 12)
    0.1
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != (scene.n, 2):
        raise ValueError(f"a must have shape ({scene.n}, 2), got {a.shape}")
    ra = _rattlers(scene, a, rattlers_a)
    counts = _rattler_counts(scene.species, ra)

    def f(b, rattlers_b=None) -> float:
        b = np.ascontiguousarray(b, dtype=np.float64)
        if b.shape != (scene.n, 2):
            raise ValueError(f"b must have shape ({scene.n}, 2), got {b.shape}")
        rb = _rattlers(scene, b, rattlers_b)
        if np.any(_rattler_counts(scene.species, rb) != counts):
            return math.inf
        return math.sqrt(_squared_min(scene, a, b, ra, rb, mirror))

    return f


def paired_distances(scene: Scene, a, b, rattlers_a, rattlers_b, *,
                     mirror: bool = True) -> np.ndarray:
    """Delta R of each pair of packings: ``out[r] = distance(scene, a[r], b[r],
    rattlers_a=rattlers_a[r], rattlers_b=rattlers_b[r], mirror=mirror)``, the same numbers.

    For a boundary whose images do not depend on the reference (a finite symmetry group: the
    packing and its mirror image) the row-minimum bounds of all pairs come from one compiled
    call per image, and only a pair whose best bound is not a permutation is solved exactly;
    other boundaries go pair by pair.

    Parameters
    ----------
    scene : Scene
    a, b : array_like
        (R, n, 2) packings.
    rattlers_a, rattlers_b : array_like of bool
        (R, n) rattler masks.
    mirror : bool
        Also minimise over mirror images.

    Returns
    -------
    numpy.ndarray
        (R,) Delta R, ``inf`` where the rattler sets differ.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    ra = np.ascontiguousarray(rattlers_a, dtype=bool)
    rb = np.ascontiguousarray(rattlers_b, dtype=bool)
    rows = a.shape[0] if a.ndim == 3 else -1
    for name, x, shape in (("a", a, (rows, scene.n, 2)), ("b", b, (rows, scene.n, 2)),
                           ("rattlers_a", ra, (rows, scene.n)),
                           ("rattlers_b", rb, (rows, scene.n))):
        if x.shape != shape:
            wanted = ", ".join(["R"] + [str(k) for k in shape[1:]])
            raise ValueError(f"{name} must have shape ({wanted}), got {x.shape}")
    out = np.full(rows, np.inf)
    species = scene.species
    same = np.all(_rattler_counts(species, ra) == _rattler_counts(species, rb), axis=1)
    if type(scene.cell).images is not Boundary.images:  # images that follow the reference
        for r in np.flatnonzero(same):
            out[r] = math.sqrt(_squared_min(scene, a[r], b[r], ra[r], rb[r], mirror))
        return out
    images = scene.cell.images(b, mirror)  # each (R, n, 2): a finite group acts row by row
    compiled = rows_minimum(scene.cell.kernel_key)
    best = np.full(rows, np.inf)
    pending = np.zeros(rows, dtype=bool)
    lows = []
    for image in images:
        low, distinct = np.empty(rows), np.empty(rows, dtype=bool)
        compiled(scene.cell.params, a, np.ascontiguousarray(image), ra, rb, species, low,
                 distinct)
        lows.append((low, distinct))
        best = np.where(distinct, np.minimum(best, low), best)
    for low, distinct in lows:  # a bound that is no permutation and could still beat the best
        pending |= ~distinct & (low < best)
    exact = same & pending
    for r in np.flatnonzero(exact):
        out[r] = math.sqrt(_squared_min(scene, a[r], b[r], ra[r], rb[r], mirror))
    quick = same & ~pending
    out[quick] = np.sqrt(best[quick])
    return out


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
