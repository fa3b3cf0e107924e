"""Exact canonical keys of coloured contact networks, from nauty's certificate (pynauty)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pynauty

__all__ = ["canonical_key", "contacts_key", "key_algorithm", "colour_classes"]


def key_algorithm() -> str:
    """The algorithm part of a key: nauty's certificate, named with the pynauty version."""
    return f"nauty-{pynauty.__version__}"


def _colour(graph: nx.Graph, node, mirror: bool) -> int:
    data = graph.nodes[node]
    if data.get("kind", "disk") == "disk":
        species = int(data.get("species", 0))
        if species not in (0, 1):
            raise ValueError(f"node {node!r}: species must be 0 or 1, got {species!r}")
        return species
    if node == "bottom":
        return 4
    if node in ("left", "right"):
        return 2 if mirror else (2 if node == "left" else 3)
    raise ValueError(f"wall node {node!r}: must be 'left', 'right' or 'bottom'")


def colour_classes(graph: nx.Graph, mirror: bool = True) -> list[list]:
    """Nodes by colour: [small disks, large disks, left (or side) walls, right walls, bottom].

    With ``mirror=True`` left and right walls share the third class and the fourth is empty.
    Disks within a class are in sorted order of their labels.
    """
    classes: list[list] = [[], [], [], [], []]
    for node in graph.nodes:
        classes[_colour(graph, node, mirror)].append(node)
    return [sorted(c, key=lambda v: (isinstance(v, str), str(v) if isinstance(v, str) else v))
            for c in classes]


def canonical_key(graph: nx.Graph, mirror: bool = True) -> str:
    """Exact canonical key of a contact network, equal exactly for isomorphic networks.

    Isomorphism keeps colours: disk species, and the walls (left and right share one colour with
    ``mirror=True``, so a packing and its mirror image get one key). The key is
    ``<algorithm>:<colour-class sizes>:<certificate>``: nauty's canonical adjacency matrix (in
    hexadecimal) of the graph whose vertices are ordered by colour class, with the sizes of the
    five classes (small, large, left or side, right, bottom). Equal certificates with equal class
    sizes mean isomorphic graphs; it is not a hash that may collide.

    Parameters
    ----------
    graph : networkx.Graph
        A network from :func:`contact_network` (node attribute ``kind`` "disk" with ``species``,
        or a wall node named "left", "right" or "bottom").
    mirror : bool
        Identify a packing with its mirror image.

    Returns
    -------
    str
        ASCII key, stable across processes and machines for one pynauty version.

    Examples
    --------
    A small disk on the floor between two large disks that touch the walls:

    >>> import networkx as nx
    >>> g = nx.Graph()
    >>> g.add_node(0, kind="disk", species=0)
    >>> g.add_nodes_from([1, 2], kind="disk", species=1)
    >>> g.add_nodes_from(["left", "right", "bottom"], kind="wall")
    >>> g.add_edges_from([(0, 1), (0, 2), (0, "bottom"), (1, "left"), (2, "right"),
    ...                   (1, "bottom"), (2, "bottom")])
    >>> canonical_key(g)  # doctest: +NORMALIZE_WHITESPACE
    'nauty-2.8.8.1:1,2,2,0,1:00000000000000640000000000000094000000000000008c00000000000000400000000000000020000000000000\
00e0'

    Without the bond of disk 2 to the floor the network is no longer symmetric: its mirror image
    has the same key only when left and right walls share a colour.

    >>> g.remove_edge(2, "bottom")
    >>> mirrored = nx.relabel_nodes(g, {"left": "right", "right": "left"})
    >>> canonical_key(mirrored) == canonical_key(g)
    True
    >>> canonical_key(mirrored, mirror=False) == canonical_key(g, mirror=False)
    False
    """
    classes = colour_classes(graph, mirror)
    order = [v for c in classes for v in c]
    index = {v: k for k, v in enumerate(order)}
    edges = [(index[u], index[v]) for u, v in graph.edges if u != v]
    return _key([len(c) for c in classes], edges)


def _key(sizes: list[int], edges) -> str:
    """Key of a graph whose vertices 0.. are numbered class by class, in the order of ``sizes``."""
    text = ",".join(str(k) for k in sizes)
    total = sum(sizes)
    if not total:
        return f"{key_algorithm()}:{text}:"
    adjacency: dict[int, list[int]] = {v: [] for v in range(total)}
    for u, v in edges:
        adjacency[u].append(v)
    coloring, start = [], 0
    for k in sizes:
        if k:
            coloring.append(set(range(start, start + k)))
        start += k
    graph = _Network(total, adjacency, coloring)
    return f"{key_algorithm()}:{text}:{pynauty.certificate(graph).hex()}"


class _Network(pynauty.Graph):
    """A pynauty graph of lists already known to be valid: ``_key`` builds them, so the copying
    and checking of ``pynauty.Graph`` (about half of a key's time) are left out.

    nauty reads four attributes of the graph (``number_of_vertices``, ``directed``,
    ``adjacency_dict``, ``vertex_coloring``); they are set as pynauty's own setters would leave
    them (a colouring of one class is no colouring). ``tests/test_graphs.py`` holds the
    certificates to those of ``pynauty.Graph``.
    """

    adjacency_dict = None
    vertex_coloring = None

    def __init__(self, number_of_vertices: int, adjacency: dict, coloring: list):
        self.number_of_vertices = number_of_vertices
        self.directed = False
        self.adjacency_dict = adjacency
        self.vertex_coloring = coloring if len(coloring) > 1 else []


def contacts_key(species, rattlers, pairs, walls, mirror: bool = True,
                 wall_names: tuple = ("left", "right", "bottom")) -> str:
    """:func:`canonical_key` of a contact network given as contact lists, without NetworkX.

    The fast path for campaigns; equal to ``canonical_key(contact_network(...))``.

    Parameters
    ----------
    species : array_like of int
        (n,) 0 small, 1 large.
    rattlers : array_like of bool
        (n,) disks left out.
    pairs : array_like of int
        (P, 2) contacts between disks.
    walls : array_like of int
        (W, 2) rows (disk, wall), the wall an index into ``wall_names``.
    mirror : bool
        Left and right walls share one colour.
    wall_names : tuple of str
        The boundary's wall names (``Scene.cell.walls``), among "left", "right" and "bottom":
        the walled cell's by default.
    """
    # plain lists: for a dozen disks they beat NumPy's per-call overhead
    species = [int(x) for x in species]
    keep = [not bool(r) for r in rattlers]
    small = [i for i, x in enumerate(species) if keep[i] and x == 0]
    large = [i for i, x in enumerate(species) if keep[i] and x == 1]
    vertex = {i: k for k, i in enumerate(small + large)}
    rows = np.asarray(walls, dtype=np.int64).reshape(-1, 2).tolist()
    walls = [(i, wall_names[w]) for i, w in rows if keep[i]]
    touched = {w for _, w in walls}
    side = [w for w in (("left", "right") if mirror else ("left",)) if w in touched]
    right = ["right"] if not mirror and "right" in touched else []
    bottom = ["bottom"] if "bottom" in touched else []
    base = len(vertex)
    wall_vertex = {w: base + k for k, w in enumerate(side + right + bottom)}
    edges = [(vertex[i], vertex[j]) for i, j in np.asarray(pairs, dtype=np.int64).reshape(-1, 2).tolist()
             if keep[i] and keep[j]]
    edges += [(vertex[i], wall_vertex[w]) for i, w in walls]
    return _key([len(small), len(large), len(side), len(right), len(bottom)], edges)
