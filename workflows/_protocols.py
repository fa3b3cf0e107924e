"""The built-in campaign protocols (deposition, vibrated) in the registry (:mod:`._registry`,
whose names are offered here too), and the settings' fields as command-line options.
"""

from __future__ import annotations

import dataclasses
import re

from mspackings.enumerate import Deposition, Vibrated

from ._batch import DEPOSITION_COMPILE_SHARES
from ._plans import BatchPlan, ChainPlan
from ._registry import (PROTOCOLS, ProtocolSpec, campaign_protocols, protocol_from_dict,
                        protocol_spec, register)

__all__ = ["ProtocolSpec", "register", "PROTOCOLS", "protocol_spec", "protocol_from_dict",
           "campaign_protocols", "settings_options"]


def _field_help(settings: type) -> dict:
    """Each field's description from the numpydoc ``Parameters`` section of the class."""
    doc = settings.__doc__ or ""
    section = doc.split("Parameters\n", 1)[-1].split("\n\n    ", 1)[0] if "Parameters" in doc else ""
    out, names = {}, []
    for line in section.splitlines()[1:]:
        if re.match(r"^    \w", line):  # a names line: "a, b : type" (the type optional)
            names = [n.strip() for n in line.split(" : ")[0].split(",")]
        elif line.strip() and names:
            for n in names:
                out[n] = (out.get(n, "") + " " + line.strip()).strip()
    return out


def settings_options(settings: type) -> list[tuple[str, type, object, str]]:
    """(field, Python type, default, help) of each settings field a command line can set.

    ``bool`` fields, ``int`` and ``float`` fields (``float | None`` too) are options; a field
    without a default is required for a new store.
    """
    helps = _field_help(settings)
    out = []
    for f in dataclasses.fields(settings):
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        python = bool if kind == "bool" else int if kind == "int" else float if "float" in kind else None
        if python is None:
            continue
        default = f.default if f.default is not dataclasses.MISSING else dataclasses.MISSING
        out.append((f.name, python, default, helps.get(f.name, "")))
    return out


def _vibrated_arrays(n: int, settings) -> dict:
    # one row per commit (a chunk each): where each chain's next cycle starts, for a resume
    return {"commits/chain_positions": ((settings.chains, n, 2), "float64", float("nan"), 1)}


def _vibrated_check(scene, settings):
    settings.stages(scene)


register(ProtocolSpec(Deposition.name, Deposition, BatchPlan,
                      compile_shares=DEPOSITION_COMPILE_SHARES))
register(ProtocolSpec(Vibrated.name, Vibrated, ChainPlan, _vibrated_arrays, _vibrated_check))
