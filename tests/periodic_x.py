"""A boundary in one module: a cell periodic along x, with a floor at y = 0 and gravity.

This is all a new boundary takes (the walled cell, ``enumerate/_walls.py``, is the same shape):
the NumPy answers in a :class:`~mspackings.enumerate.Boundary` subclass, the same geometry
compiled, and one :func:`~mspackings.enumerate.register_boundary` call. Importing the module
makes ``Scene(..., boundary="periodic-x")`` valid; the deposition kernels, the random start, the
MS test (one trivial zero mode: the translation along x) and the network key then work on it
unchanged, and Delta R minimises over translations through :meth:`PeriodicX.images`. The
hard-disk vertex walk refuses it (``explorable`` False: its constraints are plain pair
differences), and measured catalogs are imported in the walled cell only.

Pairs interact through their nearest image, which is unique while every contact distance is
below half the width: the width must exceed twice the largest diameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import Boundary, jit, register_boundary


@dataclass(frozen=True)
class PeriodicX(Boundary):
    """Periodic along x with period ``width``; a floor at ``y = 0``; no side walls."""

    walls = ("bottom",)
    mirror_walls = (0,)
    translations = (0,)  # a rigid shift along x: the one trivial zero mode
    has_walls = True
    has_gravity = True
    explorable = False

    @classmethod
    def min_width(cls, diameters) -> tuple:
        twice = 2.0 * float(np.max(diameters))
        return twice, f"twice the largest diameter {twice:g}"

    def displacement(self, a, b) -> np.ndarray:
        d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
        d[..., 0] -= self.width * np.floor(d[..., 0] / self.width + 0.5)
        return d

    def wall_gaps(self, positions, floor: float = 0.0) -> np.ndarray:
        return np.asarray(positions, dtype=np.float64)[..., 1:2] - floor

    def mirror(self, positions) -> np.ndarray:
        out = np.array(positions, dtype=np.float64)
        out[..., 0] = np.mod(-out[..., 0], self.width)
        return out

    def images(self, positions, mirror: bool, reference=None) -> tuple:
        """Itself and its mirror image, each moved along x to lie nearest to ``reference``:
        for every disk j a shift that puts j on the reference's disk 0, then the mean x offset
        to each reference disk's nearest disk removed (exact for a translated copy; otherwise
        near the best translation, and Delta R over them an upper bound close to the minimum)."""
        base = super().images(positions, mirror)
        if reference is None:
            return base
        ref = np.asarray(reference, dtype=np.float64)
        out = []
        for image in base:
            for j in range(len(image)):
                moved = image.copy()
                moved[:, 0] += self.displacement(ref[0], image[j])[0]
                offset = self.displacement(ref[:, None, :], moved[None, :, :])
                nearest = np.argmin((offset ** 2).sum(axis=2), axis=1)
                moved[:, 0] += offset[np.arange(len(ref)), nearest, 0].mean()
                out.append(self.confine(moved, np.zeros(len(moved))))
        return tuple(out)

    def centroid(self, points) -> np.ndarray:
        """The circular mean along x (the cell's period), the plain mean along y."""
        p = np.asarray(points, dtype=np.float64)
        angle = 2.0 * np.pi * p[:, 0] / self.width
        x = np.arctan2(np.sin(angle).mean(), np.cos(angle).mean()) * self.width / (2.0 * np.pi)
        return np.array([np.mod(x, self.width), p[:, 1].mean()])

    def confine(self, positions, radius) -> np.ndarray:
        out = np.array(positions, dtype=np.float64)
        out[:, 0] = np.mod(out[:, 0], self.width)
        out[:, 1] = np.maximum(out[:, 1], radius)
        return out


# the compiled geometry; cell is Boundary.params, the tuple (width,)
@jit
def _displacement(cell, xi, yi, xj, yj):
    dx = xi - xj
    return dx - cell[0] * math.floor(dx / cell[0] + 0.5), yi - yj


@jit
def _wall_gaps(cell, x, y, floor_y):
    return (y - floor_y,)


@jit
def _wall_normals(cell):
    return ((1, 1.0, True),)


@jit
def _start_x(cell, a, u):
    return cell[0] * u


register_boundary("periodic-x", PeriodicX, displacement=_displacement,
                  wall_gaps=_wall_gaps, wall_normals=_wall_normals, start_x=_start_x)
