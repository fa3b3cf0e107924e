"""The cell's boundary as an object: the geometry every module asks instead of re-deriving it.

docs/model.md, section *Scene* (Cell). A boundary answers the geometric questions of the model:
the displacement between two disks, the gaps from a disk to the walls, the mirror image and the
images that identify one state, the trivial zero modes, and the numbers the scene derives from
the cell (the fmax floor, the largest contact frequency). :data:`BOUNDARIES` maps the value of
``Scene.boundary`` to its class; ``Scene.cell`` builds it. A new boundary (a periodic cell, say)
is one new class here and one line in :data:`BOUNDARIES`, plus its compiled geometry in the
kernels (see :func:`displacement` and :func:`wall_gaps`).

The compiled functions at the bottom are what the numba kernels call: they take plain numbers
(the width comes from :attr:`Walls.width`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit

__all__ = ["Walls", "BOUNDARIES", "displacement", "wall_gaps"]


@dataclass(frozen=True)
class Walls:
    """Walls at ``x = 0`` and ``x = width``, a floor at ``y = 0``, no ceiling, gravity along -y.

    Parameters
    ----------
    width : float
        Cell width ``L / sigma_s``.
    """

    width: float

    #: Names of the walls in the order of :meth:`wall_gaps` (and of the kernels' wall index).
    walls = ("left", "right", "bottom")
    #: Where each wall goes under the mirror image: left <-> right, the floor stays.
    mirror_walls = (1, 0, 2)
    #: Trivial zero modes of the dynamical matrix: none, the walls and the floor pin both
    #: translations (docs/model.md, *MS rule*).
    zero_modes = 0
    has_walls = True
    has_gravity = True

    @classmethod
    def from_scene(cls, scene) -> "Walls":
        """The boundary of a scene (its width)."""
        return cls(float(scene.width))

    # --- geometry ------------------------------------------------------------------------
    def wall_planes(self) -> tuple:
        """``(axis, sign, origin)`` of each wall: a centre's gap to it is ``sign x[axis] + origin``."""
        return ((0, 1.0, 0.0), (0, -1.0, self.width), (1, 1.0, 0.0))

    def displacement(self, a, b) -> np.ndarray:
        """Vector from disk centre(s) ``b`` to ``a`` (..., 2): the plain difference."""
        return np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)

    def wall_gaps(self, positions, floor: float = 0.0) -> np.ndarray:
        """Distances (..., 3) from centres to the walls: left ``x``, right ``width - x``, floor
        ``y - floor`` (the floor at height ``floor``)."""
        pos = np.asarray(positions, dtype=np.float64)
        return np.stack([pos[..., 0], self.width - pos[..., 0], pos[..., 1] - floor], axis=-1)

    def mirror(self, positions) -> np.ndarray:
        """The mirror image ``x -> width - x`` (a new array, any shape (..., 2))."""
        out = np.array(positions, dtype=np.float64)
        out[..., 0] = self.width - out[..., 0]
        return out

    def images(self, positions, mirror: bool) -> tuple:
        """The configurations that are one state with ``positions``: itself, and its mirror
        image when ``mirror`` (docs/model.md, *Mirror images*)."""
        pos = np.asarray(positions, dtype=np.float64)
        return (pos, self.mirror(pos)) if mirror else (pos,)

    def confine(self, positions, radius) -> np.ndarray:
        """``positions`` (n, 2) moved into the cell: every disk of radius ``radius`` (n,)
        inside the walls and above the floor (a new array)."""
        out = np.array(positions, dtype=np.float64)
        out[:, 0] = np.clip(out[:, 0], radius, self.width - radius)
        out[:, 1] = np.maximum(out[:, 1], radius)
        return out

    def folds(self, x: float) -> bool:
        """Whether a point at ``x`` is to be replaced by its mirror image to lie at
        ``x <= width / 2`` (docs/model.md, *Stiffness threshold*)."""
        return x > 0.5 * self.width

    # --- numbers the scene derives from the cell -------------------------------------------
    def fmax_floor(self, height: float, wall_energy: float) -> float:
        """Smallest reachable force threshold (docs/model.md, *Scene*, fmax floor).

        One ulp of a coordinate near ``max(width, height)`` moves the force of the stiffest
        contact (a small disk on a wall, ``4 eps_w / sigma_s^2``; a pair of small disks, 1) by
        that stiffness times the ulp.
        """
        stiffness = max(4.0 * wall_energy, 1.0)
        return stiffness * float(np.spacing(float(max(self.width, height))))

    def max_frequency(self, diameters, wall_energy: float) -> float:
        """Largest contact frequency ``sqrt(k / m_eff)`` over the wall and pair contacts present,
        with masses ``d^2`` (the area rule): ``4 eps_w / d^2`` on ``d^2`` for a wall,
        ``1 / s^2`` on the reduced mass for a pair."""
        d = np.unique(diameters)
        w2 = 0.0
        for a in d:
            w2 = max(w2, 4.0 * wall_energy / a**2 / a**2)
            for b in d:
                s = 0.5 * (a + b)
                mu = a * a * b * b / (a * a + b * b)
                w2 = max(w2, 1.0 / s**2 / mu)
        return math.sqrt(w2)


#: ``Scene.boundary`` value -> boundary class.
BOUNDARIES = {"walls": Walls}


# --- the compiled geometry the kernels use (plain numbers in, plain numbers out) -----------
@jit
def displacement(xi, yi, xj, yj):
    """Vector ``(dx, dy)`` from disk j to disk i in the walled cell: the plain difference."""
    return xi - xj, yi - yj


@jit
def wall_gaps(x, y, width, floor_y):
    """Distances from a centre to the left wall, the right wall and the floor (at ``floor_y``)."""
    return x, width - x, y - floor_y
