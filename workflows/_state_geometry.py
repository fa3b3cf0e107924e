"""The report's geometry and physics: centroids, Delta R between states, the matching of two
catalogs' states and the model-stability check of the unmatched ones (docs/model.md).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from mspackings.enumerate import Scene, relax
from mspackings.graphs import SAME_MICROSTATE, distance
from mspackings.stability import analyze

from ._store import StoreError

#: Pairs of distinct states sampled at most for the distribution of Delta R between states.
MAX_PAIRS = 100_000


def centroids(scene, positions, rattlers):
    """(S, 2) the centroid of each state's non-rattlers, as its mirror image with x_c <= L/2."""
    out = np.empty((len(positions), 2))
    for k, (p, r) in enumerate(zip(positions, rattlers)):
        c = scene.cell.centroid(p[~r])
        out[k] = scene.cell.mirror(c) if scene.cell.folds(c[0]) else c
    return out


def state_distances(scene, cat, mirror, seed=0):
    """Delta R between pairs of distinct states: all pairs, or ``MAX_PAIRS`` drawn at random.

    Returns ``distances, pairs_used, pairs_total``.
    """
    st = cat.states
    s = len(st["count"])
    pairs = s * (s - 1) // 2
    if pairs <= MAX_PAIRS:
        idx = [(i, j) for i in range(s) for j in range(i)]
    else:
        rng = np.random.default_rng(seed)
        i = rng.integers(0, s, MAX_PAIRS)
        j = rng.integers(0, s - 1, MAX_PAIRS)
        j = np.where(j >= i, j + 1, j)
        idx = list(zip(i.tolist(), j.tolist()))
    d = np.array([distance(scene, st["positions"][i], st["positions"][j], rattlers_a=st["rattlers"][i],
                           rattlers_b=st["rattlers"][j], mirror=mirror) for i, j in idx])
    return d, len(idx), pairs


def same_system(sa: dict, sb: dict):
    """The two scenes of two stores, or a StoreError when their disks differ."""
    a, b = Scene.from_dict(sa), Scene.from_dict(sb)
    if a.n != b.n or not np.array_equal(a.diameters, b.diameters):
        raise StoreError(f"the stores hold different systems (n {a.n} and {b.n}, ratio "
                         f"{a.ratio:g} and {b.ratio:g}); compare needs the same disks")
    return a, b


def distance_matrix(scene, sa, sb, mirror, all_disks):
    """(S_A, S_B) Delta R between the states of A and of B in ``scene``.

    With ``all_disks`` (a measured catalog knows no rattlers) Delta R runs over all disks on
    both sides.
    """
    na, nb = len(sa["count"]), len(sb["count"])
    none = np.zeros(scene.n, dtype=bool)
    dist = np.full((na, nb), np.inf)
    for i in range(na):
        for j in range(nb):
            dist[i, j] = distance(scene, sa["positions"][i], sb["positions"][j],
                                  rattlers_a=none if all_disks else sa["rattlers"][i],
                                  rattlers_b=none if all_disks else sb["rattlers"][j],
                                  mirror=mirror)
    return dist


def match_states(dist):
    """The one-to-one matching of minimal total Delta R, kept where Delta R < Delta R*.

    Returns ``match`` (state of A -> state of B), and each A state's nearest and next-nearest
    Delta R to B (inf where B has too few states).
    """
    na, nb = dist.shape
    srt = np.sort(dist, axis=1)
    d_n = srt[:, 0] if nb else np.full(na, np.inf)
    d_nn = srt[:, 1] if nb > 1 else np.full(na, np.inf)
    cost = np.where(np.isfinite(dist), dist, 1e9)
    rows, cols = linear_sum_assignment(cost) if na and nb else (np.zeros(0, int), np.zeros(0, int))
    good = dist[rows, cols] < SAME_MICROSTATE
    return dict(zip(rows[good].tolist(), cols[good].tolist())), d_n, d_nn


def count_not_ms(scene, sa, states) -> int:
    """How many of A's ``states`` are not mechanically stable in ``scene`` after relaxing."""
    not_ms = 0
    for i in states:
        if "model_stable" in sa:  # a measured catalog relaxed its states in the model already
            not_ms += int(not sa["model_stable"][i])
            continue
        res = relax(scene, sa["positions"][i])
        if not (res.converged and analyze(scene, res.positions).stable):
            not_ms += 1
    return not_ms
