"""The model's boundary: walls at ``x = 0`` and ``x = width``, a floor at ``y = 0``, no ceiling.

docs/model.md, section *Scene* (Cell). One module, as every boundary: the NumPy answers
(:class:`Walls`), the compiled geometry the kernels use (plain numbers in, plain numbers out;
each keeps the floating-point expression the kernels always used, so trajectories are
bit-identical), and the :func:`~._boundary.register` call at the bottom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._boundary import Boundary, register
from ._jit import jit

__all__ = ["Walls"]


@dataclass(frozen=True)
class Walls(Boundary):
    """Walls at ``x = 0`` and ``x = width``, a floor at ``y = 0``, no ceiling, gravity along -y.

    Parameters
    ----------
    width : float
        Cell width ``L / sigma_s``.
    """

    #: Names of the walls in the order of :meth:`wall_gaps` (and of the kernels' wall index).
    walls = ("left", "right", "bottom")
    #: Where each wall goes under the mirror image: left <-> right, the floor stays.
    mirror_walls = (1, 0, 2)
    #: Axes of the trivial zero modes (rigid shifts) of the dynamical matrix: none, the walls
    #: and the floor pin both translations (docs/model.md, *MS rule*).
    translations = ()
    has_walls = True
    has_gravity = True
    explorable = True

    def wall_planes(self) -> tuple:
        """``(axis, sign, origin)`` of each wall: a centre's gap to it is ``sign x[axis] + origin``."""
        return ((0, 1.0, 0.0), (0, -1.0, self.width), (1, 1.0, 0.0))

    def centre_range(self, radius: float) -> tuple:
        """``(radius, width - radius, radius)``: a centre between the walls, above the floor."""
        return radius, self.width - radius, radius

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

    def confine(self, positions, radius) -> np.ndarray:
        """``positions`` (n, 2) moved into the cell: every disk of radius ``radius`` (n,)
        inside the walls and above the floor (a new array)."""
        out = np.array(positions, dtype=np.float64)
        out[:, 0] = np.clip(out[:, 0], radius, self.width - radius)
        out[:, 1] = np.maximum(out[:, 1], radius)
        return out


# --- the compiled geometry (cell: the tuple (width,) of Boundary.params) ------------------------
@jit
def _displacement(cell, xi, yi, xj, yj):
    """Vector ``(dx, dy)`` from disk j to disk i: the plain difference."""
    return xi - xj, yi - yj


@jit
def _wall_gaps(cell, x, y, floor_y):
    """Distances from a centre to the left wall, the right wall and the floor (at ``floor_y``)."""
    return x, cell[0] - x, y - floor_y


@jit
def _wall_normals(cell):
    """Inward normals: left +x, right -x, the floor +y (the one that moves with the floor)."""
    return (0, 1.0, False), (0, -1.0, False), (1, 1.0, True)


@jit
def _start_x(cell, a, u):
    """A centre uniform in ``[a, width - a]``."""
    return a + (cell[0] - 2.0 * a) * u


register("walls", Walls, displacement=_displacement, wall_gaps=_wall_gaps,
         wall_normals=_wall_normals, start_x=_start_x)
