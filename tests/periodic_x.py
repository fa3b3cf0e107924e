"""A boundary in one module: a cell periodic along x, with a floor at y = 0 and gravity.

This is all a new boundary takes (the walled cell, ``enumerate/_walls.py``, is the same shape):
the NumPy answers in a :class:`~mspackings.enumerate.Boundary` subclass, the same geometry
compiled, and one :func:`~mspackings.enumerate.register_boundary` call. Importing the module
makes ``Scene(..., boundary="periodic-x")`` valid; the deposition kernels, the random start, the
MS test (one trivial zero mode: the translation along x) and the network key then work on it
unchanged. The hard-disk vertex walk refuses it (``explorable`` False: its constraints are plain
pair differences), and Delta R minimises over the mirror image only, not over translations.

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
    zero_modes = 1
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

    def confine(self, positions, radius) -> np.ndarray:
        out = np.array(positions, dtype=np.float64)
        out[:, 0] = np.mod(out[:, 0], self.width)
        out[:, 1] = np.maximum(out[:, 1], radius)
        return out

    def trivial_modes(self, masses) -> np.ndarray:
        m = np.asarray(masses, dtype=np.float64)
        mode = np.zeros((2 * m.size, 1))
        mode[0::2, 0] = np.sqrt(m / m.sum())  # a rigid shift along x, mass-weighted
        return mode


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
