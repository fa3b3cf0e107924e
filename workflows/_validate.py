"""Checks of user input shared by the library and the command line, and the defaults, once.

Every check raises :class:`InvalidParameter` (a ValueError) naming the parameter and its valid
range in one line; the command line turns the parameter's name into its option (``batch_size``
-> ``--batch-size``) and exits 2. :func:`prepare` resolves a job's settings against an existing
store (a resume keeps the store's scene, seed, protocol and identity option) or for a new one,
and writes nothing.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from pathlib import Path

from mspackings.enumerate import Scene, acceptance_rate

from ._protocols import campaign_protocols, protocol_from_dict, protocol_spec
from ._reader import StoreError, check_store_path, read_attributes
from ._schema import RULES_REVISION

__all__ = ["InvalidParameter", "check_int", "check_number", "prepare", "DEFAULT_SCENE",
           "DEFAULT_SEED", "DEFAULT_SATURATION_FACTOR"]

#: The embedded default scene of ``mspackings campaign STORE`` (README).
DEFAULT_SCENE = {"n": 4, "width": 2.65}
#: The seed of a new store when none is given.
DEFAULT_SEED = 0
#: The factor of the saturation rule (docs/model.md): trials done >= 10 x the newest state's trial.
DEFAULT_SATURATION_FACTOR = 10.0


class InvalidParameter(ValueError):
    """Bad input for one parameter; ``parameter`` is its name in the library."""

    def __init__(self, parameter: str, message: str):
        super().__init__(message)
        self.parameter = parameter


def check_int(name: str, value, low: int) -> int:
    """``value`` if it is an integer >= ``low``, else InvalidParameter naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InvalidParameter(name, f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def check_number(name: str, value, low: float, *, low_open: bool = False) -> float:
    """``value`` if it is a finite number >= ``low`` (> with ``low_open``), else InvalidParameter."""
    ok = (not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)
          and (value > low if low_open else value >= low))
    if not ok:
        raise InvalidParameter(name, f"{name} must be a finite number {'>' if low_open else '>='} "
                                     f"{low:g}, got {value!r}")
    return float(value)


def _differs(name, value, stored, command, what):
    shown = f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)
    return InvalidParameter(name, f"{name} {shown} differs from the store's {name} = {stored!r}; "
                                  f"a resumed {command} keeps its {what}")


def _resolve_protocol(protocol, stored: dict | None, scene: Scene, command: str):
    """The settings object from an object, a dict of settings (optionally with ``name``) or None."""
    if stored is not None:
        have = protocol_from_dict(stored)
        given = protocol.to_dict() if hasattr(protocol, "to_dict") else dict(protocol or {})
        if given.get("name", stored["name"]) != stored["name"]:
            raise _differs("protocol", given["name"], stored["name"], command, "protocol")
        for key, value in given.items():
            if key != "name" and stored.get(key) != value:
                raise _differs(key, value, stored.get(key), command, "protocol")
        return have
    if protocol is None or isinstance(protocol, dict):
        options = dict(protocol or {})
        name = options.pop("name", None) or "deposition"
        runnable = campaign_protocols()
        if name not in runnable:
            raise InvalidParameter("protocol", f"protocol must be one of "
                                               f"{', '.join(sorted(runnable))}, got {name!r}")
        settings = runnable[name].settings
        fields = {f.name: f for f in dataclasses.fields(settings)}
        for key in options:
            if key not in fields:
                raise InvalidParameter(key, f"{key} is not a setting of the {name} protocol "
                                            f"(its settings: {', '.join(fields)})")
        for key, f in fields.items():
            if key not in options and f.default is dataclasses.MISSING \
                    and f.default_factory is dataclasses.MISSING:
                raise InvalidParameter(key, f"{key} is required by the {name} protocol")
        protocol = settings(**options)
    elif getattr(protocol, "name", None) not in campaign_protocols():
        raise InvalidParameter("protocol", f"protocol must be the settings of one of "
                                           f"{', '.join(sorted(campaign_protocols()))}, got "
                                           f"{type(protocol).__name__}")
    protocol_spec(protocol).check(scene, protocol)  # refuses a scene it cannot run
    return protocol


def prepare(path, scene=None, seed=None, protocol=None, mirror=None, *, command="campaign"):
    """A job's settings, checked against the store at ``path`` or resolved for a new one.

    Parameters
    ----------
    path : str or path-like
        The store directory (an empty or missing directory is a new store).
    scene : Scene, dict or None
        A dict holds Scene options: over the store's scene on a resume (any that differs is
        refused), over :data:`DEFAULT_SCENE` for a new store.
    seed : int, optional
        Must match a resumed store's; :data:`DEFAULT_SEED` for a new one.
    protocol : settings object, dict or None
        A dict holds settings (and optionally ``name``), as for ``scene``.
    mirror : bool, optional
        Identify mirror images (default True); must match a resumed store's.
    command : str
        What resumes, for the messages.

    Returns
    -------
    tuple
        (scene, seed, protocol, mirror, attrs): ``attrs`` is the store's attributes on a resume
        (read once, here), None for a new store.
    """
    path = check_store_path(path)
    if path.exists() and not (path.is_dir() and not any(path.iterdir())):
        attrs = read_attributes(path)
        revision = attrs.get("rules_revision", 1)
        if revision != RULES_REVISION:
            raise StoreError(f"store {str(path)!r} was made under rules revision {revision}, this "
                             f"version runs revision {RULES_REVISION}; resuming would mix two "
                             f"rules in one trial log: start a new store")
        stored_scene = Scene.from_dict(attrs["scene"])
        given = scene.to_dict() if isinstance(scene, Scene) else dict(scene or {})
        for key, value in given.items():
            if attrs["scene"].get(key) != value:
                raise _differs(key, value, attrs["scene"].get(key), command, "scene")
        if seed is not None and seed != attrs["seed"]:
            raise _differs("seed", seed, attrs["seed"], command, "seed")
        stored_protocol = _resolve_protocol(protocol, attrs["protocol"], stored_scene, command)
        if mirror is not None and bool(mirror) != attrs["identity"]["mirror"]:
            raise _differs("mirror", bool(mirror), attrs["identity"]["mirror"], command,
                           "identity option")
        return stored_scene, attrs["seed"], stored_protocol, attrs["identity"]["mirror"], attrs
    if not isinstance(scene, Scene):
        scene = Scene(**{**DEFAULT_SCENE, **dict(scene or {})})
    acceptance_rate(scene)  # a scene whose start cannot be drawn is refused before any write
    seed = check_int("seed", DEFAULT_SEED if seed is None else seed, 0)
    protocol = _resolve_protocol(protocol, None, scene, command)
    return scene, seed, protocol, True if mirror is None else bool(mirror), None


def store_exists(path) -> bool:
    """Whether ``path`` holds a store already (not missing, not an empty directory)."""
    p = Path(path)
    return p.exists() and not (p.is_dir() and not any(p.iterdir()))
