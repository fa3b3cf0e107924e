"""The transition graph: MS states joined by single-contact moves through the 1-skeleton and
by the soft energy's index-1 saddles."""

from __future__ import annotations

import networkx as nx
import numpy as np

__all__ = ["transition_graph"]


def transition_graph(edges, vertex_state, n_states: int | None = None, *, saddles=None,
                     saddle_energy=None, state_energy=None) -> nx.Graph:
    """States as nodes, single-contact moves and soft saddles between them as edges.

    An edge of the hard-disk 1-skeleton drops one contact of a vertex and gains another at the
    next vertex. When both of its vertices were carried to soft MS states ``s != t``, it is a
    single-contact move between ``s`` and ``t``: the graph has an edge ``(s, t)`` whose
    ``moves`` attribute counts such skeleton edges and whose ``contacts`` attribute lists one
    ``(dropped, added)`` constraint pair of each. Skeleton edges between two vertices of one
    state add to that node's ``internal_moves``. Moves that pass through vertices carried to no
    state (unstable or ceiling vertices) are not edges here: its moves are direct single-contact
    moves only.

    Saddles (the soft energy's index-1 saddles at the scene's gamma, each with the two states
    its sides descend to) join their two states too: an edge's ``saddles`` counts them and
    ``saddle_energy`` is the lowest one's energy (NaN on an edge of moves only; an edge of
    saddles only has ``moves`` 0). With ``state_energy``, each node has its ``energy`` and each
    edge ``barrier``, ``{s: saddle_energy - energy[s], t: ...}``, the height to climb from each
    end (from the packing whose energy is given: a state's rattler may rest higher in one
    packing than in another, which lowers that barrier by the difference). A saddle with both
    sides in one state adds to that node's ``internal_saddles``; one with a side in no state
    (negative) is left out.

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
    saddles : array_like of int, shape (P, 2), optional
        The two states each saddle joins (a store's ``explore["saddle_states"][:, 1:]``).
    saddle_energy : array_like of float, shape (P,), optional
        The energy at each saddle (``explore["saddle_energy"]``); required with ``saddles``.
    state_energy : array_like of float, shape (n_states,), optional
        The energy of each state's packing, for the barriers.

    Returns
    -------
    networkx.Graph

    Examples
    --------
    >>> g = transition_graph([[0, 3, 1, 5], [1, 2, 2, 7], [2, 1, 3, 4]], [0, 1, 1, -1])
    >>> sorted(g.edges(data="moves")), g.nodes[1]["internal_moves"]
    ([(0, 1, 1)], 1)
    >>> g = transition_graph([], [], 3, saddles=[[0, 2], [2, 0]], saddle_energy=[5.0, 4.5],
    ...                      state_energy=[4.0, 3.0, 4.25])
    >>> g[0][2]["saddles"], g[0][2]["saddle_energy"], g[0][2]["barrier"]
    (2, 4.5, {0: 0.5, 2: 0.25})
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 4)
    state = np.asarray(vertex_state, dtype=np.int64)
    if edges.size and (edges[:, [0, 2]].min() < 0 or edges[:, [0, 2]].max() >= state.size):
        raise ValueError(f"edges name vertices outside 0..{state.size - 1}")
    pairs = np.asarray([] if saddles is None else saddles, dtype=np.int64).reshape(-1, 2)
    heights = np.asarray([] if saddle_energy is None else saddle_energy,
                         dtype=np.float64).reshape(-1)
    if heights.size != len(pairs):
        raise ValueError(f"saddle_energy must have one value a saddle ({len(pairs)}), "
                         f"got {heights.size}")
    top = max(int(state.max()) + 1 if state.size else 0,
              int(pairs.max()) + 1 if pairs.size else 0)
    n_states = top if n_states is None else int(n_states)
    if n_states < top:
        raise ValueError(f"n_states must be at least {top} (the largest state + 1), got {n_states}")
    energy = None
    if state_energy is not None:
        energy = np.asarray(state_energy, dtype=np.float64).reshape(-1)
        if energy.size != n_states:
            raise ValueError(f"state_energy must have one value a state ({n_states}), "
                             f"got {energy.size}")
    graph = nx.Graph()
    graph.add_nodes_from(range(n_states), internal_moves=0, internal_saddles=0)
    if energy is not None:
        energy = energy.tolist()
        for s, u in enumerate(energy):
            graph.nodes[s]["energy"] = u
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
            graph.add_edge(s, t, moves=1, contacts=[(dropped, added)], saddles=0,
                           saddle_energy=np.nan)
    for (s, t), u in zip(pairs.tolist(), heights.tolist()):
        if s < 0 or t < 0:
            continue
        if s == t:
            graph.nodes[s]["internal_saddles"] += 1
            continue
        if not graph.has_edge(s, t):
            graph.add_edge(s, t, moves=0, contacts=[], saddles=0, saddle_energy=np.nan)
        data = graph[s][t]
        data["saddles"] += 1
        if not data["saddle_energy"] <= u:  # NaN (none yet) or higher
            data["saddle_energy"] = u
    if energy is not None:
        for s, t, data in graph.edges(data=True):
            data["barrier"] = {s: data["saddle_energy"] - energy[s],
                               t: data["saddle_energy"] - energy[t]}
    return graph
