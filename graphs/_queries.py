"""Queries over a set of states: grouping by network, motif search, per-state statistics."""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

import networkx as nx
import numpy as np
from networkx.algorithms import isomorphism

from mspackings.enumerate import Scene

from ._distance import distance
from ._network import network_statistics

__all__ = ["NetworkGroup", "group_by_network", "parse_motif", "find_motif", "statistics_table"]

_TOKEN = re.compile(r"^(S|L|D|left|right|bottom|side|wall)(\w*)$")
_MATCHES = {
    "S": lambda d: d.get("kind") == "disk" and d.get("species", 0) == 0,
    "L": lambda d: d.get("kind") == "disk" and d.get("species", 0) == 1,
    "D": lambda d: d.get("kind") == "disk",
    "left": lambda d: d.get("name") == "left",
    "right": lambda d: d.get("name") == "right",
    "bottom": lambda d: d.get("name") == "bottom",
    "side": lambda d: d.get("name") in ("left", "right"),
    "wall": lambda d: d.get("kind") == "wall",
}


@dataclass(frozen=True)
class NetworkGroup:
    """States that share one contact network.

    Attributes
    ----------
    key : str
        The canonical key.
    states : tuple of int
        State indices, ascending.
    max_distance : float
        Largest Delta R between two of them (0 for a single state).
    """

    key: str
    states: tuple
    max_distance: float


def group_by_network(scene: Scene, keys, positions=None, rattlers=None, *, mirror=True):
    """Group states by canonical key; with positions, also how far apart each group's states lie.

    Parameters
    ----------
    scene : Scene
    keys : sequence of str
        (S,) canonical keys of the states.
    positions : array_like, optional
        (S, n, 2) first packings, to measure Delta R within groups.
    rattlers : array_like, optional
        (S, n) rattler masks, required with positions.

    Returns
    -------
    list of NetworkGroup
        Largest groups first, then by first state.
    """
    groups: dict[str, list[int]] = {}
    for state, key in enumerate(keys):
        groups.setdefault(str(key), []).append(state)
    out = []
    for key, states in groups.items():
        far = 0.0
        if positions is not None and len(states) > 1:
            if rattlers is None:
                raise ValueError("rattlers are required with positions")
            far = max(distance(scene, positions[a], positions[b], rattlers_a=rattlers[a],
                               rattlers_b=rattlers[b], mirror=mirror)
                      for a, b in itertools.combinations(states, 2))
        out.append(NetworkGroup(key, tuple(states), float(far)))
    out.sort(key=lambda g: (-len(g.states), g.states[0]))
    return out


def parse_motif(text: str) -> nx.Graph:
    """Parse a motif: comma-separated edges ``u-v`` between node tokens.

    A token is a kind followed by an optional label that tells nodes of one kind apart:
    ``S`` small disk, ``L`` large disk, ``D`` any disk, ``left``, ``right``, ``bottom``, ``side``
    (either side wall) and ``wall`` (any wall). ``"S1-left, S1-right"`` is a small disk touching
    both side walls; ``"S1-S2, S2-bottom"`` two touching small disks, one on the floor. Two
    tokens with the same text are one node; distinct tokens match distinct nodes.

    Examples
    --------
    >>> sorted(parse_motif("S1-left, S1-right").edges)
    [('S1', 'left'), ('S1', 'right')]
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError("motif must be a non-empty string of edges such as 'S1-left, S1-right'")
    g = nx.Graph()
    for part in text.split(","):
        ends = [t.strip() for t in part.split("-")]
        if len(ends) != 2:
            raise ValueError(f"motif: edge {part.strip()!r} must be two tokens joined by '-'")
        for token in ends:
            m = _TOKEN.match(token)
            if not m:
                raise ValueError(f"motif: token {token!r} must be S, L, D, left, right, bottom, "
                                 f"side or wall, followed by an optional label")
            g.add_node(token, match=m.group(1))
        if ends[0] == ends[1]:
            raise ValueError(f"motif: edge {part.strip()!r} joins a node to itself")
        g.add_edge(*ends)
    return g


def _node_data(graph):
    out = nx.Graph()
    for v, d in graph.nodes(data=True):
        out.add_node(v, **d, name=v if d.get("kind") == "wall" else None)
    out.add_edges_from(graph.edges)
    return out


def find_motif(graphs, motif) -> list[int]:
    """Indices of the networks that contain ``motif`` (a subgraph monomorphism, colours kept).

    Parameters
    ----------
    graphs : sequence of networkx.Graph
        Contact networks (:func:`contact_network`).
    motif : str or networkx.Graph
        A motif string (see :func:`parse_motif`) or its parsed graph.
    """
    pattern = parse_motif(motif) if isinstance(motif, str) else motif
    hits = []
    for index, graph in enumerate(graphs):
        target = _node_data(graph)
        matcher = isomorphism.GraphMatcher(
            target, pattern, node_match=lambda t, p: _MATCHES[p["match"]](t))
        if matcher.subgraph_is_monomorphic():
            hits.append(index)
    return hits


def statistics_table(graphs) -> dict[str, np.ndarray]:
    """Per-state network statistics (:func:`network_statistics`) as columns of arrays."""
    rows = [network_statistics(g) for g in graphs]
    names = ("disks", "pair_contacts", "wall_contacts", "contacts", "isostatic", "excess",
             "contacts_per_disk")
    return {k: np.array([r[k] for r in rows]) for k in names}
