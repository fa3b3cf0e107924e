"""The one place that decides how kernels are compiled.

Kernels compile lazily on first call, one variant per scene structure: what a deposition
campaign needs takes 23 s in one process on a 2-core AMD EPYC (18 s the batch kernel, 5 s the
MS test), which a campaign's first run shares between two workers
(:func:`._kernels.precompile`). That cost is paid once per machine, not once per worker
process, because the compiled code is cached on disk: in ``NUMBA_CACHE_DIR`` if set, else in
``~/.cache/mspackings/numba`` (never inside the installed package). ``MSPACKINGS_NUMBA_CACHE=0``
turns the cache off.
"""

from __future__ import annotations

import os
from pathlib import Path

import numba

CACHE = os.environ.get("MSPACKINGS_NUMBA_CACHE", "1") != "0"
if CACHE and not numba.config.CACHE_DIR:
    numba.config.CACHE_DIR = str(Path.home() / ".cache" / "mspackings" / "numba")
#: Division by zero gives inf or NaN, as in NumPy, instead of raising ZeroDivisionError: numba
#: then compiles no test and no raise for each division (a tenth of a first run's compile
#: time); a division by anything else gives the same bits either way.
ERROR_MODEL = "numpy"


def jit(function):
    """``numba.njit`` with the project's settings: no fastmath, no parallel, cached on disk."""
    return numba.njit(cache=CACHE, error_model=ERROR_MODEL)(function)


def jit_inline(function):
    """:func:`jit` for a kernel that its compiled caller takes in whole (numba's
    ``inline="always"``): its body is typed and compiled as part of the caller's, and on its
    own only when Python calls it.

    A compiled function links the code of every compiled function it calls into its own and
    optimises and generates machine code for that whole call tree again, so the batch kernel
    (four calls above the integrator's helpers) compiled them four times over on a machine's
    first run. Inlining the levels that have one call site (the batch's body, its trial's
    integrator, the MS test's batch and its packing) leaves one copy of the tree, compiled
    once; the same operations in the same order, so the same bits. numba copies the inlined
    body at its call site at a cost that grows with the square of its size, so the large
    kernels below those levels (the Newton finish, the basin) stay functions of their own.
    """
    return numba.njit(cache=CACHE, error_model=ERROR_MODEL, inline="always")(function)


def jit_borrowing(function):
    """:func:`jit` for a kernel that takes arrays but allocates none: compiled without
    numba's reference counting (``_nrt=False``).

    An ordinary compiled function increfs and decrefs every array it is passed, two calls into
    numba's runtime per array per call. The integrator calls the force kernel once a step with
    six arrays (two of them in the ``Params`` bundle), and those calls cost about as much as the
    forces of a few disks: with the force, kick and floor-power kernels borrowing, a step at
    N = 3 / 7 / 15 takes 0.52 / 0.71 / 0.87 of the time it took with reference counting (idle
    2-core Xeon, same trajectories); a kernel without them is also less code to compile (the
    energy, Hessian, overlap and settling tests, the eigensolver's two halves). Such a kernel
    only borrows its arguments from the caller, which holds them; it must not allocate (numba
    refuses an allocation it makes itself, not one in a helper it calls) and must not return
    an array (the caller would release a reference it never took): it returns numbers or
    nothing.
    """
    return numba.njit(cache=CACHE, error_model=ERROR_MODEL, _nrt=False)(function)


def cache_enabled() -> bool:
    """Whether compiled kernels are kept on disk (so that one process reads what another
    compiled)."""
    return CACHE and bool(numba.config.CACHE_DIR)


def compiled_before() -> bool:
    """Whether the on-disk cache holds a compiled deposition batch (:func:`._kernels.kernels`'s
    ``deposit``) of some scene structure: False on a machine's first run, which then compiles
    for about half a minute before its first trial."""
    if not cache_enabled():
        return False
    return any(Path(numba.config.CACHE_DIR).glob("*/_kernels.kernels.locals.deposit-*.nbi"))


def cache_folder() -> str:
    """Where compiled kernels are kept (``NUMBA_CACHE_DIR``, else the project's default)."""
    return str(numba.config.CACHE_DIR) if CACHE else "nowhere (MSPACKINGS_NUMBA_CACHE=0)"
