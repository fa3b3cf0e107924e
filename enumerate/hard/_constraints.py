"""The constraints of the hard-disk limit: gaps, contact normals and their Jacobian rows.

Every gap and every constraint row of the hard-disk walk is computed here, by the compiled
:func:`all_gaps` and :func:`gap_rows`: the NumPy side (:meth:`Constraints.evaluate`, used by
vertices, seeds and the carry to the soft scene) and the compiled tracer call the same code.
The walls are the cell's (``Scene.cell.wall_planes``), so a boundary with plane walls needs no
change here; a new kind of constraint is a new branch of :func:`gap_rows` and :func:`all_gaps`.

Numbering: the pairs ``(0, 1), (0, 2), ..., (n-2, n-1)`` first, then the cell's walls in the
order of ``wall_planes`` (left, right, bottom for :class:`~.._walls.Walls`) and the artificial
ceiling, each for disks ``0..n-1`` (:func:`constraint_labels`).
"""

from __future__ import annotations

import functools
import math
from collections import namedtuple

import numpy as np

from .._boundary import BOUNDARIES
from .._jit import jit
from .._walls import Walls

__all__ = ["Constraints", "constraints", "constraint_labels", "default_ceiling", "geometry",
           "side_constraint", "SIDES", "GAP_TOL", "NEWTON_TOL", "RANK_TOL"]

#: A gap below this (in units of sigma_s) counts as a contact: it is 1e4 times the Newton residual
#: and far below any gap a soft-disk packing resolves (overlaps there are of order gamma).
GAP_TOL = 1e-9
#: Newton stops when every active gap is below this (coordinates are O(1), so ~1e3 ulp).
NEWTON_TOL = 1e-12
#: Rows of the Jacobian are unit vectors; a singular value below this ratio means lost rank.
RANK_TOL = 1e-8

#: The side constraints of each disk, in index order: the walls of the model's cell
#: (:class:`~.._walls.Walls`, the one cell the walk supports) by its names and in the order of
#: its ``wall_planes``, then the artificial ceiling.
SIDES = Walls.walls + ("ceiling",)

#: The constraints of one scene and ceiling as the compiled code reads them. Pair ``k`` joins
#: disks ``pi[k] < pj[k]`` at contact distance ``contact[k]``; wall constraint ``w`` is
#: ``(wall_sign[w] * x[wall_coord[w]] + origin[w]) - radius[w]`` (``x`` the flat positions): the
#: centre's distance to the plane less the disk's radius, rounded as the soft kernels round
#: ``h - a_i`` with ``h`` the cell's compiled wall gap, so that a hard-disk contact and a soft
#: one are one number.
ConstraintArrays = namedtuple("ConstraintArrays",
                              ["pi", "pj", "contact", "origin", "radius", "wall_coord",
                               "wall_sign"])


def side_constraint(n: int, side: str, disk: int) -> int:
    """Index of the constraint between ``disk`` and ``side`` (one of :data:`SIDES`)."""
    return n * (n - 1) // 2 + SIDES.index(side) * n + disk


def default_ceiling(scene) -> float:
    """Height of the artificial ceiling: all diameters stacked, plus one."""
    return float(np.sum(scene.diameters)) + 1.0


@functools.lru_cache(maxsize=None)
def constraint_labels(n: int) -> tuple:
    """Names of the constraints in index order: ``("pair", i, j)`` then ``(side, i)``.

    Examples
    --------
    >>> constraint_labels(2)
    (('pair', 0, 1), ('left', 0), ('left', 1), ('right', 0), ('right', 1), ('bottom', 0), ('bottom', 1), ('ceiling', 0), ('ceiling', 1))
    """
    pairs = [("pair", i, j) for i in range(n) for j in range(i + 1, n)]
    sides = [(side, i) for side in SIDES for i in range(n)]
    return tuple(pairs + sides)


class Constraints:
    """The constraints of one scene and ceiling: index arrays, wall planes, and their evaluation."""

    def __init__(self, scene, ceiling: float):
        n = scene.n
        self.scene, self.ceiling, self.n = scene, float(ceiling), n
        self.labels = constraint_labels(n)
        self.i, self.j = (np.array(a, dtype=np.intp) for a in np.triu_indices(n, 1))
        self.n_pairs = len(self.i)
        self.size = self.n_pairs + len(SIDES) * n
        radius = 0.5 * scene.diameters
        # the boundary's walls (gap of a centre: sign x[axis] + origin), then the ceiling
        planes = scene.cell.wall_planes() + ((1, -1.0, float(ceiling)),)
        if len(planes) != len(SIDES):
            raise ValueError(f"boundary: the hard-disk walk needs {len(SIDES) - 1} plane walls "
                             f"({', '.join(SIDES[:-1])}), {scene.boundary!r} has {len(planes) - 1}")
        origin = np.repeat([origin for _, _, origin in planes], n)
        disks = np.arange(n)
        wall_coord = np.concatenate([2 * disks + axis for axis, _, _ in planes])
        wall_sign = np.repeat([sign for _, sign, _ in planes], n)
        self.arrays = ConstraintArrays(
            np.ascontiguousarray(self.i, dtype=np.int64), np.ascontiguousarray(self.j, dtype=np.int64),
            np.ascontiguousarray(0.5 * (scene.diameters[self.i] + scene.diameters[self.j])),
            np.ascontiguousarray(origin, dtype=np.float64),
            np.ascontiguousarray(np.tile(radius, len(planes)), dtype=np.float64),
            np.ascontiguousarray(wall_coord, dtype=np.int64),
            np.ascontiguousarray(wall_sign, dtype=np.float64))
        self.pair_index = -np.ones((n, n), dtype=np.intp)
        self.pair_index[self.i, self.j] = self.pair_index[self.j, self.i] = np.arange(self.n_pairs)
        self.grad_energy = np.zeros(2 * n)
        self.grad_energy[1::2] = scene.masses
        self._every_row = np.arange(self.size, dtype=np.int64)

    def evaluate(self, x):
        """Gaps (size,) and Jacobian (size, 2n) at flat coordinates ``x``."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        gaps = np.empty(self.size)
        jac = np.empty((self.size, x.shape[0]))
        gap_rows(x, self._every_row, self.size, self.arrays, jac, gaps)
        return gaps, jac


@functools.lru_cache(maxsize=64)
def geometry(scene, ceiling=None) -> Constraints:
    """The :class:`Constraints` of ``(scene, ceiling)`` (``None``: :func:`default_ceiling`)."""
    if not scene.cell.explorable:
        raise ValueError(f"boundary: the hard-disk vertex walk needs plane walls and plain pair "
                         f"differences; {scene.boundary!r} is not explorable (valid: "
                         f"{tuple(k for k, c in BOUNDARIES.items() if c.explorable)})")
    return Constraints(scene, default_ceiling(scene) if ceiling is None else ceiling)


def constraints(scene, positions, ceiling: float | None = None):
    """Gaps and their gradients for every constraint.

    Parameters
    ----------
    scene : Scene
    positions : array_like, shape (n, 2)
    ceiling : float or None
        Height of the artificial ceiling; ``None`` gives :func:`default_ceiling`.

    Returns
    -------
    gaps : ndarray, shape (m,)
        ``g`` of each constraint in the order of :func:`constraint_labels`.
    jacobian : ndarray, shape (m, 2n)
        ``dg / dx`` with coordinates ordered ``x_0, y_0, x_1, y_1, ...``.
    """
    return geometry(scene, ceiling).evaluate(np.asarray(positions, dtype=float).ravel())


# --- the compiled gaps and rows -------------------------------------------------------------

@jit
def all_gaps(x, cons, out):
    """Every gap at flat positions ``x`` into ``out``, in constraint order."""
    n_pairs = cons.pi.shape[0]
    for k in range(n_pairs):
        a = 2 * cons.pi[k]
        b = 2 * cons.pj[k]
        dx = x[a] - x[b]
        dy = x[a + 1] - x[b + 1]
        out[k] = math.sqrt(dx * dx + dy * dy) - cons.contact[k]
    for w in range(cons.origin.shape[0]):
        out[n_pairs + w] = (cons.wall_sign[w] * x[cons.wall_coord[w]] + cons.origin[w]) \
            - cons.radius[w]


@jit
def gap_rows(x, rows, n_rows, cons, jac, res):
    """Gradients ``jac[:n_rows]`` and gaps ``res[:n_rows]`` of ``rows[:n_rows]``; max |gap|.

    The maximum is NaN when a gap is.
    """
    n_pairs = cons.pi.shape[0]
    dim = x.shape[0]
    worst = 0.0
    for a in range(n_rows):
        k = rows[a]
        for col in range(dim):
            jac[a, col] = 0.0
        if k < n_pairs:
            i2 = 2 * cons.pi[k]
            j2 = 2 * cons.pj[k]
            dx = x[i2] - x[j2]
            dy = x[i2 + 1] - x[j2 + 1]
            dist = math.sqrt(dx * dx + dy * dy)
            if dist > 0.0:
                ux = dx / dist
                uy = dy / dist
            else:                        # coincident centres: no direction, a singular row
                ux = 0.0
                uy = 0.0
            jac[a, i2] = ux
            jac[a, i2 + 1] = uy
            jac[a, j2] = -ux
            jac[a, j2 + 1] = -uy
            g = dist - cons.contact[k]
        else:
            w = k - n_pairs
            jac[a, cons.wall_coord[w]] = cons.wall_sign[w]
            g = (cons.wall_sign[w] * x[cons.wall_coord[w]] + cons.origin[w]) - cons.radius[w]
        res[a] = g
        if abs(g) > worst or g != g:
            worst = abs(g)
    return worst


@jit
def closing_rate(x, t, k, cons):
    """Rate of change of constraint ``k`` along ``t`` up to a positive factor (no square root:
    only its sign is read)."""
    n_pairs = cons.pi.shape[0]
    if k < n_pairs:
        i2 = 2 * cons.pi[k]
        j2 = 2 * cons.pj[k]
        return ((x[i2] - x[j2]) * (t[i2] - t[j2])
                + (x[i2 + 1] - x[j2 + 1]) * (t[i2 + 1] - t[j2 + 1]))
    return cons.wall_sign[k - n_pairs] * t[cons.wall_coord[k - n_pairs]]
