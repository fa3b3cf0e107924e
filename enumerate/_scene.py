"""The scene: one system of bidisperse disks that a campaign studies (docs/model.md, *Scene*)."""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from dataclasses import dataclass

import numpy as np

from ._boundary import BOUNDARIES, lookup
from ._walls import Walls
from ._model import Params

__all__ = ["Scene", "fmax_floor", "START_COVERAGE"]

#: Area fraction of the start box that the disks may cover before the default height grows.
START_COVERAGE = 0.40

_MASS_RULES = ("area",)


def _check_real(name, value, low=None, high=None, *, low_open=True, text=None):
    """Return ``value`` as a float, or raise a one-line ValueError naming ``name`` and its range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number{text and ' ' + text or ''}, got {value!r}")
    value = float(value)
    bad = not math.isfinite(value)
    if low is not None:
        bad = bad or (value <= low if low_open else value < low)
    if high is not None:
        bad = bad or value > high
    if bad:
        raise ValueError(f"{name} must be {text}, got {value!r}")
    return value


def fmax_floor(length: float, wall_energy: float = 2.0) -> float:
    """Smallest reachable force threshold for a cell of the given size (docs/model.md, "Stopping rule").

    One unit in the last place of a coordinate near ``length`` moves the force of the stiffest
    contact (a small disk on a wall, stiffness ``4 eps_w / sigma_s**2``) by that stiffness times
    ``ulp(length)``; a threshold below that cannot be met reliably.

    Parameters
    ----------
    length : float
        The largest coordinate of the cell, ``max(width, height)``.
    wall_energy : float
        The wall energy ``eps_w``.

    Returns
    -------
    float
        The floor on ``fmax``.

    Examples
    --------
    >>> f"{fmax_floor(4.25314):.3g}"
    '7.11e-15'
    """
    return Walls(float(length)).fmax_floor(length, wall_energy)


@dataclass(frozen=True)
class Scene:
    """One system: N bidisperse disks in a walled cell under gravity (docs/model.md).

    Parameters
    ----------
    n : int
        Number of disks: ``(n + 1) // 2`` small and the rest large.
    width : float
        Cell width ``lambda = L / sigma_s``; must exceed the largest diameter present.
    height : float or None
        Height of the start box. ``None`` applies the model's (docs/model.md) rule: the square (``height = width``)
        unless the disks would cover more than 40 % of it, else the height at which they cover
        40 %. The height used is stored in the field.
    ratio : float
        Diameter ratio ``d = sigma_l / sigma_s >= 1``; at 1 all disks are one species.
    gamma : float
        Stiffness ``gamma = m_s g / (k sigma_s)`` in (0, 1]; also the gravity in reduced units.
    wall_energy : float
        Wall energy ``eps_w`` in units of eps.
    damping : float
        Contact damping ``b_bar``; 0 switches dissipation off.
    fmax : float
        Force threshold of the stopping rule; at least :func:`fmax_floor` of the cell.
    mass_rule : str
        ``"area"``: ``m_i = (sigma_i / sigma_s)**2`` (disks of equal thickness and material).
    boundary : str
        ``"walls"``: walls at ``x = 0`` and ``x = width``, a floor, gravity. The name selects the
        boundary class registered in :data:`._boundary.BOUNDARIES` (:attr:`cell`); kernels
        specialise on :attr:`has_walls`, :attr:`has_gravity` and the boundary's own compiled
        geometry.
    """

    n: int
    width: float
    height: float | None = None
    ratio: float = 1.252
    gamma: float = 1.85e-3
    wall_energy: float = 2.0
    damping: float = 0.25
    fmax: float = 1e-14
    mass_rule: str = "area"
    boundary: str = "walls"

    def __post_init__(self):
        n = self.n
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("n", int(n))
        if not isinstance(self.boundary, str) or lookup(self.boundary) is None:
            raise ValueError(f"boundary must be one of {tuple(BOUNDARIES)}, got {self.boundary!r}")
        if self.mass_rule not in _MASS_RULES:
            raise ValueError(f"mass_rule must be one of {_MASS_RULES}, got {self.mass_rule!r}")
        ratio = _check_real("ratio", self.ratio, 1.0, text="a finite number >= 1", low_open=False)
        set_("ratio", ratio)
        largest = float(self.diameters.max())
        narrowest, words = BOUNDARIES[self.boundary].min_width(self.diameters)
        set_("width", _check_real("width", self.width, narrowest,
                                  text=f"a finite number > {words}"))
        set_("gamma", _check_real("gamma", self.gamma, 0.0, 1.0, text="in (0, 1]"))
        set_("wall_energy", _check_real("wall_energy", self.wall_energy, 0.0, text="a finite number > 0"))
        set_("damping", _check_real("damping", self.damping, 0.0, low_open=False,
                                    text="a finite number >= 0"))
        if self.height is None:
            area = float(np.sum(np.pi / 4.0 * self.diameters**2))
            square = self.width * self.width
            height = self.width if area <= START_COVERAGE * square else area / (START_COVERAGE * self.width)
            set_("height", height)
        else:
            set_("height", _check_real(
                "height", self.height, largest,
                text=f"a finite number > the largest diameter {largest:g} (or None for the default)"))
        floor = self.cell.fmax_floor(self.height, self.wall_energy)
        set_("fmax", _check_real(
            "fmax", self.fmax, floor, low_open=False,
            text=f"a finite number >= {floor:.3g}, the double-precision floor for "
                 f"max(width, height) = {max(self.width, self.height):g} (docs/model.md)"))

    # --- structure -------------------------------------------------------------------------
    @functools.cached_property
    def cell(self):
        """The boundary object of :attr:`boundary` (e.g. :class:`~._walls.Walls`): the
        geometry (displacements, wall gaps, mirror images) every module asks."""
        return BOUNDARIES[self.boundary].from_scene(self)

    @functools.cached_property
    def params(self) -> Params:
        """The kernels' numbers in one bundle: diameters, masses, the boundary's numbers,
        gravity, wall energy, damping and fmax (docs/model.md, *Interactions*)."""
        return Params(self.diameters, self.masses, self.cell.params, self.gravity,
                      self.wall_energy, self.damping, self.fmax)

    @property
    def has_walls(self) -> bool:
        """Whether the cell has walls (the walled cell: two sides and a floor)."""
        return self.cell.has_walls

    @property
    def has_gravity(self) -> bool:
        """Whether gravity acts (``g = gamma`` in reduced units)."""
        return self.cell.has_gravity

    @property
    def n_small(self) -> int:
        """Number of small disks, ``(n + 1) // 2``."""
        return (self.n + 1) // 2

    @functools.cached_property
    def diameters(self) -> np.ndarray:
        """Diameters (n,), small disks first, in units of sigma_s (read-only)."""
        d = np.ones(self.n)
        d[self.n_small:] = self.ratio
        d.setflags(write=False)
        return d

    @functools.cached_property
    def masses(self) -> np.ndarray:
        """Masses (n,), ``(sigma_i / sigma_s)**2`` in units of m_s (read-only)."""
        m = self.diameters**2
        m.setflags(write=False)
        return m

    @functools.cached_property
    def species(self) -> np.ndarray:
        """Species (n,) int8: 0 small, 1 large; all 0 at ``ratio == 1`` (read-only)."""
        s = np.zeros(self.n, dtype=np.int8)
        if self.ratio > 1.0:
            s[self.n_small:] = 1
        s.setflags(write=False)
        return s

    @property
    def gravity(self) -> float:
        """Gravitational acceleration in reduced units (``gamma``, or 0 without gravity)."""
        return self.gamma if self.has_gravity else 0.0

    @property
    def contact_force_threshold(self) -> float:
        """the model's (docs/model.md) f_c = sqrt(F_max m_s g): a weaker touch is no contact."""
        return math.sqrt(self.fmax * self.gamma)

    @property
    def max_frequency(self) -> float:
        """Largest contact frequency sqrt(k / m_eff) over wall and pair contacts present."""
        return self.cell.max_frequency(self.diameters, self.wall_energy)

    # --- storage -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain dict of the fields (JSON-able); :meth:`from_dict` inverts it."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        """Build a scene from :meth:`to_dict` output; unknown keys are an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"scene: unknown fields {sorted(unknown)}; valid fields are {sorted(names)}")
        return cls(**data)

    def with_gamma(self, gamma: float) -> "Scene":
        """The same scene at another stiffness.

        Only ``gamma`` is checked again (no other field changes, and none is checked against
        it), and the derived arrays that do not depend on it are shared: a stiffness sweep
        asks for thousands of scenes."""
        gamma = _check_real("gamma", gamma, 0.0, 1.0, text="in (0, 1]")
        out = object.__new__(type(self))
        for f in dataclasses.fields(self):
            object.__setattr__(out, f.name, getattr(self, f.name))
        object.__setattr__(out, "gamma", gamma)
        for name in ("diameters", "masses", "species"):
            if name in self.__dict__:
                out.__dict__[name] = self.__dict__[name]
        return out
