"""The names the command line's modules share: its name, its bad-input error, the scene
options and the benchmarks' names (stated here so that building the parser loads no engine)."""

from __future__ import annotations

__all__ = ["PROG", "BENCHMARKS", "SCENE_OPTIONS", "UsageError"]

PROG = "mspackings"
#: The benchmarks of ``mspackings.workflows.bench``, by name; the benchmark module takes its
#: choices from this.
BENCHMARKS = ("deposit", "scaling", "vibrated", "distribution", "timestep", "change", "walk")
#: The Scene options of the commands that make a store (the defaults: ``_validate.DEFAULT_SCENE``).
SCENE_OPTIONS = ("n", "width", "height", "ratio", "gamma", "fmax")


class UsageError(Exception):
    """Bad input: exit 2."""
