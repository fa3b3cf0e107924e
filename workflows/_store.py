"""The Zarr v3 catalog store's writer: creation, commits, resume, and the ``stiffness/`` group.

Every write to a store is here, through zarr's public API, and follows the schema
(:mod:`._schema`, docs/store.md). Reading is :mod:`._reader`; its names are offered here too,
as the store's one public face.
"""

from __future__ import annotations

import os
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import zarr

from ._reader import (StoreError, StoredCatalog, check_new_store_path, check_store_path,
                      open_catalog, read_attributes, store_lock)
from ._schema import (ARRAYS, CARRIED_NOT_MS, DEAD_END_STATUS, EMPTY_EXPLORATION, FORMAT, GROUPS,
                      NOT_CARRIED, READABLE_FORMATS, RULES_REVISION, VERTEX_KINDS,
                      committed_rows, find_array, group_chunk, groups_of, row_symbol)

__all__ = ["FORMAT", "READABLE_FORMATS", "RULES_REVISION", "StoreError", "StoredCatalog",
           "open_catalog", "store_lock", "CatalogStore", "check_store_path",
           "check_new_store_path", "read_attributes", "read_stiffness", "write_stiffness",
           "VERTEX_KINDS", "DEAD_END_STATUS", "NOT_CARRIED", "CARRIED_NOT_MS",
           "EMPTY_EXPLORATION"]

#: Environment variable for tests: "<point>:<k>" kills the process at the k-th commit
#: (1-based) at point "before-arrays", "after-arrays" or "after-attrs".
KILL_VARIABLE = "MSPACKINGS_KILL_AT"


def _maybe_kill(point: str, commit_number: int):
    spec = os.environ.get(KILL_VARIABLE)
    if spec:
        where, _, k = spec.partition(":")
        if where == point and int(k or 1) == commit_number:
            sys.stderr.flush()
            os.kill(os.getpid(), 9)


class CatalogStore:
    """Writer of one catalog store; only the job's client writes."""

    def __init__(self, path: Path, group):
        self.path = path
        self.group = group
        self.commits = int(group.attrs.get("n_commits", 0))
        self._arrays = None
        self.attrs = None  # the attributes read at opening, until the next commit
        self._columns: dict = {}  # the "column" arrays as this writer's last commit left them

    # --- creation and opening ------------------------------------------------------------
    @classmethod
    def create(cls, path, n: int, attrs: dict, arrays: dict | None = None) -> "CatalogStore":
        """A new, empty store with the schema's arrays and a protocol's ``arrays``.

        ``arrays`` maps a path (``"commits/chain_positions"``) to (row shape, dtype, fill, rows
        per chunk or None), as a protocol's registry entry gives them (``_protocols``).
        """
        p = Path(path)
        group = zarr.open_group(str(p), mode="w-", zarr_format=3)
        subs = {g.name: group.create_group(g.name) for g in GROUPS}
        for a in ARRAYS:
            row = a.row_shape(n)
            fill = {} if a.fill is None else {"fill_value": a.fill}
            subs[a.group].create_array(a.name, shape=(0,) + row,
                                       chunks=(group_chunk(a.group),) + row,
                                       dtype=a.zarr_dtype(), **fill)
        for where, (row, dtype, fill, rows) in (arrays or {}).items():
            sub, name = where.split("/")
            subs[sub].create_array(name, shape=(0,) + tuple(row),
                                   chunks=(rows or group_chunk(sub),) + tuple(row),
                                   dtype=dtype, fill_value=fill)
        group.update_attributes({"saturated": False, **attrs, "format": FORMAT,
                                 "rules_revision": RULES_REVISION, "trials_done": 0,
                                 "n_states": 0, "n_commits": 0, "last_new_trial": -1,
                                 "wall_seconds": 0.0, "explore": dict(EMPTY_EXPLORATION)})
        return cls(p, group)

    @classmethod
    def create_in_place(cls, path: Path, n: int, attrs: dict, arrays: dict,
                        stack) -> "CatalogStore":
        """:meth:`create`, built beside ``path`` under a lock held by ``stack`` and renamed in:
        a kill while creating leaves no half-made store at the path (an empty directory there
        is replaced)."""
        building = path.parent / f".{path.name}.creating-{os.getpid()}"
        shutil.rmtree(building, ignore_errors=True)
        building.mkdir(parents=True)
        stack.enter_context(store_lock(building))  # the lock follows the directory's rename
        cls.create(building, n, attrs, arrays)
        if path.is_dir():
            path.rmdir()
        os.rename(building, path)
        return cls.reopen(path)

    @classmethod
    def open_for_resume(cls, path, attrs: dict | None = None) -> "CatalogStore":
        """Open an existing store, remove partial files a kill left, cut arrays to the commit.

        ``attrs``: the store's attributes when the caller has just read them.
        """
        p = check_store_path(path)
        attrs = read_attributes(p) if attrs is None else attrs
        for partial in p.rglob("*.partial"):
            partial.unlink(missing_ok=True)
        group = zarr.open_group(str(p), mode="r+", use_consolidated=False)
        store = cls(p, group)
        store.attrs = attrs
        store._cut(attrs)
        return store

    @classmethod
    def reopen(cls, path) -> "CatalogStore":
        """Open a store this process has just created (after it was moved into place)."""
        return cls(Path(path), zarr.open_group(str(path), mode="r+", use_consolidated=False))

    def _cut(self, attrs: dict):
        """Every array back to the rows its row count commits (a kill may leave more)."""
        rows = committed_rows(attrs)
        for g in groups_of(attrs["format"]):
            for name, arr in self.group[g.name].arrays():
                length = rows[row_symbol(g.name, name)]
                if arr.shape[0] != length:
                    arr.resize((length,) + arr.shape[1:])

    def read(self) -> StoredCatalog:
        """The committed catalog (with the attributes read at opening, when opened to resume)."""
        return open_catalog(self.path, self.attrs)

    def write_columns(self, columns: dict):
        """Write whole columns of a protocol's arrays (``{"states/model_stable": values}``),
        each grown to its length; the commit that follows makes them part of the store."""
        for where, values in columns.items():
            arr = self.group[where]
            values = np.asarray(values)
            if arr.shape[0] != len(values):
                arr.resize((len(values),) + arr.shape[1:])
            arr[:] = values
        self._arrays = None

    # --- commits -------------------------------------------------------------------------
    def _handles(self) -> dict:
        """The store's arrays by path, opened once (a resize updates a handle in place)."""
        if self._arrays is None:
            subs = [name for name, _ in self.group.groups()]
            self._arrays = {f"{sub}/{name}": arr for sub in subs
                            for name, arr in self.group[sub].arrays()}
        return self._arrays

    def commit(self, catalog, attrs: dict, wall_seconds: float, commit_rows=None,
               walk=None):
        """Append new rows, rewrite changed columns, log the commit, then write the attributes.

        The array writes run concurrently (each grows its array and writes all its new rows);
        only when all are done are the attributes written, in one write of the root zarr.json:
        that is the commit point. Readers and resumes use the rows each row count commits.

        Parameters
        ----------
        catalog : Catalog
            Asked for its rows beyond the stored ones (:meth:`Catalog.rows`).
        attrs : dict
            Root attributes to write (the row counts are added here).
        wall_seconds : float
            The job's seconds so far.
        commit_rows : dict, optional
            One row for each of the protocol's ``commits/<name>`` arrays (the vibrated
            protocol: where each chain's cycle ``trials_done // K`` starts), so that a resume
            reads the row of its own commit.
        walk : dict, optional
            An exploration (format /3 on): the ``explore/`` arrays by name from row 0;
            ``attrs["explore"]`` must hold their counts.

        Each array is written as the schema says: ``"rows"`` arrays from their stored length,
        ``"column"`` arrays whole unless equal to what this writer's last commit wrote. A
        store of format /2 stays /2: arrays it lacks are not written.
        """
        h = self._handles()
        number = self.commits + 1
        _maybe_kill("before-arrays", number)
        rows = catalog.rows(h["trials/state"].shape[0], h["states/count"].shape[0])
        given = [("trials", rows.trials_from, rows.trials),
                 ("states", rows.states_from, rows.states), ("explore", 0, walk or {})]
        writes, columns = self._writes(h, given)
        for name, value in (("trials_done", rows.trials_done), ("n_states", rows.n_states),
                            ("wall_seconds", wall_seconds)):
            dtype = find_array("commits", name).numpy_dtype()
            writes.append((h[f"commits/{name}"], number, slice(number - 1, number),
                           np.asarray([value], dtype=dtype)))
        for name, row in (commit_rows or {}).items():
            writes.append((h[f"commits/{name}"], number, slice(number - 1, number),
                           np.asarray(row)[None]))

        def grow_and_write(write):
            arr, length, where, values = write
            if arr.shape[0] != length:
                arr.resize((length,) + arr.shape[1:])
            arr[where] = values

        # each write is one array's own chunks: they run side by side (zarr releases the GIL
        # in its I/O), and ``list`` re-raises the first failure before the attributes move
        with ThreadPoolExecutor(max_workers=min(8, len(writes))) as pool:
            list(pool.map(grow_and_write, writes))
        _maybe_kill("after-arrays", number)
        # one write of zarr.json: ``attrs.update`` would write it once per key
        self.group.update_attributes({**attrs, "trials_done": rows.trials_done,
                                      "n_states": rows.n_states, "n_commits": number,
                                      "wall_seconds": wall_seconds})
        self.commits = number
        self.attrs = None
        self._columns = columns  # a column equal to its last commit's is not written again
        _maybe_kill("after-attrs", number)

    def _writes(self, h: dict, given) -> tuple[list, dict]:
        """The (array, new length, rows, values) writes of ``given`` [(group, first row, {name:
        values from that row, or whole for a "column"})], and the columns as now written."""
        writes, columns = [], {}
        for group, first, arrays in given:
            for name, values in arrays.items():
                path = f"{group}/{name}"
                if path not in h:
                    continue
                arr, spec = h[path], find_array(group, name)
                if spec.write == "column":
                    columns[path] = values = _as_rows(values, spec, arr)
                    last = self._columns.get(path)
                    if len(values) and (last is None or not np.array_equal(
                            last, values, equal_nan=values.dtype.kind == "f")):
                        writes.append((arr, len(values), slice(0, len(values)), values))
                    continue
                stored, end = arr.shape[0], first + len(values)
                if end > stored:  # only the new rows are converted
                    writes.append((arr, end, slice(stored, end),
                                   _as_rows(values[stored - first:], spec, arr)))
        return writes, columns


def _as_rows(values, spec, arr) -> np.ndarray:
    """``values`` as rows of ``arr`` in the schema's dtype (an empty list too)."""
    return np.asarray(values, dtype=spec.numpy_dtype()).reshape((-1,) + arr.shape[1:])


# --- the stiffness/ group (report --stiffness) -----------------------------------------------
# The gamma* sweeps the report follows, read and written here so that this module owns every
# write to a store.

def read_stiffness(path, n_states: int):
    """The stored gamma* sweeps of a store's states (``stiffness/``), or empty ones.

    Parameters
    ----------
    path : str or path-like
        The store directory.
    n_states : int
        The states the sweeps are for; a ``stiffness/`` group of another length, or none,
        reads as empty.

    Returns
    -------
    gamma_star : ndarray
        (n_states,) gamma* of each state, NaN where not computed or not found.
    gammas : ndarray
        (n_states, W) the gammas of each state's sweep, NaN past its end.
    centroids : ndarray
        (n_states, W, 2) the centroid of the non-rattlers at each of those gammas.
    computed : ndarray
        (n_states,) bool, the states whose sweep is done (a finite gamma* or the stored mark).

    Raises
    ------
    StoreError
        If a campaign holds the store.
    """
    with store_lock(path):
        group = zarr.open_group(str(path), mode="r", use_consolidated=False)
        if "stiffness" in group and group["stiffness/gamma_star"].shape[0] == n_states:
            g = group["stiffness"]
            gamma_star, gammas, centroids = g["gamma_star"][:], g["gammas"][:], g["centroids"][:]
            computed = ~np.isnan(gamma_star) | np.asarray(g["computed"][:], dtype=bool)
            return gamma_star, gammas, centroids, computed
    return (np.full(n_states, np.nan), np.full((n_states, 1), np.nan),
            np.full((n_states, 1, 2), np.nan), np.zeros(n_states, dtype=bool))


def write_stiffness(path, gamma_star, gammas, centroids, computed):
    """Replace the ``stiffness/`` group's arrays by these (shapes as :func:`read_stiffness`).

    Raises
    ------
    StoreError
        If a campaign holds the store.
    """
    with store_lock(path):
        group = zarr.open_group(str(path), mode="r+", use_consolidated=False)
        sub = group.require_group("stiffness")
        for name, value in (("gamma_star", gamma_star), ("gammas", gammas),
                            ("centroids", centroids), ("computed", computed)):
            if name in sub:
                del sub[name]
            sub.create_array(name, shape=value.shape, dtype=value.dtype,
                             fill_value=False if value.dtype == bool else np.nan)[...] = value
