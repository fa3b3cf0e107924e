"""The one place that decides how kernels are compiled.

Kernels compile lazily on first call, one variant per scene structure (about 20 s for the whole
set on one core). That cost is paid once per machine, not once per worker process, because the
compiled code is cached on disk: in ``NUMBA_CACHE_DIR`` if set, else in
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


def jit(function):
    """``numba.njit`` with the project's settings: no fastmath, no parallel, cached on disk."""
    return numba.njit(cache=CACHE)(function)


def jit_borrowing(function):
    """:func:`jit` for a hot kernel that takes arrays but allocates none: compiled without
    numba's reference counting (``_nrt=False``).

    An ordinary compiled function increfs and decrefs every array it is passed, two calls into
    numba's runtime per array per call. The integrator calls the force kernel once a step with
    six arrays (two of them in the ``Params`` bundle), and those calls cost about as much as the
    forces of a few disks: with the force, kick and floor-power kernels borrowing, a step at
    N = 3 / 7 / 15 takes 0.52 / 0.71 / 0.87 of the time it took with reference counting (idle
    2-core Xeon, same trajectories). Such a kernel only borrows its arguments from the caller,
    which holds them; it must not allocate (numba refuses an allocation it makes itself, not one
    in a helper it calls) and must not return an array (the caller would release a reference it
    never took): it returns numbers or nothing.
    """
    return numba.njit(cache=CACHE, _nrt=False)(function)


def compiled_before() -> bool:
    """Whether the on-disk cache holds a compiled deposition batch (:func:`._kernels.kernels`'s
    ``deposit``) of some scene structure: False on a machine's first run, which then spends
    about a minute compiling before its first trial."""
    if not CACHE or not numba.config.CACHE_DIR:
        return False
    return any(Path(numba.config.CACHE_DIR).glob("*/_kernels.kernels.locals.deposit-*.nbi"))


def cache_folder() -> str:
    """Where compiled kernels are kept (``NUMBA_CACHE_DIR``, else the project's default)."""
    return str(numba.config.CACHE_DIR) if CACHE else "nowhere (MSPACKINGS_NUMBA_CACHE=0)"
