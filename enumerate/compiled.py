"""The compiled building blocks that kernels of the higher layers call (the compiled MS test of
the stability layer).

Each force-field function takes the scene's structure as its trailing arguments,
``geometry, walls, gravity, damping``, which the calling kernel freezes into compile-time
literals (as :func:`mspackings.enumerate.kernels_for`'s closures do):
``conservative_forces(pos, p, fc, *structure)`` (max |F|^2, forces into ``fc``),
``contact_list(pos, p, min_force, *structure)`` (pairs, their forces, wall contacts, theirs),
``hessian(pos, p, min_force, keep, out, *structure)``; with :func:`zero_tolerance` and
:func:`symmetric_eigen`. They are meant for compiled callers: from Python, use
:func:`mspackings.enumerate.kernels_for`. :func:`jit_inline` compiles a kernel that its one
compiled caller takes in whole (as the engine's batch takes its trial).
"""

from ._eigen import symmetric_eigen
from ._forcefield import _conservative_forces as conservative_forces
from ._forcefield import _contact_list as contact_list
from ._forcefield import _hessian as hessian
from ._forcefield import zero_tolerance
from ._jit import jit_inline

__all__ = ["conservative_forces", "contact_list", "hessian", "jit_inline", "symmetric_eigen",
           "zero_tolerance"]
