"""Protocols as an interface: one registry of what a campaign needs to know about a protocol.

A protocol is its settings (a frozen dataclass with ``name``, ``to_dict`` and ``from_dict``),
how a block of its trials runs on Dask (a plan class, see :mod:`._plans`), the extra arrays
its stores hold, and a check that refuses a scene it cannot run. The campaign loop, the store,
the command line (whose options are generated from the settings' fields) and the report read
this registry only. Adding a protocol is one new module that calls :func:`register`.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field

from mspackings.enumerate import Deposition, Vibrated

from ._plans import BatchPlan, ChainPlan
from ._store import StoreError

__all__ = ["ProtocolSpec", "register", "PROTOCOLS", "protocol_spec", "protocol_from_dict",
           "campaign_protocols", "settings_options"]


@dataclass(frozen=True)
class ProtocolSpec:
    """One protocol as the workflows see it.

    Attributes
    ----------
    name : str
        The name stored in a store's ``protocol`` attribute.
    settings : type
        Frozen dataclass of the settings, with ``to_dict`` and ``from_dict``.
    plan : type or None
        The plan that runs blocks of trials on Dask; ``None`` for a protocol that cannot run a
        campaign (a measured catalog is imported, not sampled).
    arrays : callable
        ``arrays(n, settings) -> {path: (row shape, dtype, fill, rows per chunk or None)}``: the
        arrays its stores hold beside the common ones (``commits/...`` ones get one row per
        commit from the plan's ``commit_rows``).
    check : callable
        ``check(scene, settings)`` raises ValueError for a scene the protocol cannot run.
    """

    name: str
    settings: type | None
    plan: type | None = None
    arrays: object = field(default=lambda n, settings: {})
    check: object = field(default=lambda scene, settings: None)


#: The registered protocols by name.
PROTOCOLS: dict[str, ProtocolSpec] = {}


def register(spec: ProtocolSpec) -> ProtocolSpec:
    """Add a protocol to the registry (by its name); returns it."""
    PROTOCOLS[spec.name] = spec
    return spec


def campaign_protocols() -> dict[str, ProtocolSpec]:
    """The registered protocols that can run a campaign."""
    return {name: spec for name, spec in PROTOCOLS.items() if spec.plan is not None}


def protocol_spec(protocol) -> ProtocolSpec:
    """The registry entry of a settings object (or of a name)."""
    name = protocol if isinstance(protocol, str) else getattr(protocol, "name", None)
    if name not in PROTOCOLS:
        raise ValueError(f"protocol {name!r} is not one of {', '.join(sorted(PROTOCOLS))}")
    return PROTOCOLS[name]


def protocol_from_dict(data: dict):
    """The settings object a store's ``protocol`` attribute describes (a campaign protocol)."""
    name = data.get("name")
    runnable = campaign_protocols()
    if name not in runnable:
        raise StoreError(f"protocol {name!r} cannot run a campaign; campaign protocols are "
                         f"{', '.join(sorted(runnable))}")
    return runnable[name].settings.from_dict(data)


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


register(ProtocolSpec(Deposition.name, Deposition, BatchPlan))
register(ProtocolSpec(Vibrated.name, Vibrated, ChainPlan, _vibrated_arrays, _vibrated_check))
