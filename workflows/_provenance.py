"""What a store records about how it was made: library versions and the identity conventions."""

from __future__ import annotations

import importlib.metadata

from mspackings.graphs import SAME_MICROSTATE, key_algorithm
from mspackings.stability import SPECTRUM_TOLERANCE

__all__ = ["versions", "identity_settings"]


def versions() -> dict:
    """Versions of the package and of the libraries whose behaviour a store depends on."""
    out = {}
    for name in ("mspackings", "numpy", "numba", "dask", "distributed", "zarr", "networkx",
                 "pynauty"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def identity_settings(mirror: bool = True) -> dict:
    """The identity conventions a store records."""
    v = versions()
    return {"spectral_tolerance": SPECTRUM_TOLERANCE, "mirror": bool(mirror),
            "same_microstate": SAME_MICROSTATE, "graph_key_algorithm": key_algorithm(),
            "pynauty": v["pynauty"], "networkx": v["networkx"]}
