"""Index-1 saddles of the soft energy next to a state, and the minima on their two sides.

From a state (a minimum of the soft energy U at the scene's gamma) eigenvector following climbs
along each stiff mode of the Hessian, both ways, to an index-1 saddle when the search converges
(docs/model.md, *Completeness at the scene's gamma*); each saddle found is left along its one
unstable mode, both ways, by damped dynamics, to the minima it joins. A state that no hard-disk
vertex continues is still joined by saddles to the states around it, so closing the catalog
under this search reaches it if some search from some state finds one of those saddles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import Deposition, Scene, kernels_for, relax, symmetric_eigen

from ._analysis import hessian
from ._saddle_kernel import SADDLE, saddle_kernels_for

__all__ = ["Saddle", "saddles_of", "follow_mode", "SADDLE_TRUST", "SADDLE_ITER", "SADDLE_FORCE"]

#: Largest step of one eigenvector-following iteration (in small diameters): a few times a
#: contact's overlap at the default gamma, so that a step crosses few contact changes.
SADDLE_TRUST = 0.02
#: First displacement off the minimum along the followed mode (there the gradient is zero and
#: the mode's step is undefined).
SADDLE_START = 1e-3
#: Iterations per search before it is given up (the searches from an N = 7 state that converge
#: take 9 to 400; allowing 3,000 adds one saddle in 28 searches).
SADDLE_ITER = 600
#: A saddle is taken when every force is below this (in the unit of fmax, k sigma_s): 5e-8 of a
#: small disk's weight at the default gamma, and far above the forces' round-off (1e-16).
SADDLE_FORCE = 1e-10
#: Displacement off a saddle along its unstable mode before the descent, each way.
DESCENT_PUSH = 1e-3
#: An eigenvalue below minus this times the largest magnitude is negative (the spectrum's
#: round-off is about 1e-13 of it; a saddle's unstable curvature is far above that).
NEGATIVE_TOL = 1e-9
#: Two saddles of one state are one when every coordinate agrees to this (in small diameters).
SAME_SADDLE = 1e-6


@dataclass(frozen=True)
class Saddle:
    """An index-1 saddle of the soft energy and the two minima it joins.

    ``positions`` (n, 2); ``energy`` U there (the barrier is ``energy`` minus a side's energy);
    ``sides`` the two descents (:class:`~mspackings.enumerate.Relaxed`), pushed off along the
    unstable mode one way and the other.
    """

    positions: np.ndarray
    energy: float
    sides: tuple


def follow_mode(scene: Scene, positions, direction, *, trust: float = SADDLE_TRUST,
                max_iter: int = SADDLE_ITER, force: float = SADDLE_FORCE):
    """Climb from a minimum along ``direction`` to an index-1 saddle (eigenvector following).

    The start is ``positions`` moved by ``SADDLE_START`` along ``direction``. Each iteration
    takes the eigenpairs (lambda_i, v_i) of the Hessian over every overlap and the gradient's
    components F_i = v_i . grad U, follows the mode t that overlaps most with the mode followed
    so far, and steps (the per-mode eigenvector-following step of Cerjan and Miller, as
    Wales's OPTIM takes it) uphill along it,
    ``h_t = F_t / (sqrt(lambda_t^2 / 4 + F_t^2) - lambda_t / 2)``, and downhill along every
    other, ``h_i = -F_i / (sqrt(lambda_i^2 / 4 + F_i^2) + lambda_i / 2)`` (the Newton step
    near a critical point, bounded where lambda_i is small or negative), the whole step cut to
    length ``trust``. Compiled (:mod:`._saddle_kernel`); the same iteration in NumPy is the
    tests' oracle.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) a minimum.
    direction : array_like
        (2n,) the mode to climb along, and which way.
    trust, max_iter, force : float, int, float
        Largest step (small diameters), iterations allowed, and the force below which a
        point is critical (the unit of fmax).

    Returns
    -------
    ndarray or None
        (n, 2) the saddle (forces below ``force``, exactly one negative eigenvalue), or None
        when the search ends at another index or does not converge in ``max_iter`` iterations.
    """
    pos = np.asarray(positions, dtype=float)
    followed = np.asarray(direction, dtype=float).ravel()
    followed = followed / np.linalg.norm(followed)
    start = pos + SADDLE_START * followed.reshape(pos.shape)
    outcome, x, _ = saddle_kernels_for(scene).follow(start, followed, scene.params, float(trust),
                                                     int(max_iter), float(force), NEGATIVE_TOL)
    return x if outcome == SADDLE else None


def saddles_of(scene: Scene, positions, protocol: Deposition | None = None) -> list[Saddle]:
    """The index-1 saddles that eigenvector following reaches from the minimum ``positions``
    along each of its stiff modes, both ways, each with the descents to its two sides.

    Modes whose eigenvalue is below 1e-9 of the largest (a rattler's, a free slider's) are not
    followed: moving a rattler changes no view of state identity. Saddles found twice are kept
    once.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) a minimum (an MS packing) of the scene.
    protocol : Deposition, optional
        The descents' dynamics (default ``Deposition()``).

    Returns
    -------
    list of Saddle
    """
    n = scene.n
    k, p = kernels_for(scene), scene.params
    x0 = np.asarray(positions, dtype=float)
    # the Hessian over every overlap (U's curvature), and the package's own eigensolver, so
    # that the modes tried, their order and signs (and so the catalog's state numbers) are the
    # same on every host
    lam, vec = symmetric_eigen(hessian(scene, x0, contact_force=0.0))
    zero = NEGATIVE_TOL * np.abs(lam).max()
    found: list[np.ndarray] = []
    out = []
    for mode in np.flatnonzero(lam > zero):
        for sign in (1.0, -1.0):
            saddle = follow_mode(scene, x0, sign * vec[:, mode])
            if saddle is None or any(np.abs(saddle - s).max() < SAME_SADDLE for s in found):
                continue
            found.append(saddle)
            unstable = symmetric_eigen(hessian(scene, saddle, contact_force=0.0))[1][:, 0]
            unstable = unstable.reshape(n, 2)
            sides = tuple(relax(scene, saddle + s * DESCENT_PUSH * unstable, protocol)
                          for s in (1.0, -1.0))
            out.append(Saddle(saddle, float(k.potential_energy(saddle, p)), sides))
    return out

