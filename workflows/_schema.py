"""The catalog store's schema, stated once: its groups and arrays, the format that introduced
each, and how a commit writes and a resume cuts it.

Creating a store, checking one, cutting it back to its commit, reading it and writing a commit
(the walk's rows included) all read :data:`ARRAYS`; the table of docs/store.md is
:func:`markdown_table` (a test keeps the two equal). A protocol's own arrays (the registry's
``arrays``, :mod:`._protocols`) join a group of this table and take its row count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import hard

from ._catalog import UNWRITTEN

__all__ = ["FORMAT", "READABLE_FORMATS", "RULES_REVISION", "format_version", "Group", "Array",
           "GROUPS", "ARRAYS", "ROW_COUNTS", "arrays_of", "groups_of", "find_array", "row_symbol",
           "group_chunk", "committed_rows", "markdown_table", "VERTEX_KINDS", "DEAD_END_STATUS",
           "NOT_CARRIED", "CARRIED_NOT_MS", "FIRST_REACH", "EMPTY_EXPLORATION", "TABLE_BEGIN",
           "TABLE_END"]

FORMAT_NAME = "mspackings-catalog"
FORMAT_VERSION = 4
FORMAT = f"{FORMAT_NAME}/{FORMAT_VERSION}"
#: Formats this version reads: each holds the arrays of the table introduced up to its number
#: (/2 added the protocol-specific arrays, /3 exploration, /4 the soft saddles).
READABLE_FORMATS = tuple(f"{FORMAT_NAME}/{v}" for v in range(1, FORMAT_VERSION + 1))
#: Revision of the rules a store's trials were made and merged under (engine and catalog). 2: the
#: Newton finish only at a minimum, mirror images apart with mirror off, a continuous vibrated
#: floor. A store of another revision is read as usual but not resumed (two rules in one log).
RULES_REVISION = 2

#: Vertex kinds as stored in ``explore/vertex_kind``: the walk's own codes.
VERTEX_KINDS = hard.VERTEX_KINDS
#: Dead-end statuses as stored in the third column of ``explore/dead_ends``.
DEAD_END_STATUS = ("degenerate", "failed")
#: ``explore/vertex_state`` of a vertex not carried to the soft scene (a ceiling vertex, or not
#: yet).
NOT_CARRIED = -1
#: ``explore/vertex_state`` of a carried vertex whose soft packing is not MS.
CARRIED_NOT_MS = -2
#: The keys of ``attrs["explore"]`` that record, in order, the states a stage reached before
#: any other did (by the stage: degenerate bases past the first, saddles, escape moves).
FIRST_REACH = {"degenerate": "degenerate_explored", "saddle": "saddle_explored",
               "escape": "escape_explored"}
#: An empty exploration: what ``attrs["explore"]`` holds before any walk.
EMPTY_EXPLORATION = {"n_vertices": 0, "n_edges": 0, "n_dead_ends": 0, "vertices_done": 0,
                     "n_carried": 0, "closed": False, "stage": "none", "seeds": 0,
                     "wall_seconds": 0.0, "traces": 0, "n_saddles": 0}


def format_version(fmt: str) -> int:
    """The number of a readable format's name (``"mspackings-catalog/2"`` -> 2)."""
    return int(fmt.rsplit("/", 1)[1])


@dataclass(frozen=True)
class Group:
    """One group of the store: rows per chunk of its arrays, and the row count of a protocol's
    arrays in it (``None``: every array of the group is in the table)."""

    name: str
    chunk: int
    rows: str | None
    since: int


@dataclass(frozen=True)
class Array:
    """One array of the store.

    ``shape`` is its row count's symbol (:data:`ROW_COUNTS`) and then its row shape, in numbers
    and ``"N"`` or ``"2N"`` (the disks). ``write`` is how a commit writes it: ``"rows"`` appends
    the rows added since the last commit, ``"column"`` rewrites a column whose rows change after
    they are stored (unless equal to what the last commit wrote), ``"commit"`` appends one row
    per commit. ``fill`` None is zarr's default (the empty string for ``"str"``).
    """

    group: str
    name: str
    dtype: str  # a NumPy dtype's name, or "str" (variable-length UTF-8)
    shape: tuple
    fill: object
    write: str
    since: int
    meaning: str

    @property
    def path(self) -> str:
        return f"{self.group}/{self.name}"

    @property
    def rows(self) -> str:
        return self.shape[0]

    def row_shape(self, n: int) -> tuple:
        """The shape of one row for ``n`` disks."""
        return tuple({"N": n, "2N": 2 * n}.get(d, d) for d in self.shape[1:])

    def zarr_dtype(self):
        return str if self.dtype == "str" else self.dtype

    def numpy_dtype(self):
        """The dtype values are written in (object for strings)."""
        return object if self.dtype == "str" else np.dtype(self.dtype)


STATE_CHUNK = 1024
VERTEX_CHUNK = 16384
TRIAL_CHUNK = 65536
COMMIT_CHUNK = 4096
#: The groups, in the order they are created.
GROUPS = (Group("states", STATE_CHUNK, "S", 1), Group("explore", VERTEX_CHUNK, None, 3),
          Group("trials", TRIAL_CHUNK, "T", 1), Group("commits", COMMIT_CHUNK, "C", 1))
#: Where each row count is committed: a key of the root attributes, or of ``explore``.
ROW_COUNTS = {"S": ("n_states",), "T": ("trials_done",), "C": ("n_commits",),
              "V": ("explore", "n_vertices"), "E": ("explore", "n_edges"),
              "D": ("explore", "n_dead_ends"), "P": ("explore", "n_saddles")}
_ROW_NAMES = {"S": "states", "T": "trials", "C": "commits", "V": "the walk's vertices",
              "E": "its edges", "D": "its dead ends",
              "P": "the soft saddles", "N": "disks"}

_NAN = float("nan")
_KINDS = ", ".join(f"{k} {kind}" for k, kind in enumerate(VERTEX_KINDS))
_DEAD = " / ".join(f"{k} {status}" for k, status in enumerate(DEAD_END_STATUS))

#: Every array of a new store, in the order they are created.
ARRAYS = (
    Array("states", "positions", "float64", ("S", "N", 2), _NAN, "rows", 1,
          "the first packing of each state"),
    Array("states", "rattlers", "bool", ("S", "N"), False, "rows", 1, "its rattlers"),
    Array("states", "eigenvalues", "float64", ("S", "2N"), _NAN, "rows", 1,
          "ascending spectrum over non-rattlers, NaN-padded at the end"),
    Array("states", "count", "int64", ("S",), 0, "column", 1, "trials in the state"),
    Array("states", "first_trial", "int64", ("S",), -1, "column", 1,
          "the trial that found it (states are numbered by first appearance), -1 none"),
    Array("states", "graph_key", "str", ("S",), None, "rows", 1,
          "canonical key of the first packing's contact network"),
    Array("states", "spread", "float64", ("S",), _NAN, "column", 1,
          "largest Delta R from the first packing to any later packing of the state"),
    Array("states", "explored", "bool", ("S",), False, "column", 3, "found by exploration"),
    Array("states", "gamma_star", "float64", ("S",), _NAN, "column", 3,
          "gamma* from `stiffness_threshold` (NaN: not computed or lost on the way down)"),
    Array("explore", "vertex_positions", "float64", ("V", "N", 2), _NAN, "rows", 3,
          "the walk's vertices in id order"),
    Array("explore", "vertex_active", "int32", ("V", "2N"), -9, "rows", 3,
          "its 2N active constraints, sorted (indices of `constraint_labels(N)`)"),
    Array("explore", "vertex_forces", "float64", ("V", "2N"), _NAN, "rows", 3,
          "the force on each active constraint"),
    Array("explore", "vertex_kind", "int8", ("V",), -1, "rows", 3, f"kind: {_KINDS}"),
    Array("explore", "vertex_energy", "float64", ("V",), _NAN, "rows", 3,
          "its energy, sum m_i y_i"),
    Array("explore", "vertex_state", "int32", ("V",), -9, "column", 3,
          f"the soft state a vertex was carried to; {NOT_CARRIED} not carried (a ceiling vertex, "
          f"or not yet), {CARRIED_NOT_MS} its soft packing is not MS"),
    Array("explore", "edges", "int32", ("E", 4), -9, "rows", 3,
          "(source, dropped constraint, target, added constraint), each edge once"),
    Array("explore", "edge_length", "float64", ("E",), _NAN, "rows", 3, "its length"),
    Array("explore", "dead_ends", "int32", ("D", 3), -9, "rows", 3,
          f"(source, dropped, {_DEAD}); source -1 for a degenerate seed"),
    Array("explore", "dead_end_positions", "float64", ("D", "N", 2), _NAN, "rows", 3,
          "where it ended"),
    Array("explore", "dead_end_state", "int32", ("D",), -9, "column", 3,
          "the soft state of a degenerate point, as `vertex_state`"),
    Array("explore", "saddle_states", "int32", ("P", 3), -9, "rows", 4,
          f"(the state searched from, the state each side descends to); {CARRIED_NOT_MS} a side "
          f"that ends in no MS packing; one row per pair of states and saddle energy"),
    Array("explore", "saddle_energy", "float64", ("P",), _NAN, "rows", 4,
          "U at the saddle (a barrier is this minus a side's energy)"),
    Array("explore", "saddle_positions", "float64", ("P", "N", 2), _NAN, "rows", 4,
          "where the saddle is"),
    Array("trials", "state", "int32", ("T",), UNWRITTEN, "rows", 1,
          f"the state of each trial; -1 not MS, -2 not converged, {UNWRITTEN} unwritten"),
    Array("trials", "distance", "float64", ("T",), _NAN, "rows", 1,
          "Delta R of an MS trial to its state's first packing (0 for the first; NaN otherwise)"),
    Array("commits", "trials_done", "int64", ("C",), -1, "commit", 1, "trials done at a commit"),
    Array("commits", "n_states", "int64", ("C",), -1, "commit", 1, "states at a commit"),
    Array("commits", "wall_seconds", "float64", ("C",), _NAN, "commit", 1,
          "the campaign's seconds at a commit"),
)
_BY_PATH = {a.path: a for a in ARRAYS}
_GROUP = {g.name: g for g in GROUPS}


def arrays_of(fmt: str) -> tuple:
    """The table's arrays a store of format ``fmt`` holds (a readable format's name)."""
    version = format_version(fmt)
    return tuple(a for a in ARRAYS if a.since <= version)


def groups_of(fmt: str) -> tuple:
    """The groups a store of format ``fmt`` holds."""
    version = format_version(fmt)
    return tuple(g for g in GROUPS if g.since <= version)


def find_array(group: str, name: str) -> Array | None:
    """The table's entry of an array (None for a protocol's own arrays)."""
    return _BY_PATH.get(f"{group}/{name}")


def row_symbol(group: str, name: str) -> str:
    """The row count of an array of the store, a protocol's arrays included."""
    found = find_array(group, name)
    return found.rows if found is not None else _GROUP[group].rows


def group_chunk(group: str) -> int:
    """Rows per chunk of a group's arrays (a protocol's arrays may set their own)."""
    return _GROUP[group].chunk


def committed_rows(attrs: dict) -> dict:
    """Each row count's committed value under a store's attributes (symbol -> rows)."""
    e = {**EMPTY_EXPLORATION, **attrs.get("explore", {})}
    out = {}
    for symbol, key in ROW_COUNTS.items():
        out[symbol] = int(e[key[1]] if key[0] == "explore" else attrs[key[0]])
    return out


def _shape_text(a: Array) -> str:
    return "(" + ", ".join(str(d) for d in a.shape) + (",)" if len(a.shape) == 1 else ")")


_WRITES = {"rows": "appended", "column": "rewritten", "commit": "one row a commit"}
#: The lines of docs/store.md around the rendered table.
TABLE_BEGIN = "<!-- the schema table: mspackings.workflows._schema.markdown_table() -->"
TABLE_END = "<!-- end of the schema table -->"


def markdown_table() -> str:
    """The table of docs/store.md: every array, by the format that introduced it (between
    :data:`TABLE_BEGIN` and :data:`TABLE_END` there)."""
    lines = ["| array | format | dtype, shape | a commit | meaning |", "|---|---|---|---|---|"]
    for a in sorted(ARRAYS, key=lambda a: a.since):  # stable: the table's order within a format
        lines.append(f"| `{a.path}` | /{a.since} | {a.dtype} {_shape_text(a)} | "
                     f"{_WRITES[a.write]} | {a.meaning} |")
    legend = ", ".join(f"{s} {name}" for s, name in _ROW_NAMES.items())
    return "\n".join(lines) + f"\n\nRow counts: {legend}.\n"
