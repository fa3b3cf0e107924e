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
