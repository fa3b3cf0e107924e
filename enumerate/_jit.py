"""The one place that decides how kernels are compiled.

Kernels compile lazily on first call. On-disk caching is off unless ``MSPACKINGS_NUMBA_CACHE=1``;
then the cache lives in ``NUMBA_CACHE_DIR`` or, if that is unset, in
``~/.cache/mspackings/numba`` (never inside the installed package).
"""

from __future__ import annotations

import os
from pathlib import Path

import numba

CACHE = os.environ.get("MSPACKINGS_NUMBA_CACHE", "") == "1"
if CACHE and not numba.config.CACHE_DIR:
    numba.config.CACHE_DIR = str(Path.home() / ".cache" / "mspackings" / "numba")


def jit(function):
    """``numba.njit`` with the project's settings: no fastmath, no parallel, optional cache."""
    return numba.njit(cache=CACHE)(function)
