"""Boundaries of the cell: the interface, the registry and the compiled geometry that dispatches.

docs/model.md, section *Scene* (Cell). A boundary answers every geometric question of the model,
so no other module re-derives geometry: the displacement between two disks, the gaps from a disk
to the walls and each wall's inward normal, the start box, the mirror image and the images that
identify one state, the trivial zero modes, and the numbers the scene derives from the cell (the
fmax floor, the largest contact frequency).

A boundary is one module: a frozen dataclass subclassing :class:`Boundary` that answers the
questions in NumPy, plus the same geometry compiled (plain numbers in and out), handed to
:func:`register`. ``enumerate/_walls.py`` (walls at ``x = 0`` and ``x = width``, a floor) is the
model's boundary and the example to copy; ``tests/periodic_x.py`` adds a cell periodic in
``x`` from one module, and ``tests/test_boundaries.py`` runs trials, the MS test, the network
key and Delta R on it.

The kernels reach a boundary's compiled geometry through :func:`displacement`,
:func:`wall_gaps`, :func:`wall_normals` and :func:`start_x`, which take the boundary's key
(``Boundary.kernel_key``, an integer the kernels receive as a compile-time literal) and its
numbers (``Params.cell``, a plain tuple of floats) first: numba picks the registered
implementation from the key while it compiles, so each boundary gets its own machine code and
the kernels name no boundary. The key is a hash of the boundary's name and the source of its
compiled functions: editing them compiles anew instead of reusing a stale on-disk cache, and a
cached signature holds only numbers, never a class of the boundary's module, so a process that
never imports that module still reads the cache.
"""

from __future__ import annotations

import hashlib
import inspect
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from numba import types
from numba.core.errors import TypingError
from numba.extending import overload

__all__ = ["Boundary", "BOUNDARIES", "WALL_NAMES", "ENTRY_POINTS", "register", "lookup",
           "displacement", "wall_gaps", "wall_normals", "start_x"]

#: ``Scene.boundary`` value -> boundary class (filled by :func:`register`).
BOUNDARIES: dict = {}
#: Wall names a boundary may use (the network key has a colour for each).
WALL_NAMES = ("left", "right", "bottom")
#: Entry-point group through which an installed package offers boundaries (``name = module``):
#: :func:`lookup` imports the module of a name not yet registered, so that a process (a Dask
#: worker) that rebuilds a scene from its dict knows the boundary without importing it first.
ENTRY_POINTS = "mspackings.boundaries"
#: ``Boundary.kernel_key`` -> the boundary's compiled geometry.
_COMPILED: dict = {}


@dataclass(frozen=True)
class Boundary:
    """What every boundary answers; a subclass is one module (see ``enumerate/_walls.py``).

    Class attributes a subclass sets: ``walls`` (wall names, in the order of
    :meth:`wall_gaps` and of the kernels' wall index; names among ``"left"``, ``"right"``,
    ``"bottom"``, which the network key colours), ``mirror_walls`` (where each wall goes under
    the mirror image), ``translations`` (the axes, 0 for x and 1 for y, along which a rigid
    shift of every disk costs nothing: the trivial zero modes of the dynamical matrix,
    docs/model.md *MS rule*; ``zero_modes`` is their number, and no other kind of trivial mode
    can be declared, since the compiled MS test discounts translations only),
    ``has_walls``, ``has_gravity`` and ``explorable`` (whether the hard-disk vertex
    walk of :mod:`mspackings.enumerate.hard` handles it: it needs plane walls
    (:meth:`wall_planes`, :meth:`centre_range`) and plain pair differences).
    """

    width: float

    walls = ()
    mirror_walls = ()
    translations = ()
    has_walls = True
    has_gravity = True
    explorable = False
    #: Set by :func:`register`: the integer the kernels specialise on.
    kernel_key = None

    @property
    def zero_modes(self) -> int:
        """Number of trivial zero modes of the dynamical matrix: one per axis of
        ``translations``."""
        return len(self.translations)

    @classmethod
    def from_scene(cls, scene) -> "Boundary":
        """The boundary of a scene (its width)."""
        return cls(float(scene.width))

    @property
    def params(self) -> tuple:
        """The boundary's numbers for the kernels (``Params.cell``): a plain tuple of floats,
        here ``(width,)``."""
        return (float(self.width),)

    # --- what a subclass answers ------------------------------------------------------------
    @classmethod
    def min_width(cls, diameters) -> tuple:
        """``(bound, words)``: the width must exceed ``bound`` for disks of these diameters;
        ``words`` names the bound in the error message (here the largest diameter)."""
        largest = float(np.max(diameters))
        return largest, f"the largest diameter {largest:g}"

    def displacement(self, a, b) -> np.ndarray:
        """Vector (..., 2) from disk centre(s) ``b`` to ``a``."""
        raise NotImplementedError

    def wall_gaps(self, positions, floor: float = 0.0) -> np.ndarray:
        """Distances (..., len(walls)) from centres to the walls (the floor at ``floor``)."""
        raise NotImplementedError

    def mirror(self, positions) -> np.ndarray:
        """The mirror image of a configuration (a new array, any shape (..., 2))."""
        raise NotImplementedError

    def wall_planes(self) -> tuple:
        """``(axis, sign, origin)`` of each wall, in the order of ``walls``: a centre's gap to it
        is ``sign x[axis] + origin`` (an explorable boundary's walls are planes)."""
        raise NotImplementedError

    def centre_range(self, radius: float) -> tuple:
        """``(x_low, x_high, y_low)``: where the centre of a disk of this radius may be, between
        the side walls and on or above the floor (asked by the hard-disk deposition)."""
        raise NotImplementedError

    def images(self, positions, mirror: bool, reference=None) -> tuple:
        """The configurations that are one state with ``positions``: itself, and its mirror
        image when ``mirror`` (docs/model.md, *Mirror images*). A boundary with continuous
        symmetries (a translation) returns those of its images that bring ``positions``
        nearest to ``reference`` (an (n, 2) configuration); a finite symmetry group ignores it.
        """
        pos = np.asarray(positions, dtype=np.float64)
        return (pos, self.mirror(pos)) if mirror else (pos,)

    def centroid(self, points) -> np.ndarray:
        """Centroid (2,) of points (k, 2) in the cell: their mean."""
        return np.asarray(points, dtype=np.float64).mean(axis=0)

    def confine(self, positions, radius) -> np.ndarray:
        """``positions`` (n, 2) moved into the cell, disks of radius ``radius`` (n,) (a new
        array)."""
        raise NotImplementedError

    def trivial_modes(self, masses) -> np.ndarray:
        """The boundary's trivial zero modes (2n, zero_modes) for disks of these masses, as
        orthonormal columns in mass-weighted coordinates (``x_0, y_0, x_1, ...``): a rigid
        shift along each axis of ``translations``, ``sqrt(m_i / M)`` on that coordinate of
        every disk. The rattler rule discounts them (a translation moves every disk)."""
        m = np.asarray(masses, dtype=np.float64)
        modes = np.zeros((2 * m.size, len(self.translations)))
        for column, axis in enumerate(self.translations):
            modes[axis::2, column] = np.sqrt(m / m.sum())
        return modes

    def folds(self, x: float) -> bool:
        """Whether a point at ``x`` is to be replaced by its mirror image (docs/model.md,
        *Stiffness threshold*)."""
        return x > 0.5 * self.width

    # --- numbers the scene derives from the cell -------------------------------------------
    def fmax_floor(self, height: float, wall_energy: float) -> float:
        """Smallest reachable force threshold (docs/model.md, *Scene*, fmax floor).

        One ulp of a coordinate near ``max(width, height)`` moves the force of the stiffest
        contact (a small disk on a wall, ``4 eps_w / sigma_s^2``; a pair of small disks, 1) by
        that stiffness times the ulp.
        """
        stiffness = max(4.0 * wall_energy, 1.0) if self.walls else 1.0
        return stiffness * float(np.spacing(float(max(self.width, height))))

    def max_frequency(self, diameters, wall_energy: float) -> float:
        """Largest contact frequency ``sqrt(k / m_eff)`` over the wall and pair contacts present,
        with masses ``d^2`` (the area rule): ``4 eps_w / d^2`` on ``d^2`` for a wall,
        ``1 / s^2`` on the reduced mass for a pair."""
        d = np.unique(diameters)
        w2 = 0.0
        for a in d:
            if self.walls:
                w2 = max(w2, 4.0 * wall_energy / a**2 / a**2)
            for b in d:
                s = 0.5 * (a + b)
                mu = a * a * b * b / (a * a + b * b)
                w2 = max(w2, 1.0 / s**2 / mu)
        return math.sqrt(w2)


def register(name: str, boundary: type, *, displacement, wall_gaps, wall_normals,
             start_x) -> type:
    """Make ``boundary`` the value ``Scene(boundary=name)`` selects, with its compiled geometry.

    Parameters
    ----------
    name : str
        The ``Scene.boundary`` value.
    boundary : type
        A :class:`Boundary` subclass; its ``params`` is what the compiled functions receive as
        ``cell``.
    displacement, wall_gaps, wall_normals, start_x : numba dispatchers
        ``displacement(cell, xi, yi, xj, yj) -> (dx, dy)`` from disk j to disk i;
        ``wall_gaps(cell, x, y, floor_y) -> tuple`` of gaps in the order of ``walls``;
        ``wall_normals(cell) -> tuple`` of ``(axis, sign, moves_with_floor)`` per wall, the
        inward normal along which its force acts; ``start_x(cell, a, u) -> x`` a start
        abscissa of a disk of radius ``a`` from a uniform ``u`` in [0, 1).

    Returns
    -------
    type
        ``boundary``, its ``kernel_key`` set (so that ``register`` reads as a statement at the
        end of its module).
    """
    if not (isinstance(boundary, type) and issubclass(boundary, Boundary)):
        raise TypeError(f"boundary must be a Boundary subclass, got {boundary!r}")
    walls = tuple(boundary.walls)
    if not set(walls) <= set(WALL_NAMES) or len(set(walls)) != len(walls):
        raise ValueError(f"boundary: walls must be distinct names among {WALL_NAMES} (the "
                         f"network key colours them), got {walls}")
    if sorted(boundary.mirror_walls) != list(range(len(walls))):
        raise ValueError(f"boundary: mirror_walls must permute the {len(walls)} walls, got "
                         f"{boundary.mirror_walls}")
    translations = tuple(boundary.translations)
    if not set(translations) <= {0, 1} or len(set(translations)) != len(translations):
        raise ValueError(f"boundary: translations must be distinct axes among (0, 1) (x, y), "
                         f"got {translations}")
    if boundary.zero_modes is not Boundary.zero_modes \
            or boundary.trivial_modes is not Boundary.trivial_modes:
        raise ValueError("boundary: trivial zero modes are declared as translations (axes "
                         "among (0, 1)), not by zero_modes or trivial_modes, which the "
                         "compiled MS test would not see")
    functions = (displacement, wall_gaps, wall_normals, start_x)
    digest = hashlib.sha256(str(name).encode())
    for function in functions:
        digest.update(_source(function).encode())
    key = int(digest.hexdigest()[:15], 16)  # < 2**60: an int64 literal
    boundary.kernel_key = key
    BOUNDARIES[str(name)] = boundary
    _COMPILED[key] = SimpleNamespace(displacement=displacement, wall_gaps=wall_gaps,
                                     wall_normals=wall_normals, start_x=start_x)
    return boundary


def lookup(name: str):
    """The boundary class registered as ``name``, importing the module an installed package
    names for it in the :data:`ENTRY_POINTS` group if it is not registered yet; ``None`` if
    there is none."""
    if name not in BOUNDARIES:
        from importlib.metadata import entry_points
        for point in entry_points(group=ENTRY_POINTS):
            if point.name == name:
                point.load()  # its module registers the boundary
    return BOUNDARIES.get(name)


def _source(function) -> str:
    """The source of a compiled function (its bytecode where the source is not to be had)."""
    py_func = getattr(function, "py_func", function)
    try:
        return inspect.getsource(py_func)
    except (OSError, TypeError):
        code = py_func.__code__
        return code.co_code.hex() + repr(code.co_consts)


def _compiled(geometry):
    """The compiled geometry registered for a literal ``kernel_key``."""
    if isinstance(geometry, types.IntegerLiteral) and geometry.literal_value in _COMPILED:
        return _COMPILED[geometry.literal_value]
    raise TypingError(f"geometry must be the literal kernel_key of a registered boundary, "
                      f"got {geometry}")


# --- the generic geometry the kernels call: compiled only, dispatched on the literal key -------
def displacement(geometry, cell, xi, yi, xj, yj):
    """Vector ``(dx, dy)`` from disk j to disk i in the cell; compiled code only."""
    raise NotImplementedError("displacement is compiled only; use Scene.cell.displacement")


def wall_gaps(geometry, cell, x, y, floor_y):
    """Gaps from a centre to the cell's walls (the floor at ``floor_y``); compiled code only."""
    raise NotImplementedError("wall_gaps is compiled only; use Scene.cell.wall_gaps")


def wall_normals(geometry, cell):
    """``(axis, sign, moves_with_floor)`` of each wall of :func:`wall_gaps`; compiled only."""
    raise NotImplementedError("wall_normals is compiled only")


def start_x(geometry, cell, a, u):
    """Start abscissa of a disk of radius ``a`` from a uniform ``u``; compiled code only."""
    raise NotImplementedError("start_x is compiled only")


@overload(displacement)
def _displacement(geometry, cell, xi, yi, xj, yj):
    impl = _compiled(geometry).displacement
    return lambda geometry, cell, xi, yi, xj, yj: impl(cell, xi, yi, xj, yj)


@overload(wall_gaps)
def _wall_gaps(geometry, cell, x, y, floor_y):
    impl = _compiled(geometry).wall_gaps
    return lambda geometry, cell, x, y, floor_y: impl(cell, x, y, floor_y)


@overload(wall_normals)
def _wall_normals(geometry, cell):
    impl = _compiled(geometry).wall_normals
    return lambda geometry, cell: impl(cell)


@overload(start_x)
def _start_x(geometry, cell, a, u):
    impl = _compiled(geometry).start_x
    return lambda geometry, cell, a, u: impl(cell, a, u)
