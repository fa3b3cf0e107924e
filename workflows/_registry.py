"""The protocol registry: what the workflows know of a protocol, by name.

A protocol is its settings (a frozen dataclass with ``name``, ``to_dict`` and ``from_dict``),
how a block of its trials runs on Dask (a plan class, see :mod:`._plans`), the extra arrays
its stores hold, and a check that refuses a scene it cannot run. The campaign loop, the store,
the command line and the report read this registry only; the built-in protocols are
registered by :mod:`._protocols` (imported with the package), and adding one is a module that
calls :func:`register`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ._reader import StoreError

__all__ = ["ProtocolSpec", "register", "PROTOCOLS", "protocol_spec", "protocol_from_dict",
           "campaign_protocols"]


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
        The plan that runs blocks of trials on Dask (built from a :class:`._plans.PlanArgs`);
        ``None`` for a protocol that cannot run a campaign (a measured catalog is imported,
        not sampled).
    arrays : callable
        ``arrays(n, settings) -> {path: (row shape, dtype, fill, rows per chunk or None)}``: the
        arrays its stores hold beside the schema's (``commits/...`` ones get one row per
        commit from the plan's ``commit_rows``).
    check : callable
        ``check(scene, settings)`` raises ValueError for a scene the protocol cannot run.
    compile_shares : tuple of callables
        ``share(scene)``: the protocol's compiled kernels in shares that workers compile at
        once, one share each, on a machine's first campaign (none: each worker compiles what
        its first block needs).
    """

    name: str
    settings: type | None
    plan: type | None = None
    arrays: object = field(default=lambda n, settings: {})
    check: object = field(default=lambda scene, settings: None)
    compile_shares: tuple = ()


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
