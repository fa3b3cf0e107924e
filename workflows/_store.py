"""The Zarr v3 catalog store: layout, commits, locking, resume (README, "Store format")."""

from __future__ import annotations

import fcntl
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from ._catalog import UNWRITTEN, counts_and_spreads

__all__ = ["FORMAT", "RULES_REVISION", "StoreError", "StoredCatalog", "open_catalog", "store_lock", "CatalogStore",
           "check_store_path", "check_new_store_path", "read_attributes"]

FORMAT = "mspackings-catalog/3"
#: Formats this version reads: /1 is /2 without the protocol-specific arrays, /2 is /3 without
#: ``states/explored``, ``states/gamma_star`` and the ``explore/`` group (README).
READABLE_FORMATS = ("mspackings-catalog/1", "mspackings-catalog/2", FORMAT)
#: Revision of the rules a store's trials were made and merged under (engine and catalog). 2: the
#: Newton finish only at a minimum, mirror images apart with mirror off, a continuous vibrated
#: floor. A store of another revision is read as usual but not resumed (two rules in one log).
RULES_REVISION = 2
STATE_CHUNK = 1024
VERTEX_CHUNK = 16384
TRIAL_CHUNK = 65536
COMMIT_CHUNK = 4096
#: Environment variable for tests: "<point>:<k>" kills the process at the k-th commit
#: (1-based) at point "before-arrays", "after-arrays" or "after-attrs".
KILL_VARIABLE = "MSPACKINGS_KILL_AT"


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
    explore: dict = None  # format /3: the walk's vertices, edges and dead ends; else empty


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


#: The arrays every readable format has, by group.
REQUIRED_ARRAYS = {
    "states": ("positions", "rattlers", "eigenvalues", "count", "first_trial", "graph_key", "spread"),
    "trials": ("state", "distance"),
    "commits": ("trials_done", "n_states", "wall_seconds"),
}
#: What format /3 adds: where states came from, their gamma*, and the walk over vertices.
EXPLORE_ARRAYS = {
    "states": ("explored", "gamma_star"),
    "explore": ("vertex_positions", "vertex_active", "vertex_forces", "vertex_kind",
                "vertex_energy", "vertex_state", "edges", "edge_length", "dead_ends",
                "dead_end_positions", "dead_end_state"),
}
#: Vertex kinds as stored in ``explore/vertex_kind``.
VERTEX_KINDS = ("ms", "marginal", "unstable", "ceiling")
#: Dead-end statuses as stored in the third column of ``explore/dead_ends``.
DEAD_END_STATUS = ("degenerate", "failed")
#: ``explore/vertex_state`` of a vertex not carried to the soft scene (or not MS/marginal).
NOT_CARRIED = -1
#: ``explore/vertex_state`` of a carried vertex whose soft packing is not MS.
CARRIED_NOT_MS = -2
#: An empty exploration: what ``attrs["explore"]`` holds before any walk.
EMPTY_EXPLORATION = {"n_vertices": 0, "n_edges": 0, "n_dead_ends": 0, "vertices_done": 0,
                     "n_carried": 0, "closed": False, "stage": "none", "seeds": 0,
                     "wall_seconds": 0.0, "traces": 0}


def _explore_rows(name: str, explore: dict) -> int:
    """Committed rows of one ``explore/`` array under the ``explore`` attribute's counts."""
    if name.startswith("vertex_"):
        return explore["n_vertices"]
    return explore["n_dead_ends"] if name.startswith("dead_end") else explore["n_edges"]


def _required(fmt: str) -> dict:
    if fmt != FORMAT:
        return REQUIRED_ARRAYS
    out = {sub: tuple(names) for sub, names in REQUIRED_ARRAYS.items()}
    for sub, names in EXPLORE_ARRAYS.items():
        out[sub] = out.get(sub, ()) + names
    return out


def _check_schema(p: Path, group, fmt: str = FORMAT):
    """A StoreError naming the first group or array a damaged store lacks."""
    for sub, names in _required(fmt).items():
        try:
            arrays = {name for name, _ in group[sub].arrays()}
        except (KeyError, AttributeError, TypeError):  # missing, or an array where a group belongs
            raise StoreError(f"{str(p)!r} is a damaged catalog: it has no {sub!r} group") from None
        missing = [name for name in names if name not in arrays]
        if missing:
            raise StoreError(f"{str(p)!r} is a damaged catalog: {sub!r} lacks the arrays "
                             f"{', '.join(missing)}")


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
    s, t, c = attrs["n_states"], attrs["trials_done"], attrs["n_commits"]

    def cut(sub, rows):
        g = group[sub]
        return {name: np.asarray(arr[:rows]) for name, arr in g.arrays()}

    states, trials = cut("states", s), cut("trials", t)
    # counts and spreads follow from the per-trial log, which a commit writes before its
    # attributes; the stored columns may run ahead of the commit point after a kill
    states["count"], states["spread"] = counts_and_spreads(trials["state"], trials["distance"], s)
    # so do the first trials (a commit rewrites that column whole, before its attributes)
    states["first_trial"] = first_trials(trials["state"], s)
    explore = {}
    if attrs["format"] == FORMAT:
        e = {**EMPTY_EXPLORATION, **attrs.get("explore", {})}
        for name, arr in group["explore"].arrays():
            explore[name] = np.asarray(arr[:_explore_rows(name, e)])
        states["explored"], states["gamma_star"] = _committed_exploration(
            e, explore, states["gamma_star"], s)
    else:  # formats /1 and /2
        states["explored"] = np.zeros(s, dtype=bool)
        states["gamma_star"] = np.full(s, np.nan)
    # where each state came from: 1 explored only, 2 sampled only, 3 both
    states["origin"] = (states["explored"].astype(np.int8)
                        + 2 * (states["count"] > 0).astype(np.int8))
    return StoredCatalog(str(p), attrs, states, trials, cut("commits", c), explore)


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
    or degenerate point reached it, or the committed escape record names it; gamma* counts for
    the states below the committed ``gamma_star_done``.
    """
    explored = np.zeros(n_states, dtype=bool)
    for name, rows in (("vertex_state", e["n_carried"]),
                       ("dead_end_state", e.get("n_carried_dead_ends", 0))):
        reached = explore[name][:rows]
        explored[reached[(reached >= 0) & (reached < n_states)]] = True
    escaped = [k for k in e.get("escape_explored", []) if k < n_states]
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


def _maybe_kill(point: str, commit_number: int):
    spec = os.environ.get(KILL_VARIABLE)
    if spec:
        where, _, k = spec.partition(":")
        if where == point and int(k or 1) == commit_number:
            sys.stderr.flush()
            os.kill(os.getpid(), 9)


class CatalogStore:
    """Writer of one catalog store; only the campaign's client writes."""

    def __init__(self, path: Path, group):
        self.path = path
        self.group = group
        self.commits = int(group.attrs.get("n_commits", 0))
        self._arrays = None
        self.attrs = None  # the attributes read at opening, until the next commit
        self._columns: dict = {}  # the per-state columns as this writer's last commit left them

    # --- creation and opening ------------------------------------------------------------
    @classmethod
    def create(cls, path, n: int, attrs: dict, arrays: dict | None = None) -> "CatalogStore":
        """A new, empty store with the common arrays and a protocol's ``arrays``.

        ``arrays`` maps a path (``"commits/chain_positions"``) to (row shape, dtype, fill, rows
        per chunk or None), as a protocol's registry entry gives them (``_protocols``).
        """
        p = Path(path)
        group = zarr.open_group(str(p), mode="w-", zarr_format=3)
        states = group.create_group("states")
        f8 = dict(dtype="float64", fill_value=np.nan)
        states.create_array("positions", shape=(0, n, 2), chunks=(STATE_CHUNK, n, 2), **f8)
        states.create_array("rattlers", shape=(0, n), chunks=(STATE_CHUNK, n), dtype="bool", fill_value=False)
        states.create_array("eigenvalues", shape=(0, 2 * n), chunks=(STATE_CHUNK, 2 * n), **f8)
        states.create_array("count", shape=(0,), chunks=(STATE_CHUNK,), dtype="int64", fill_value=0)
        states.create_array("first_trial", shape=(0,), chunks=(STATE_CHUNK,), dtype="int64", fill_value=-1)
        states.create_array("graph_key", shape=(0,), chunks=(STATE_CHUNK,), dtype=str)
        states.create_array("spread", shape=(0,), chunks=(STATE_CHUNK,), **f8)
        states.create_array("explored", shape=(0,), chunks=(STATE_CHUNK,), dtype="bool", fill_value=False)
        states.create_array("gamma_star", shape=(0,), chunks=(STATE_CHUNK,), **f8)
        explore = group.create_group("explore")
        i4 = dict(dtype="int32", fill_value=-9)
        explore.create_array("vertex_positions", shape=(0, n, 2), chunks=(VERTEX_CHUNK, n, 2), **f8)
        explore.create_array("vertex_active", shape=(0, 2 * n), chunks=(VERTEX_CHUNK, 2 * n), **i4)
        explore.create_array("vertex_forces", shape=(0, 2 * n), chunks=(VERTEX_CHUNK, 2 * n), **f8)
        explore.create_array("vertex_kind", shape=(0,), chunks=(VERTEX_CHUNK,), dtype="int8", fill_value=-1)
        explore.create_array("vertex_energy", shape=(0,), chunks=(VERTEX_CHUNK,), **f8)
        explore.create_array("vertex_state", shape=(0,), chunks=(VERTEX_CHUNK,), **i4)
        explore.create_array("edges", shape=(0, 4), chunks=(VERTEX_CHUNK, 4), **i4)
        explore.create_array("edge_length", shape=(0,), chunks=(VERTEX_CHUNK,), **f8)
        explore.create_array("dead_ends", shape=(0, 3), chunks=(VERTEX_CHUNK, 3), **i4)
        explore.create_array("dead_end_positions", shape=(0, n, 2), chunks=(VERTEX_CHUNK, n, 2), **f8)
        explore.create_array("dead_end_state", shape=(0,), chunks=(VERTEX_CHUNK,), **i4)
        trials = group.create_group("trials")
        trials.create_array("state", shape=(0,), chunks=(TRIAL_CHUNK,), dtype="int32", fill_value=UNWRITTEN)
        trials.create_array("distance", shape=(0,), chunks=(TRIAL_CHUNK,), **f8)
        commits = group.create_group("commits")
        for name, dtype in (("trials_done", "int64"), ("n_states", "int64"), ("wall_seconds", "float64")):
            commits.create_array(name, shape=(0,), chunks=(COMMIT_CHUNK,), dtype=dtype,
                                 fill_value=np.nan if dtype == "float64" else -1)
        default_rows = {"states": STATE_CHUNK, "trials": TRIAL_CHUNK, "commits": COMMIT_CHUNK}
        for where, (row, dtype, fill, rows) in (arrays or {}).items():
            sub, name = where.split("/")
            group[sub].create_array(name, shape=(0,) + tuple(row),
                                    chunks=(rows or default_rows[sub],) + tuple(row),
                                    dtype=dtype, fill_value=fill)
        group.update_attributes({"saturated": False, **attrs, "format": FORMAT,
                                 "rules_revision": RULES_REVISION, "trials_done": 0,
                                 "n_states": 0, "n_commits": 0, "last_new_trial": -1,
                                 "wall_seconds": 0.0, "explore": dict(EMPTY_EXPLORATION)})
        return cls(p, group)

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
        store._cut(attrs["trials_done"], attrs["n_states"], attrs["n_commits"],
                   attrs.get("explore"))
        return store

    @classmethod
    def reopen(cls, path) -> "CatalogStore":
        """Open a store this process has just created (after it was moved into place)."""
        return cls(Path(path), zarr.open_group(str(path), mode="r+", use_consolidated=False))

    def _cut(self, t: int, s: int, c: int, explore=None):
        g = self.group
        if explore is not None:
            for name, arr in g["explore"].arrays():
                length = _explore_rows(name, explore)
                if arr.shape[0] != length:
                    arr.resize((length,) + arr.shape[1:])
        for name, arr in g["states"].arrays():
            if arr.shape[0] != s:
                arr.resize((s,) + arr.shape[1:])
        for name, arr in g["trials"].arrays():
            if arr.shape[0] != t:
                arr.resize((t,))
        for name, arr in g["commits"].arrays():
            if arr.shape[0] != c:
                arr.resize((c,) + arr.shape[1:])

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
        """Append new rows, update counts and spreads, log the commit, then write the attributes.

        The array writes run concurrently (each grows its array and writes all its new rows);
        only when all are done are the attributes written, in one write of the root zarr.json:
        that is the commit point. Readers and resumes use rows below ``trials_done`` and
        ``n_states`` only. ``commit_rows`` (a dict name -> row) appends one row to each of the
        protocol's ``commits/<name>`` arrays (the vibrated protocol: where each chain's cycle
        ``trials_done // K`` starts), so a resume reads the row of its own commit. ``walk`` (an exploration, format /3) is a dict of the ``explore/``
        arrays' rows from row 0, each array grown and written from its stored length, and
        ``attrs["explore"]`` must hold their counts. Per-state columns that change after a
        state is founded (count, spread, first trial, explored, gamma*) are rewritten whole,
        unless equal to what this writer's last commit wrote.
        A store of format /2 stays /2: arrays it lacks are not written.
        """
        h = self._handles()
        number = self.commits + 1
        _maybe_kill("before-arrays", number)
        t0 = h["trials/state"].shape[0]
        s0 = h["states/count"].shape[0]
        t1, s1 = catalog.trials_done, catalog.n_states
        writes = []  # (array, new length or None, slice, values)
        if t1 > t0:
            writes.append(("trials/state", t1, slice(t0, t1),
                           np.asarray(catalog.trial_state[t0:t1], dtype=np.int32)))
            writes.append(("trials/distance", t1, slice(t0, t1),
                           np.asarray(catalog.trial_distance[t0:t1], dtype=np.float64)))
        if s1 > s0:
            for name, values in (
                    ("positions", np.array(catalog.positions[s0:s1])),
                    ("rattlers", np.array(catalog.rattlers[s0:s1])),
                    ("eigenvalues", np.array(catalog.eigenvalues[s0:s1])),
                    ("graph_key", np.array(catalog.graph_key[s0:s1], dtype=object))):
                writes.append((f"states/{name}", s1, slice(s0, s1), values))
        columns = {}
        if s1:
            for name, values, dtype in (("count", catalog.count, np.int64),
                                        ("spread", catalog.spread, np.float64),
                                        ("first_trial", catalog.first_trial, np.int64),
                                        ("explored", catalog.explored, bool),
                                        ("gamma_star", catalog.gamma_star, np.float64)):
                if f"states/{name}" not in h:
                    continue
                columns[name] = values = np.asarray(values, dtype=dtype)
                last = self._columns.get(name)
                if last is None or not np.array_equal(last, values, equal_nan=dtype is np.float64):
                    writes.append((f"states/{name}", s1, slice(0, s1), values))
        for name, values in (walk or {}).items():
            start = h[f"explore/{name}"].shape[0]
            if name in ("vertex_state", "dead_end_state"):
                start = 0  # set when carried, after the row was stored
            if len(values) > start:
                writes.append((f"explore/{name}", len(values), slice(start, len(values)),
                               np.asarray(values[start:])))
        for name, value in (("trials_done", t1), ("n_states", s1), ("wall_seconds", wall_seconds)):
            writes.append((f"commits/{name}", number, slice(number - 1, number), np.asarray([value])))
        for name, row in (commit_rows or {}).items():
            writes.append((f"commits/{name}", number, slice(number - 1, number),
                           np.asarray(row)[None]))

        def grow_and_write(write):
            key, length, where, values = write
            arr = h[key]
            if arr.shape[0] != length:
                arr.resize((length,) + arr.shape[1:])
            arr[where] = values

        # each write is one array's own chunks: they run side by side (zarr releases the GIL
        # in its I/O), and ``list`` re-raises the first failure before the attributes move
        with ThreadPoolExecutor(max_workers=min(8, len(writes))) as pool:
            list(pool.map(grow_and_write, writes))
        _maybe_kill("after-arrays", number)
        # one write of zarr.json: ``attrs.update`` would write it once per key
        self.group.update_attributes({**attrs, "trials_done": t1, "n_states": s1,
                                      "n_commits": number, "wall_seconds": wall_seconds})
        self.commits = number
        self.attrs = None
        self._columns = columns  # a column equal to its last commit's is not written again
        _maybe_kill("after-attrs", number)


# --- the stiffness/ group (report --stiffness) -----------------------------------------------
# The gamma* sweeps the report follows, read and written here so that this module owns every
# write to a store.
__all__ += ["read_stiffness", "write_stiffness"]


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
