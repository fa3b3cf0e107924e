"""Reading a catalog store: its path, its lock, its attributes and the committed arrays.

Everything here follows the schema (:mod:`._schema`): the arrays a format holds are checked,
and every array is read cut to the rows its row count commits (docs/store.md).
"""

from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from ._catalog import counts_and_spreads
from ._schema import (EMPTY_EXPLORATION, FIRST_REACH, READABLE_FORMATS, arrays_of,
                      committed_rows, format_version, groups_of, row_symbol)

__all__ = ["StoreError", "StoredCatalog", "open_catalog", "store_lock", "check_store_path",
           "check_new_store_path", "read_attributes", "read_group", "first_trials"]


class StoreError(ValueError):
    """A store that cannot be used: not a catalog, another format, in use, a file."""


@dataclass(frozen=True)
class StoredCatalog:
    """A catalog read from a store: attributes and arrays cut to the committed rows."""

    path: str
    attrs: dict
    states: dict
    trials: dict
    commits: dict
    explore: dict = None  # format /3 on: the walk's vertices, edges, dead ends (/4: saddles)


def check_store_path(path) -> Path:
    """``path`` as a Path; a StoreError if it is a file (a store is a directory)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise StoreError(f"store {str(p)!r} is a file, not a store directory")
    return p


def check_new_store_path(path) -> Path:
    """:func:`check_store_path`, and for a store not made yet, that it can be made there.

    Its parent is created if missing (creating the store would create it anyway) and a
    directory is made and removed beside the store's place, so that a place where nothing can
    be written (a read-only or special file system) is refused before any cluster starts, with a
    StoreError naming the path.
    """
    p = check_store_path(path)
    if p.exists():
        return p
    probe = p.parent / f".{p.name}.probe-{os.getpid()}"
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        probe.mkdir()
        probe.rmdir()
    except OSError as exc:
        raise StoreError(f"store {str(p)!r} cannot be created: {exc.strerror or exc}") from None
    return p


def read_attributes(p: Path) -> dict:
    """The root attributes of the catalog at ``p``, its format and schema checked (StoreError)."""
    p = Path(p)
    if not (p / "zarr.json").exists():
        raise StoreError(f"{str(p)!r} is not an mspackings catalog (no zarr.json)")
    try:
        group = zarr.open_group(str(p), mode="r", use_consolidated=False)
    except Exception as exc:  # noqa: BLE001 - any unreadable store is one error
        raise StoreError(f"{str(p)!r} is not a readable Zarr group: {exc}") from None
    attrs = dict(group.attrs)
    if attrs.get("format") not in READABLE_FORMATS:
        raise StoreError(f"{str(p)!r} has format {attrs.get('format')!r}; this version reads "
                         f"{' and '.join(map(repr, READABLE_FORMATS))} only")
    _check_schema(p, group, attrs["format"])
    return attrs


def _check_schema(p: Path, group, fmt: str):
    """A StoreError naming the first group or array a damaged store lacks."""
    for g in groups_of(fmt):
        try:
            arrays = {name for name, _ in group[g.name].arrays()}
        except (KeyError, AttributeError, TypeError):  # missing, or an array where a group belongs
            raise StoreError(f"{str(p)!r} is a damaged catalog: it has no {g.name!r} "
                             f"group") from None
        missing = [a.name for a in arrays_of(fmt) if a.group == g.name and a.name not in arrays]
        if missing:
            raise StoreError(f"{str(p)!r} is a damaged catalog: {g.name!r} lacks the arrays "
                             f"{', '.join(missing)}")


def read_group(group, name: str, rows: dict) -> dict:
    """Every array of one group as NumPy arrays, each cut to its committed rows (``rows``:
    :func:`._schema.committed_rows`)."""
    return {key: np.asarray(arr[:rows[row_symbol(name, key)]])
            for key, arr in group[name].arrays()}


def open_catalog(path, attrs: dict | None = None) -> StoredCatalog:
    """Open a catalog store read-only.

    Parameters
    ----------
    path : str or path-like
        The store directory.
    attrs : dict, optional
        Its attributes when the caller has just read them (:func:`read_attributes`).

    Returns
    -------
    StoredCatalog
        ``attrs`` (a dict) and the arrays of ``states/``, ``trials/`` and ``commits/`` as NumPy
        arrays cut to the committed rows (``n_states``, ``trials_done``, the commit count).

    Raises
    ------
    StoreError
        If the path is not a catalog of a format this version reads (``READABLE_FORMATS``).
    """
    p = check_store_path(path)
    attrs = read_attributes(p) if attrs is None else attrs
    group = zarr.open_group(str(p), mode="r", use_consolidated=False)
    rows = committed_rows(attrs)
    s = rows["S"]
    states, trials = read_group(group, "states", rows), read_group(group, "trials", rows)
    # counts and spreads follow from the per-trial log, which a commit writes before its
    # attributes; the stored columns may run ahead of the commit point after a kill
    states["count"], states["spread"] = counts_and_spreads(trials["state"], trials["distance"], s)
    # so do the first trials (a commit rewrites that column whole, before its attributes)
    states["first_trial"] = first_trials(trials["state"], s)
    explore = {}
    if format_version(attrs["format"]) >= 3:
        explore = read_group(group, "explore", rows)
        states["explored"], states["gamma_star"] = _committed_exploration(
            {**EMPTY_EXPLORATION, **attrs.get("explore", {})}, explore, states["gamma_star"], s)
    else:  # formats /1 and /2
        states["explored"] = np.zeros(s, dtype=bool)
        states["gamma_star"] = np.full(s, np.nan)
    # where each state came from: 1 explored only, 2 sampled only, 3 both
    states["origin"] = (states["explored"].astype(np.int8)
                        + 2 * (states["count"] > 0).astype(np.int8))
    return StoredCatalog(str(p), attrs, states, trials, read_group(group, "commits", rows),
                         explore)


def first_trials(trial_state, n_states: int) -> np.ndarray:
    """(n_states,) the first trial of each state in the per-trial log, -1 where none."""
    states = np.asarray(trial_state, dtype=np.int64)
    out = np.full(n_states, -1, dtype=np.int64)
    rows = np.flatnonzero(states >= 0)
    found, first = np.unique(states[rows], return_index=True)
    out[found[found < n_states]] = rows[first[found < n_states]]
    return out


def _committed_exploration(e: dict, explore: dict, gamma_star, n_states: int):
    """``explored`` and ``gamma*`` from what the attributes commit, not from the columns.

    A commit rewrites those columns whole before its attributes; after a kill between the two
    they may hold the next commit's values. A state is explored when a committed, carried vertex
    or degenerate point reached it, or a committed record of the saddle, escape or degenerate
    stages names it; gamma* counts for
    the states below the committed ``gamma_star_done``.
    """
    explored = np.zeros(n_states, dtype=bool)
    for name, rows in (("vertex_state", e["n_carried"]),
                       ("dead_end_state", e.get("n_carried_dead_ends", 0))):
        reached = explore[name][:rows]
        explored[reached[(reached >= 0) & (reached < n_states)]] = True
    escaped = [k for record in FIRST_REACH.values() for k in e.get(record, []) if k < n_states]
    explored[escaped] = True
    gamma_star = np.array(gamma_star, dtype=np.float64)
    gamma_star[int(e.get("gamma_star_done", 0)):] = np.nan
    return explored, gamma_star


@contextmanager
def store_lock(path):
    """Hold an exclusive ``flock`` on the store directory itself (freed by the kernel on death)."""
    fd = os.open(str(path), os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StoreError(f"store {str(path)!r} is in use by another campaign") from None
        yield
    finally:
        os.close(fd)
