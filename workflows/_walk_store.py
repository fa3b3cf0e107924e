"""The walk in the store: a walker's vertices, edges and dead ends and the soft saddles as the
``explore/`` arrays of the schema (:mod:`._schema`), and a walker re-entered from them."""

from __future__ import annotations

import math

import numpy as np

from mspackings.enumerate.hard import DeadEnd, Trace

from ._schema import ARRAYS, DEAD_END_STATUS

__all__ = ["walk_rows", "restore_walk", "restore_saddles", "SaddleRows", "SAME_SADDLE_ENERGY"]

_WALK_ARRAYS = tuple(a.name for a in ARRAYS if a.group == "explore")

#: Two saddles that join the same two states are one transition when their energies agree to
#: this (absolute, in eps; the states' energies are of order 0.01 to 1). One saddle found from
#: its two sides was measured to agree in energy to 3e-17 at N = 5 (268 searches' saddles
#: against the stored ones); 1e-12 leaves room for softer saddles, whose energy error F^2 /
#: lambda grows as their softest curvature lambda falls. Distinct saddles of one pair at one
#: energy are one transition too: images under a swap or the mirror, or points of a flat family
#: (a disk free to slide along the floor), which the N = 5 saddles show at Delta R up to 0.5.
SAME_SADDLE_ENERGY = 1e-12


class SaddleRows:
    """The soft saddles of an exploration, one per pair of states and energy (a transition), in
    the order they were found: for each, the state searched from, the states its two sides
    descend to, its energy and positions."""

    def __init__(self, states=(), energy=(), positions=()):
        self.states = [tuple(int(v) for v in row) for row in states]
        self.energy = [float(u) for u in energy]
        self.positions = [np.array(x) for x in positions]
        self._energies = {}  # (lower side, higher side) -> energies of the saddles between them
        for row, u in zip(self.states, self.energy):
            self._energies.setdefault(_pair(row), []).append(u)

    def __len__(self):
        return len(self.energy)

    def add(self, searched: int, sides, energy: float, positions) -> bool:
        """Add a saddle unless one between the same states has its energy; whether added."""
        row = (int(searched), int(sides[0]), int(sides[1]))
        known = self._energies.setdefault(_pair(row), [])
        if any(abs(energy - u) <= SAME_SADDLE_ENERGY for u in known):
            return False
        known.append(float(energy))
        self.states.append(row)
        self.energy.append(float(energy))
        self.positions.append(np.asarray(positions))
        return True


def _pair(row) -> tuple:
    return min(row[1], row[2]), max(row[1], row[2])


def walk_rows(walker, vertex_state, dead_end_state, saddles: SaddleRows) -> dict:
    """Every ``explore/`` array of the schema, from row 0, as a commit writes it (cast to the
    schema's dtypes there).

    ``vertex_state`` and ``dead_end_state``: the soft state each vertex and each dead end was
    carried to, one entry each (``NOT_CARRIED`` where none); ``saddles`` the soft saddles.
    """
    w = walker
    vertices = w.vertex_arrays()
    edges, lengths = w.edge_arrays()
    rows = {"vertex_positions": vertices["positions"], "vertex_active": vertices["active"],
            "vertex_forces": vertices["forces"], "vertex_kind": vertices["kind"],
            "vertex_energy": vertices["energy"],
            "vertex_state": vertex_state,
            "edges": edges, "edge_length": lengths,
            "dead_ends": [(d.source, d.dropped, DEAD_END_STATUS.index(d.status))
                          for d in w.dead_ends],
            "dead_end_positions": [d.trace.positions for d in w.dead_ends],
            "dead_end_state": dead_end_state,
            "saddle_states": saddles.states, "saddle_energy": saddles.energy,
            "saddle_positions": saddles.positions}
    return {name: rows[name] for name in _WALK_ARRAYS}


def restore_walk(walker, e: dict, info: dict) -> tuple[list, list]:
    """Re-enter a committed walk into ``walker``: vertices in id order, then edges and dead
    ends (``e``: the ``explore/`` arrays cut to the commit; ``info``: the ``explore``
    attribute). Returns the vertices' and dead ends' carried states."""
    walker.restore_vertices(np.asarray(e["vertex_positions"]), np.asarray(e["vertex_active"]),
                            np.asarray(e["vertex_forces"]), np.asarray(e["vertex_kind"]),
                            np.asarray(e["vertex_energy"]))
    walker.restore_edges(np.asarray(e["edges"]), np.asarray(e["edge_length"]))
    for (source, dropped, status), positions in zip(e["dead_ends"], e["dead_end_positions"]):
        trace = Trace(DEAD_END_STATUS[status], None, None, np.array(positions), math.nan, 0)
        walker.restore_dead_end(DeadEnd(int(source), int(dropped), trace))
    walker.next_vertex = int(info["vertices_done"])
    walker.n_traces = int(info["traces"])
    walker.client_traces = int(info.get("client_traces", 0))
    return [int(v) for v in e["vertex_state"]], [int(v) for v in e["dead_end_state"]]


def restore_saddles(e: dict) -> SaddleRows:
    """The committed soft saddles (``e``: the ``explore/`` arrays cut to the commit)."""
    return SaddleRows(e["saddle_states"], e["saddle_energy"], e["saddle_positions"])
