"""The MS test of docs/model.md in NumPy, round by round: the reference the compiled test
(``stability/_ms_kernel.py``) is held to.

It builds on the package's contact list, dynamical matrix and eigensolver (each tested against
finite differences and LAPACK on its own) and writes the rattler rounds, the trivial modes of
the heaviest cluster and the decision out plainly: scipy's connected components, NumPy's
projections, the weight rule as the model states it.
"""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from mspackings.enumerate import kernels_for, symmetric_eigen, zero_tolerance
from mspackings.stability import Analysis, contacts, dynamical_matrix
from mspackings.stability._analysis import (FORCE_SLACK, NEGATIVE, NO_DISK, NOT_BALANCED,
                                            RATTLER_WEIGHT, ZERO_MODE, _sub)
from tolerances import EIGENSOLVER_EPS


def trivial_modes(scene, pairs, active) -> np.ndarray:
    """The boundary's trivial zero modes over the active disks (2 N_active, k), as the motion
    of the heaviest cluster of touching disks.

    A translation of the whole cell's content is trivial, but with a rattler present the zero
    modes also hold the rattler's own motion, and which combination is "the" translation is a
    choice: the projector onto the whole content's translation leaves every backbone disk a
    weight ``m_i m_r / (M_backbone M)``, above ``RATTLER_WEIGHT``. The backbone's frame is the
    physical one (a rattler is what moves against the rest): the translation of the heaviest
    connected cluster of the active disks' pair contacts, which is a zero mode because no
    contact ties it to the other disks (the boundary's walls resist no trivial mode). A lone
    disk is no cluster (however heavy, it is what moves against a touching pair): when no two
    disks touch nothing is discounted.
    """
    idx = np.flatnonzero(active)
    where = np.full(scene.n, -1)
    where[idx] = np.arange(idx.size)
    linked = pairs[active[pairs[:, 0]] & active[pairs[:, 1]]]
    graph = coo_matrix((np.ones(len(linked)), (where[linked[:, 0]], where[linked[:, 1]])),
                       shape=(idx.size, idx.size))
    _, label = connected_components(graph, directed=False)
    mass = scene.masses[idx]
    out = np.zeros((2 * idx.size, scene.cell.zero_modes))
    cluster_mass = np.bincount(label, weights=mass).astype(float)  # float even with no disk
    cluster_mass[np.bincount(label) < 2] = -np.inf  # a lone disk is no backbone
    if not np.isfinite(cluster_mass).any():
        return out  # no two disks touch: each lone disk moves against the others, none is kept
    cluster = label == np.argmax(cluster_mass)
    rows = np.repeat(2 * np.flatnonzero(cluster), 2) + np.tile([0, 1], int(cluster.sum()))
    out[rows] = scene.cell.trivial_modes(mass[cluster])
    return out


def find_rattlers(scene, pos, contact_force, pairs, walls, eig):
    """Remove rattlers round by round (the model's (docs/model.md) gravity-correct rule).

    ``eig`` is the decomposition of D over all disks (round 0). Returns the rattler mask and the
    ascending eigenvalues of D over the rest (None if none left).
    """
    n = scene.n
    rattler = np.zeros(n, dtype=bool)
    while True:
        active = ~rattler
        if not active.any():
            return rattler, None
        if rattler.any():
            dmat = dynamical_matrix(scene, pos, contact_force=contact_force, rattlers=rattler)
            lam, vec = symmetric_eigen(_sub(dmat, active))
        else:
            lam, vec = eig
        count = np.bincount(pairs[active[pairs[:, 0]] & active[pairs[:, 1]]].ravel(), minlength=n)
        count += np.bincount(walls[:, 0], minlength=n)
        lam0 = zero_tolerance(scene.gamma, max(abs(lam[0]), abs(lam[-1])))
        zero = np.abs(lam) < lam0
        weight = (vec[:, zero] ** 2).sum(axis=1)
        if scene.cell.zero_modes:  # the boundary's own zero modes (a translation) move no rattler
            weight = weight - (trivial_modes(scene, pairs, active) ** 2).sum(axis=1)
        weight = weight.reshape(-1, 2).sum(axis=1)
        idx = np.flatnonzero(active)
        new = idx[(count[idx] < 3) & (weight > RATTLER_WEIGHT)]
        if new.size == 0:
            return rattler, lam
        rattler[new] = True




def numpy_analysis(scene, pos, contact_force, force_tolerance) -> Analysis:
    """``analyze`` in NumPy, round by round; any boundary (its trivial modes discounted)."""
    names = scene.cell.walls
    fc = np.empty_like(pos)
    worst = float(np.sqrt(kernels_for(scene).conservative_forces(pos, scene.params, fc)))
    pairs, walls, _, _ = contacts(scene, pos, contact_force=contact_force)
    no_rattlers = np.zeros(scene.n, dtype=bool)
    empty = np.zeros(0)
    tol = (FORCE_SLACK * scene.fmax if force_tolerance is None else float(force_tolerance))
    if not worst < tol:
        return Analysis(False, no_rattlers, empty, pairs, walls, NOT_BALANCED, worst, names)
    eig = symmetric_eigen(dynamical_matrix(scene, pos, contact_force=contact_force))
    lam_all = eig[0]
    if lam_all[0] < -zero_tolerance(scene.gamma, max(abs(lam_all[0]), abs(lam_all[-1]))):
        return Analysis(False, no_rattlers, empty, pairs, walls, NEGATIVE, worst, names)
    rattler, lam = find_rattlers(scene, pos, contact_force, pairs, walls, eig)
    if lam is None:
        return Analysis(False, rattler, empty, pairs, walls, NO_DISK, worst, names)
    lam0 = zero_tolerance(scene.gamma, max(abs(lam[0]), abs(lam[-1])))
    if lam[0] < -lam0:
        return Analysis(False, rattler, lam, pairs, walls, NEGATIVE, worst, names)
    # beyond the boundary's trivial zero modes
    if lam.size <= scene.cell.zero_modes or lam[scene.cell.zero_modes] <= lam0:
        return Analysis(False, rattler, lam, pairs, walls, ZERO_MODE, worst, names)
    return Analysis(True, rattler, lam, pairs, walls, None, worst, names)


def assert_same_analysis(a, b):
    """Equal analyses; eigenvalues to what two backward-stable eigensolvers of the same matrix
    may differ by (:data:`tolerances.EIGENSOLVER_EPS`)."""
    assert (a.stable, a.reason, a.max_force) == (b.stable, b.reason, b.max_force)
    for name in ("rattlers", "pair_contacts", "wall_contacts"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.eigenvalues.shape == b.eigenvalues.shape
    if a.eigenvalues.size:
        scale = np.abs(b.eigenvalues).max()
        assert np.abs(a.eigenvalues - b.eigenvalues).max() <= \
            EIGENSOLVER_EPS * np.finfo(float).eps * scale
