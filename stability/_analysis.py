"""Hessian, dynamical matrix, rattlers and the MS test (docs/model.md, "Mechanical stability")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import (ZERO_TOLERANCE_EPS, ZERO_TOLERANCE_GAMMA, Scene, kernels_for,
                                  zero_tolerance)

from ._ms_kernel import ms_kernels_for

__all__ = ["hessian", "dynamical_matrix", "contacts", "analyze", "Analysis", "analyze_batch",
           "Analyses", "zero_tolerance",
           "RATTLER_WEIGHT", "ZERO_TOLERANCE_GAMMA", "ZERO_TOLERANCE_EPS", "FORCE_SLACK"]

#: A disk with fewer than three contacts is a rattler when its weight in the zero modes exceeds this.
RATTLER_WEIGHT = 1e-3
#: A packing is force-balanced when every net force is below FORCE_SLACK * fmax.
FORCE_SLACK = 1.0

NOT_BALANCED = "not force-balanced"
NEGATIVE = "negative eigenvalue"
ZERO_MODE = "non-rattler zero mode"
NO_DISK = "no non-rattler left"
#: The compiled MS test's outcome codes (:mod:`._ms_kernel`) as reasons.
_OUTCOMES = (None, NOT_BALANCED, NEGATIVE, ZERO_MODE, NO_DISK)


def _positions(scene: Scene, positions) -> np.ndarray:
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.shape != (scene.n, 2):
        raise ValueError(f"positions must have shape ({scene.n}, 2), got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions must be finite")
    return pos


def _contact_force(scene: Scene, contact_force):
    return scene.contact_force_threshold if contact_force is None else float(contact_force)


def _force_tolerance(scene: Scene, force_tolerance):
    return FORCE_SLACK * scene.fmax if force_tolerance is None else float(force_tolerance)


def hessian(scene: Scene, positions, *, contact_force: float | None = None,
            rattlers=None) -> np.ndarray:
    """Hessian (2n, 2n) of the pair and wall energy over the model's (docs/model.md) contacts.

    Analytic: for a pair, ``V'' n n^T + (V'/r)(I - n n^T)`` (stiffness and stress terms); for a
    wall, ``4 eps_w / d_i^2`` along its normal. Gravity is linear and adds nothing. Rows are
    ordered (x_0, y_0, x_1, y_1, ...).

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2).
    contact_force : float, optional
        Normal force a touch must exceed to count as a contact; default ``sqrt(fmax m_s g)``.
    rattlers : array_like of bool, optional
        (n,) disks whose contacts are left out (their rows and columns are then zero).
    """
    pos = _positions(scene, positions)
    keep = np.ones(scene.n, dtype=bool) if rattlers is None else ~np.asarray(rattlers, dtype=bool)
    out = np.empty((2 * scene.n, 2 * scene.n))
    kernels_for(scene).hessian(pos, scene.params, _contact_force(scene, contact_force), keep, out)
    return out


def dynamical_matrix(scene: Scene, positions, *, contact_force: float | None = None,
                     rattlers=None) -> np.ndarray:
    """Dynamical matrix ``D = M^(-1/2) H M^(-1/2)`` (2n, 2n), in eps / (m_s sigma_s^2).

    With ``rattlers``, the contacts of those disks are left out (see :func:`hessian`).
    """
    h = hessian(scene, positions, contact_force=contact_force, rattlers=rattlers)
    w = _root_masses(scene)
    return h * np.outer(w, w)


def contacts(scene: Scene, positions, *, contact_force: float | None = None):
    """Contacts whose normal force exceeds the contact threshold.

    Returns
    -------
    pairs : numpy.ndarray
        (P, 2) int, disk indices ``i < j``.
    walls : numpy.ndarray
        (W, 2) int, rows ``(disk, wall)``, the wall an index into ``scene.cell.walls`` (0 left,
        1 right, 2 bottom in the walled cell).
    pair_force, wall_force : numpy.ndarray
        Normal forces of those contacts.
    """
    pos = _positions(scene, positions)
    pairs, pair_force, walls, wall_force = kernels_for(scene).contact_list(
        pos, scene.params, _contact_force(scene, contact_force))
    return pairs, walls, pair_force, wall_force


@dataclass(frozen=True)
class Analysis:
    """The stability of one relaxed packing.

    Attributes
    ----------
    stable : bool
        Mechanically stable (MS).
    rattlers : numpy.ndarray
        (n,) bool.
    eigenvalues : numpy.ndarray
        Ascending eigenvalues of D over the non-rattlers (length 2 N'); empty when no
        non-rattler is left or the packing is not force-balanced.
    pair_contacts, wall_contacts : numpy.ndarray
        Contacts as returned by :func:`contacts` (all disks, rattlers included).
    reason : str or None
        Why it is not MS: "not force-balanced", "negative eigenvalue", "non-rattler zero mode",
        "no non-rattler left"; ``None`` when MS.
    max_force : float
        Largest net force on a disk.
    wall_names : tuple of str
        The boundary's wall names, indexed by the wall column of ``wall_contacts``.
    """

    stable: bool
    rattlers: np.ndarray
    eigenvalues: np.ndarray
    pair_contacts: np.ndarray
    wall_contacts: np.ndarray
    reason: str | None
    max_force: float
    wall_names: tuple = ("left", "right", "bottom")

    @property
    def n_rattlers(self) -> int:
        """Number of rattlers."""
        return int(self.rattlers.sum())

    def contact_set(self) -> frozenset:
        """Contacts between non-rattlers, ``(i, j)`` or ``(i, wall name)`` (``"left"``,
        ``"right"``, ``"bottom"`` in the walled cell)."""
        r = self.rattlers
        pairs = {(int(i), int(j)) for i, j in self.pair_contacts if not (r[i] or r[j])}
        names = self.wall_names
        return frozenset(pairs | {(int(i), names[w]) for i, w in self.wall_contacts if not r[i]})


@dataclass(frozen=True)
class Analyses:
    """The stability of a batch of relaxed packings (:func:`analyze_batch`): row b holds what
    :func:`analyze` gives for packing b, for the rows analysed.

    Attributes
    ----------
    analyzed, stable : numpy.ndarray
        (B,) bool: the rows analysed, and those that are MS.
    rattlers : numpy.ndarray
        (B, n) bool.
    eigenvalues : numpy.ndarray
        (B, 2n) ascending eigenvalues of D over the non-rattlers, NaN-padded (all NaN where
        there is no spectrum).
    max_force : numpy.ndarray
        (B,) largest net force (NaN in rows not analysed).
    reasons : tuple
        (B,) why a row is not MS (the strings of :class:`Analysis`), ``None`` where it is or
        where the row was not analysed.
    pair_start, pairs, wall_start, walls : numpy.ndarray
        The contacts of row b are ``pairs[pair_start[b]:pair_start[b + 1]]`` and
        ``walls[wall_start[b]:wall_start[b + 1]]`` (as :func:`contacts` gives them).
    wall_names : tuple of str
    """

    analyzed: np.ndarray
    stable: np.ndarray
    rattlers: np.ndarray
    eigenvalues: np.ndarray
    max_force: np.ndarray
    reasons: tuple
    pair_start: np.ndarray
    pairs: np.ndarray
    wall_start: np.ndarray
    walls: np.ndarray
    wall_names: tuple

    def contacts(self, row: int) -> tuple[np.ndarray, np.ndarray]:
        """(pairs, walls) of row ``row``."""
        return (self.pairs[self.pair_start[row]:self.pair_start[row + 1]],
                self.walls[self.wall_start[row]:self.wall_start[row + 1]])


def _sub(matrix: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """The rows and columns of ``matrix`` (2n, 2n) of the disks with ``keep``."""
    idx = np.repeat(2 * np.flatnonzero(keep), 2) + np.tile([0, 1], int(keep.sum()))
    return matrix[np.ix_(idx, idx)]


def _compiled_analysis(scene: Scene, pos, contact_force, force_tolerance) -> Analysis:
    """:func:`analyze` by the compiled MS test (:func:`._ms_kernel._stability`)."""
    tol = _force_tolerance(scene, force_tolerance)
    outcome, worst, pairs, walls, rattler, lam = ms_kernels_for(scene).stability(
        pos, scene.params, _root_masses(scene), float(scene.gamma),
        _contact_force(scene, contact_force), tol, RATTLER_WEIGHT)
    return Analysis(outcome == 0, rattler, lam, pairs, walls, _OUTCOMES[outcome], worst,
                    scene.cell.walls)


def _root_masses(scene: Scene) -> np.ndarray:
    # 1 / sqrt, never ** -0.5: numpy's pow is SVML's on an AVX-512 host and the C library's
    # elsewhere, which differ in the last bit (m = 1.252^2); sqrt and division are exact
    return np.repeat(1.0 / np.sqrt(scene.masses), 2)


def analyze_batch(scene: Scene, positions, use=None, *, contact_force: float | None = None,
                  force_tolerance: float | None = None) -> Analyses:
    """:func:`analyze` of a batch of packings in one compiled call.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (B, n, 2) relaxed positions.
    use : array_like of bool, optional
        (B,) rows to analyse (default all); the others are left out (e.g. unconverged trials,
        whose positions may be NaN).
    contact_force, force_tolerance : float, optional
        As for :func:`analyze`.

    Returns
    -------
    Analyses
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[1:] != (scene.n, 2):
        raise ValueError(f"positions must have shape (B, {scene.n}, 2), got {pos.shape}")
    b, n = pos.shape[0], scene.n
    use = np.ones(b, dtype=bool) if use is None else np.asarray(use, dtype=bool)
    if use.shape != (b,):
        raise ValueError(f"use must have shape ({b},), got {use.shape}")
    if not np.all(np.isfinite(pos[use])):
        raise ValueError("positions must be finite in the rows used")
    n_walls = len(scene.cell.walls) if scene.has_walls else 0
    outcome = np.full(b, -1, dtype=np.int64)
    max_force = np.full(b, np.nan)
    rattlers = np.zeros((b, n), dtype=bool)
    eigenvalues = np.full((b, 2 * n), np.nan)
    pair_start = np.zeros(b + 1, dtype=np.int64)
    wall_start = np.zeros(b + 1, dtype=np.int64)
    pairs = np.empty((b * (n * (n - 1) // 2), 2), dtype=np.int64)
    walls = np.empty((b * n * n_walls, 2), dtype=np.int64)
    tol = _force_tolerance(scene, force_tolerance)
    used_pairs, used_walls = ms_kernels_for(scene).stability_batch(
        pos, use, scene.params, _root_masses(scene), float(scene.gamma),
        _contact_force(scene, contact_force), tol, RATTLER_WEIGHT, outcome, max_force,
        rattlers, eigenvalues, pair_start, pairs, wall_start, walls)
    pairs, walls = pairs[:used_pairs], walls[:used_walls]
    reasons = tuple(_OUTCOMES[c] if c >= 0 else None for c in outcome)
    return Analyses(use.copy(), outcome == 0, rattlers, eigenvalues, max_force, reasons,
                    pair_start, pairs.reshape(-1, 2), wall_start, walls.reshape(-1, 2),
                    scene.cell.walls)


def analyze(scene: Scene, positions, *, contact_force: float | None = None,
            force_tolerance: float | None = None) -> Analysis:
    """Decide whether a relaxed packing is mechanically stable and give its spectrum.

    Follows docs/model.md: contacts are touches whose normal force exceeds ``sqrt(fmax m_s g)``; a
    negative eigenvalue of D over all disks means not MS; rattlers (fewer than three contacts and
    a weight above ``RATTLER_WEIGHT`` in the zero modes beyond the boundary's trivial ones) are
    removed round by round, D rebuilt each time; the packing is MS when D over the N'
    non-rattlers has its eigenvalues above lambda_0 beyond the boundary's trivial zero modes.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) relaxed positions.
    contact_force : float, optional
        Contact threshold; default the scene's ``sqrt(fmax m_s g)``.
    force_tolerance : float, optional
        Largest net force of a balanced packing; default ``FORCE_SLACK * scene.fmax``.

    Returns
    -------
    Analysis

    Examples
    --------
    A lone disk on the floor is a rattler, so nothing is left to be stable:

    >>> from mspackings.enumerate import Scene
    >>> scene = Scene(n=1, width=2.0)
    >>> result = analyze(scene, [[1.0, 0.5 - scene.gamma / 8]])
    >>> result.stable, result.reason, result.rattlers.tolist()
    (False, 'no non-rattler left', [True])
    """
    return _compiled_analysis(scene, _positions(scene, positions), contact_force, force_tolerance)
