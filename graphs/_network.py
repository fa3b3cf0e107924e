"""Contact networks of packings (docs/model.md, "Identity of states": the contact-network view)."""

from __future__ import annotations

import networkx as nx
import numpy as np

from mspackings.enumerate import Scene
from mspackings.stability import analyze, contacts

__all__ = ["contact_network", "network_statistics"]


def contact_network(scene: Scene, positions, rattlers=None) -> nx.Graph:
    """The contact network of a packing, rattlers left out.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) a relaxed packing.
    rattlers : array_like of bool, optional
        (n,) disks to leave out; ``None`` asks :func:`mspackings.stability.analyze`.

    Returns
    -------
    networkx.Graph
        One node per non-rattler disk, labelled by its index, with attributes ``kind="disk"``,
        ``species`` (0 small, 1 large), ``diameter`` and ``position``; one node per touched
        wall, named as the boundary names it (``"left"``, ``"right"``, ``"bottom"``), with
        ``kind="wall"``; one edge per contact of docs/model.md (normal force above ``sqrt(fmax
        m_s g)``) with attributes ``overlap`` (in sigma_s) and ``force``. Graph attribute ``n``
        is the scene's number of disks.
    """
    pos = np.asarray(positions, dtype=np.float64)
    if rattlers is None:
        rattlers = analyze(scene, pos).rattlers
    rattlers = np.asarray(rattlers, dtype=bool)
    if rattlers.shape != (scene.n,):
        raise ValueError(f"rattlers must have shape ({scene.n},), got {rattlers.shape}")
    pairs, walls, pair_force, wall_force = contacts(scene, pos)
    d, species = scene.diameters, scene.species
    g = nx.Graph(n=scene.n)
    for i in np.flatnonzero(~rattlers):
        g.add_node(int(i), kind="disk", species=int(species[i]), diameter=float(d[i]),
                   position=(float(pos[i, 0]), float(pos[i, 1])))
    for (i, j), f in zip(pairs, pair_force):
        if rattlers[i] or rattlers[j]:
            continue
        overlap = 0.5 * (d[i] + d[j]) - float(np.hypot(*scene.cell.displacement(pos[i], pos[j])))
        g.add_edge(int(i), int(j), overlap=overlap, force=float(f))
    for (i, w), f in zip(walls, wall_force):
        if rattlers[i]:
            continue
        name = scene.cell.walls[w]
        h = scene.cell.wall_gaps(pos[i])[w]
        g.add_node(name, kind="wall")
        g.add_edge(int(i), name, overlap=0.5 * d[i] - float(h), force=float(f))
    return g


def network_statistics(graph: nx.Graph) -> dict:
    """Counts of a contact network against the isostatic count.

    Returns
    -------
    dict
        ``disks`` (N'), ``pair_contacts``, ``wall_contacts``, ``contacts`` (their sum),
        ``isostatic`` (2 N'), ``excess`` (contacts - 2 N') and ``contacts_per_disk`` (each pair
        contact counted for both disks, each wall contact once, over N').

    Examples
    --------
    >>> import networkx as nx
    >>> g = nx.Graph()
    >>> g.add_nodes_from([0, 1], kind="disk", species=0)
    >>> g.add_node("bottom", kind="wall")
    >>> g.add_edges_from([(0, 1), (0, "bottom"), (1, "bottom")])
    >>> network_statistics(g)["excess"]
    -1
    """
    disks = [v for v, k in graph.nodes(data="kind") if k == "disk"]
    walls = sum(1 for u, v in graph.edges if "wall" in (graph.nodes[u]["kind"], graph.nodes[v]["kind"]))
    pairs = graph.number_of_edges() - walls
    n = len(disks)
    return {
        "disks": n, "pair_contacts": pairs, "wall_contacts": walls, "contacts": pairs + walls,
        "isostatic": 2 * n, "excess": pairs + walls - 2 * n,
        "contacts_per_disk": (2 * pairs + walls) / n if n else float("nan"),
    }
