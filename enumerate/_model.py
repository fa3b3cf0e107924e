"""The energy model, written once: the pair law, the wall law and the kernels' parameter bundle.

docs/model.md, section *Interactions*. Every kernel (forces, energy, Hessian, contact list, floor
power) calls these small compiled functions, so a law exists in one place only. Each function
is one fixed floating-point expression (``(1.0 - r / s) / s`` and so on), so a kernel gives the
same bits wherever it runs; LLVM inlines them. No fastmath.

The laws, with ``r`` a centre distance, ``s = (d_i + d_j) / 2`` a contact distance, ``h`` the
distance from a centre to a wall and ``a = d_i / 2`` a radius (units of docs/model.md, *Units*):

* pair ``V = (1/2) (1 - r/s)^2`` for ``r < s``; force ``(1 - r/s) / s`` (the force kernel
  takes it as ``f / r = (1/r - 1/s) / s`` times the separation, :func:`pair_push`), normal stiffness
  ``1 / s^2`` and the stress term ``-f / r`` of the Hessian (a negative transverse stiffness);
* wall ``V = (eps_w/2) (1 - h/a)^2`` for ``h < a``; force ``eps_w (1 - h/a) / a`` and normal
  stiffness ``eps_w / a^2`` (``4 eps_w / d_i^2``).
"""

from __future__ import annotations

import math
from collections import namedtuple

from ._jit import jit

__all__ = ["Params", "pair_touches", "pair_energy", "pair_force", "pair_push", "pair_stiffness", "pair_stress",
           "wall_energy", "wall_force", "wall_stiffness", "pair_compliance", "wall_compliance"]

#: The numbers every kernel needs, in one bundle built once per scene (``Scene.params``):
#: diameters (n,), masses (n,), the boundary's numbers ``cell`` (``Scene.cell.params``, a tuple
#: such as ``(width,)``; the kernels' literal ``geometry`` key says whose, :mod:`._boundary`),
#: gravity g, wall energy eps_w, damping b and the force threshold fmax. The structure (the
#: boundary; walls, gravity, damping present or not) is not in it: it is compiled in
#: (``kernels``).
Params = namedtuple("Params", ["diam", "mass", "cell", "g", "eps_w", "b", "fmax"])


@jit
def pair_touches(r2, s):
    """Whether a pair at squared distance ``r2`` and contact distance ``s`` overlaps."""
    return r2 < s * s


@jit
def pair_energy(r, s):
    """Pair energy ``(1/2) (1 - r/s)^2`` of an overlapping pair (``r < s``)."""
    u = 1.0 - r / s
    return 0.5 * u * u


@jit
def pair_force(r, s):
    """Normal pair force ``(1 - r/s) / s = -dV/dr``, positive when pushing apart."""
    return (1.0 - r / s) / s


@jit
def pair_push(r2, s):
    """``(f / r, 1 / r)`` of an overlapping pair at squared distance ``r2``: the force on disk i
    is ``(f / r) (x_i - x_j)``, with ``f / r = (1/r - 1/s) / s`` (:func:`pair_force` over ``r``).

    The force kernel's form: one square root and two divisions, where the unit normal and
    :func:`pair_force` take four divisions (the same force to rounding).
    """
    inv_r = 1.0 / math.sqrt(r2)
    inv_s = 1.0 / s
    return (inv_r - inv_s) * inv_s, inv_r


@jit
def pair_stiffness(s):
    """Normal pair stiffness ``1 / s^2 = d^2V/dr^2``."""
    return 1.0 / (s * s)


@jit
def pair_stress(f, r):
    """Transverse Hessian term ``V'(r) / r = -f / r`` of a pair with normal force ``f``."""
    return -f / r


@jit
def wall_energy(h, a, eps_w):
    """Wall energy ``(eps_w/2) (1 - h/a)^2`` of a disk of radius ``a`` at ``h < a``."""
    u = 1.0 - h / a
    return 0.5 * eps_w * u * u


@jit
def wall_force(h, a, eps_w):
    """Wall force ``eps_w (1 - h/a) / a = -dV/dh`` along the wall's inward normal."""
    return eps_w * (1.0 - h / a) / a


@jit
def wall_stiffness(a, eps_w):
    """Normal wall stiffness ``eps_w / a^2 = d^2V/dh^2``."""
    return eps_w / (a * a)


def pair_compliance(s):
    """Overlap per unit force of a pair, ``s^2`` (the inverse of :func:`pair_stiffness`).

    Plain Python (NumPy arithmetic): the first-order soft overlap ``gamma f s^2`` of a hard
    contact (docs/model.md, *From vertices to the soft catalog*).
    """
    return s ** 2


def wall_compliance(a, eps_w):
    """Overlap per unit force of a wall contact, ``a^2 / eps_w`` (inverse of
    :func:`wall_stiffness`); plain Python, as :func:`pair_compliance`."""
    return a ** 2 / eps_w
