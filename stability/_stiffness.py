"""Stiffness threshold gamma* of one MS packing (docs/model.md, "Stiffness threshold")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mspackings.enumerate import Scene, minimize

from ._analysis import analyze

__all__ = ["StiffnessPath", "stiffness_threshold", "MAX_LOG_STEP", "BISECTION_TOLERANCE",
           "REARRANGEMENT"]

#: Largest step in ln(gamma) while following a packing.
MAX_LOG_STEP = 0.02
#: Bisection stops when gamma_bad / gamma_good - 1 is below this.
BISECTION_TOLERANCE = 1e-3
#: A move larger than this in one step (Delta R* / 10) is a sudden rearrangement.
REARRANGEMENT = 1e-3
#: Upper end of the sweep (the largest gamma a Scene takes).
GAMMA_MAX = 1.0


@dataclass(frozen=True)
class StiffnessPath:
    """A packing followed in gamma.

    Attributes
    ----------
    gamma_star : float
        Smallest gamma on the way up from ``gamma_min`` at which the packing is not MS or moves
        by more than ``REARRANGEMENT`` in one step; ``inf`` if it survives to ``GAMMA_MAX``;
        NaN if it is lost on the way down (see ``reason``).
    gammas : numpy.ndarray
        (G,) the gammas of the upward path, ascending from ``gamma_min``, every one MS.
    centroids : numpy.ndarray
        (G, 2) centroid (x_c, y_c) of the non-rattlers at each of them, of the mirror image with
        x_c <= width / 2 at the scene's gamma.
    contact_changes : tuple
        ``(gamma, "gained" | "lost", contact)`` for contacts that appeared or vanished smoothly,
        a contact being ``(i, j)`` or ``(i, wall name)`` (:meth:`Analysis.contact_set`).
    reason : str
        What ended the path.
    """

    gamma_star: float
    gammas: np.ndarray
    centroids: np.ndarray
    contact_changes: tuple = field(default=())
    reason: str = ""


def stiffness_threshold(scene: Scene, positions, gamma_min: float = 1e-7) -> StiffnessPath:
    """Follow one MS packing down to ``gamma_min``, then up until it fails: its gamma*.

    At each step (at most ``MAX_LOG_STEP`` in ln gamma) the packing is re-relaxed from the
    previous one by :func:`mspackings.enumerate.minimize` and tested with :func:`analyze`. A
    failed step is halved until it succeeds or is shorter than ``BISECTION_TOLERANCE`` (relative):
    a smooth motion shrinks with the step, a sudden rearrangement or a loss of stability does
    not, so gamma* is found to that tolerance.

    Parameters
    ----------
    scene : Scene
        The scene the packing was made in (its gamma is the start of the path).
    positions : array_like
        (n, 2) an MS packing of ``scene``.
    gamma_min : float
        Bottom of the sweep, in (0, scene.gamma].

    Returns
    -------
    StiffnessPath
    """
    gamma_min = float(gamma_min)
    if not 0.0 < gamma_min <= scene.gamma:
        raise ValueError(f"gamma_min must be in (0, {scene.gamma:g}] (the scene's gamma), got {gamma_min!r}")
    pos = np.array(positions, dtype=np.float64)
    first = analyze(scene, pos)
    if not first.stable:
        return StiffnessPath(math.nan, np.zeros(0), np.zeros((0, 2)), (), f"not MS at the scene's gamma ({first.reason})")
    mobile = ~first.rattlers
    mirror = scene.cell.folds(scene.cell.centroid(pos[mobile])[0])
    changes: list = []
    last = [None, None]  # the last analysis's contact arrays, and its contact set

    def attempt(p, contacts, gamma):
        sc = scene.with_gamma(gamma)
        res = minimize(sc, p)
        if not res.converged:
            return None, None, "did not relax"
        a = analyze(sc, res.positions)
        if not a.stable:
            return None, None, f"not MS ({a.reason})"
        if np.any(a.rattlers & mobile):
            return None, None, "a disk became a rattler"
        if np.linalg.norm(res.positions[mobile] - p[mobile]) > REARRANGEMENT:
            return None, None, "rearranged"
        signature = (a.pair_contacts.tobytes(), a.wall_contacts.tobytes(), a.rattlers.tobytes())
        if signature != last[0]:  # the set is a function of these arrays
            last[:] = [signature, a.contact_set()]
        now = last[1]
        for c in sorted(now - contacts, key=str):
            changes.append((gamma, "gained", c))
        for c in sorted(contacts - now, key=str):
            changes.append((gamma, "lost", c))
        return res.positions, now, None

    def sweep(p, contacts, gamma, end, record):
        """Follow from gamma to end; steps halve on failure until BISECTION_TOLERANCE.

        Returns (positions, contacts, gamma reached, failing gamma or None, reason).
        """
        log_step = MAX_LOG_STEP
        sign = 1.0 if end > gamma else -1.0
        while (end - gamma) * sign > 0:
            new = gamma * math.exp(sign * log_step)
            new = min(new, end) if sign > 0 else max(new, end)
            q, c, why = attempt(p, contacts, new)
            if q is not None:
                p, contacts, gamma = q, c, new
                record(gamma, p)
                log_step = min(MAX_LOG_STEP, 2.0 * log_step)
            elif abs(math.log(new / gamma)) <= math.log1p(BISECTION_TOLERANCE):
                return p, contacts, gamma, new, why
            else:
                log_step = 0.5 * abs(math.log(new / gamma))
        return p, contacts, gamma, None, ""

    def centroid(p):
        c = scene.cell.centroid(p[mobile])
        return scene.cell.mirror(c) if mirror else c

    pos, contacts, gamma, bad, why = sweep(pos, first.contact_set(), scene.gamma, gamma_min,
                                           lambda g, p: None)
    if bad is not None:
        return StiffnessPath(math.nan, np.zeros(0), np.zeros((0, 2)), tuple(changes),
                             f"lost on the way down at gamma = {bad:.4g}: {why}")
    gammas, centroids = [gamma], [centroid(pos)]

    def record(g, p):
        gammas.append(g)
        centroids.append(centroid(p))

    pos, contacts, gamma, bad, why = sweep(pos, contacts, gamma, GAMMA_MAX, record)
    if bad is None:
        return StiffnessPath(math.inf, np.array(gammas), np.array(centroids), tuple(changes),
                             f"survived to gamma = {GAMMA_MAX:g}")
    return StiffnessPath(bad, np.array(gammas), np.array(centroids), tuple(changes), why)
