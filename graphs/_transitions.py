"""The transition graph: MS states joined by single-contact moves through the 1-skeleton."""

from __future__ import annotations

import networkx as nx
import numpy as np

__all__ = ["transition_graph"]


def transition_graph(edges, vertex_state, n_states: int | None = None) -> nx.Graph:
    """States as nodes, single-contact moves between them as edges.

    An edge of the hard-disk 1-skeleton drops one contact of a vertex and gains another at the
    next vertex. When both of its vertices were carried to soft MS states ``s != t``, it is a
    single-contact move between ``s`` and ``t``: the graph has an edge ``(s, t)`` whose
    ``moves`` attribute counts such skeleton edges and whose ``contacts`` attribute lists one
    ``(dropped, added)`` constraint pair of each. Skeleton edges between two vertices of one
    state add to that node's ``internal_moves``. Moves that pass through vertices carried to no
    state (unstable or ceiling vertices) are not edges here: this is the graph of direct
    single-contact moves only.

    Parameters
    ----------
    edges : array_like of int, shape (E, 4)
        ``(source vertex, dropped constraint, target vertex, added constraint)`` rows (a store's
        ``explore["edges"]``).
    vertex_state : array_like of int, shape (V,)
        The soft state each vertex was carried to, negative for none (``explore["vertex_state"]``).
    n_states : int or None
        Nodes ``0 .. n_states - 1`` are present even without moves; default the largest state
        seen plus one.

    Returns
    -------
    networkx.Graph

    Examples
    --------
    >>> g = transition_graph([[0, 3, 1, 5], [1, 2, 2, 7], [2, 1, 3, 4]], [0, 1, 1, -1])
    >>> sorted(g.edges(data="moves")), g.nodes[1]["internal_moves"]
    ([(0, 1, 1)], 1)
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 4)
    state = np.asarray(vertex_state, dtype=np.int64)
    if edges.size and (edges[:, [0, 2]].min() < 0 or edges[:, [0, 2]].max() >= state.size):
        raise ValueError(f"edges name vertices outside 0..{state.size - 1}")
    top = int(state.max()) + 1 if state.size else 0
    n_states = top if n_states is None else int(n_states)
    if n_states < top:
        raise ValueError(f"n_states must be at least {top} (the largest state + 1), got {n_states}")
    graph = nx.Graph()
    graph.add_nodes_from(range(n_states), internal_moves=0)
    for source, dropped, target, added in edges.tolist():
        s, t = int(state[source]), int(state[target])
        if s < 0 or t < 0:
            continue
        if s == t:
            graph.nodes[s]["internal_moves"] += 1
        elif graph.has_edge(s, t):
            graph[s][t]["moves"] += 1
            graph[s][t]["contacts"].append((dropped, added))
        else:
            graph.add_edge(s, t, moves=1, contacts=[(dropped, added)])
    return graph
