"""Contact networks, canonical keys, distances, queries."""

import itertools
import math
import pickle

import naive
import networkx as nx
import numpy as np
import pytest

from mspackings.enumerate import Scene, relax, run_trials
from mspackings.graphs import (canonical_key, contact_network, distance, distance_from,
                               find_motif, group_by_network, nearest, network_statistics,
                               paired_distances, parse_motif, statistics_table)
from mspackings.stability import analyze

from tolerances import ROUNDING, ROUNDING_FLOOR, STATE_SPREAD


def _coloured(rng, n_disks):
    """A random coloured network: disks of two species, some walls, random edges."""
    g = nx.Graph()
    for i in range(n_disks):
        g.add_node(i, kind="disk", species=int(rng.integers(2)))
    walls = [w for w in ("left", "right", "bottom") if rng.random() < 0.7]
    for w in walls:
        g.add_node(w, kind="wall")
    nodes = list(g.nodes)
    p = rng.uniform(0.15, 0.5)
    for u, v in itertools.combinations(nodes, 2):
        if isinstance(u, str) and isinstance(v, str):
            continue
        if rng.random() < p:
            g.add_edge(u, v)
    return g


def _relabel_within_species(rng, g):
    mapping = {}
    for s in (0, 1):
        nodes = [v for v, d in g.nodes(data=True) if d["kind"] == "disk" and d["species"] == s]
        for a, b in zip(nodes, rng.permutation(nodes)):
            mapping[a] = int(b)
    # shuffle insertion order too, so nothing depends on it
    h = nx.Graph()
    order = list(g.nodes)
    rng.shuffle(order)
    for v in order:
        h.add_node(mapping.get(v, v), **g.nodes[v])
    edges = list(g.edges)
    rng.shuffle(edges)
    h.add_edges_from((mapping.get(u, u), mapping.get(v, v)) for u, v in edges)
    return h


def test_keys_are_exact_against_brute_force_isomorphism(rng):
    graphs = []
    for trial in range(2000):
        g = _coloured(rng, int(rng.integers(3, 13)))
        key = canonical_key(g)
        assert key.isascii() and key.count(":") == 2
        for _ in range(3):
            assert canonical_key(_relabel_within_species(rng, g)) == key
        # one colour class resized: a disk changes species
        disks = [v for v, d in g.nodes(data=True) if d["kind"] == "disk"]
        h = g.copy()
        v = disks[int(rng.integers(len(disks)))]
        h.nodes[v]["species"] = 1 - h.nodes[v]["species"]
        assert canonical_key(h) != key
        if trial < 300:
            graphs.append((g, key))
    # equal keys exactly when isomorphic, over many pairs of small graphs
    small = [(g, k) for g, k in graphs if g.number_of_nodes() <= 7]
    for (a, ka), (b, kb) in itertools.combinations(small[:120], 2):
        assert (ka == kb) == naive.isomorphic(a, b)


def test_unchecked_graph_gives_pynautys_certificates(rng):
    # _key hands nauty its lists without pynauty.Graph's copying and checks: the certificate
    # must be the one the checked graph gives, colourings of one class included
    import pynauty
    from mspackings.graphs._canonical import _Network
    for _ in range(500):
        n = int(rng.integers(1, 14))
        adjacency = {v: [] for v in range(n)}
        for u, v in itertools.combinations(range(n), 2):
            if rng.random() < 0.3:
                adjacency[u].append(v)
        cuts = sorted({0, n, *rng.integers(0, n + 1, size=int(rng.integers(0, 4))).tolist()})
        coloring = [set(range(a, b)) for a, b in zip(cuts, cuts[1:]) if b > a]
        checked = pynauty.Graph(n, directed=False, adjacency_dict=adjacency,
                                vertex_coloring=coloring)
        assert pynauty.certificate(_Network(n, adjacency, coloring)) == \
            pynauty.certificate(checked)


def test_weisfeiler_lehman_collisions_get_different_keys():
    two_triangles = nx.disjoint_union(nx.cycle_graph(3), nx.cycle_graph(3))
    hexagon = nx.cycle_graph(6)
    for g in (two_triangles, hexagon):
        nx.set_node_attributes(g, "disk", "kind")
        nx.set_node_attributes(g, 0, "species")
    assert (nx.weisfeiler_lehman_graph_hash(two_triangles, node_attr="kind")
            == nx.weisfeiler_lehman_graph_hash(hexagon, node_attr="kind"))  # the known collision
    assert canonical_key(two_triangles) != canonical_key(hexagon)
    # the 3-regular pair of 8 nodes: cube against the Moebius-Kantor-like prism twist
    cube = nx.hypercube_graph(3)
    cube = nx.convert_node_labels_to_integers(cube)
    twisted = nx.circulant_graph(8, [1, 4])
    for g in (cube, twisted):
        nx.set_node_attributes(g, "disk", "kind")
        nx.set_node_attributes(g, 1, "species")
    assert nx.weisfeiler_lehman_graph_hash(cube, node_attr="kind") == nx.weisfeiler_lehman_graph_hash(twisted, node_attr="kind")
    assert not nx.is_isomorphic(cube, twisted)
    assert canonical_key(cube) != canonical_key(twisted)


def test_colour_class_sizes_are_part_of_the_key():
    g = nx.path_graph(3)
    nx.set_node_attributes(g, "disk", "kind")
    nx.set_node_attributes(g, 0, "species")
    h = g.copy()
    h.nodes[0]["species"] = 1
    assert canonical_key(g).split(":")[1] == "3,0,0,0,0"
    assert canonical_key(h).split(":")[1] == "2,1,0,0,0"


def _packings(scene, seed, count):
    trials = run_trials(scene, seed, range(count))
    out = []
    for p in trials.positions:
        a = analyze(scene, p)
        if a.stable:
            out.append((p, a))
    return out


def test_relabelling_equal_disks_and_the_mirror_image(ms_packing_n7):
    scene, pos = ms_packing_n7
    key = canonical_key(contact_network(scene, pos))
    perm = [1, 3, 0, 2, 5, 6, 4]
    assert canonical_key(contact_network(scene, pos[perm])) == key
    mirrored = pos.copy()
    mirrored[:, 0] = scene.width - mirrored[:, 0]
    g, gm = contact_network(scene, pos), contact_network(scene, mirrored)
    assert canonical_key(gm) == key
    asymmetric = canonical_key(g, mirror=False) != canonical_key(gm, mirror=False)
    assert asymmetric == (not naive.isomorphic(g, gm, mirror=False))


def test_an_asymmetric_packing_differs_from_its_mirror_without_the_convention():
    scene = Scene(n=7, width=4.25314)
    found = False
    for p, a in _packings(scene, 3, 30):
        m = p.copy()
        m[:, 0] = scene.width - m[:, 0]
        g, gm = contact_network(scene, p, a.rattlers), contact_network(scene, m, a.rattlers)
        assert canonical_key(g) == canonical_key(gm)
        if canonical_key(g, mirror=False) != canonical_key(gm, mirror=False):
            found = True
    assert found


def test_network_nodes_and_edges():
    scene = Scene(n=3, width=1.99, ratio=1.0)
    pos = relax(scene, [[0.5, 0.5], [1.49, 0.5], [0.995, 1.4]]).positions
    g = contact_network(scene, pos)
    assert set(g.nodes) == {0, 1, 2, "left", "right", "bottom"}
    assert g.nodes[2]["kind"] == "disk" and g.nodes[2]["species"] == 0
    assert g.nodes[0]["position"] == pytest.approx(tuple(pos[0]))
    assert set(g.adj[2]) == {0, 1}
    e = g.edges[0, "bottom"]
    assert e["overlap"] > 0 and e["force"] > 0
    stats = network_statistics(g)
    assert stats["disks"] == 3 and stats["isostatic"] == 6
    assert stats["wall_contacts"] == 4 and stats["pair_contacts"] in (2, 3)


def test_rattlers_do_not_change_the_key():
    """A floor rattler slid along the floor: same rattlers, same network key, Delta R 0."""
    scene = Scene(n=7, width=4.25314)
    for base in run_trials(scene, 1, range(600)).positions:  # about 1 in 60 holds a rattler
        a = analyze(scene, base)
        if a.stable and a.rattlers.sum() == 1 and \
                base[a.rattlers][0, 1] < 0.5 * scene.diameters[a.rattlers][0]:
            break  # one rattler, resting on the floor
    else:
        raise AssertionError("no packing with one floor rattler in 600 trials")
    (r,) = np.flatnonzero(a.rattlers)
    gaps = np.linalg.norm(base - base[r], axis=1) - 0.5 * (scene.diameters + scene.diameters[r])
    gaps[r] = np.inf
    moved = base.copy()
    moved[r, 0] += 0.5 * min(gaps.min(), 0.05) * (1 if base[r, 0] < scene.width / 2 else -1)
    b = analyze(scene, moved)
    assert b.rattlers.tolist() == a.rattlers.tolist() and b.stable
    assert canonical_key(contact_network(scene, moved)) == canonical_key(contact_network(scene, base))
    assert distance(scene, base, moved) == pytest.approx(0.0, abs=ROUNDING)
    np.testing.assert_allclose(b.eigenvalues, a.eigenvalues, atol=ROUNDING)


def test_distance_against_brute_force_permutations(rng):
    for n in (2, 3, 5, 7):
        scene = Scene(n=n, width=4.25314)
        none = np.zeros(n, bool)
        for _ in range(15):
            a = rng.uniform(0.5, 3.5, (n, 2))
            b = rng.uniform(0.5, 3.5, (n, 2))
            for mirror in (True, False):
                got = distance(scene, a, b, rattlers_a=none, rattlers_b=none, mirror=mirror)
                ref = naive.brute_distance(a, b, scene.species, scene.width, mirror=mirror)
                assert got == pytest.approx(ref, rel=ROUNDING, abs=ROUNDING_FLOOR)
                assert distance_from(scene, a, rattlers_a=none, mirror=mirror)(b, none) == got
    # many pairs at once: the same numbers, rattlers that differ included
    scene = Scene(n=7, width=4.25314)
    a = rng.uniform(0.5, 3.5, (200, 7, 2))
    b = a + rng.normal(0.0, 0.3, (200, 7, 2))  # near ones (a permutation) and far ones
    ra = rng.random((200, 7)) < 0.1
    rb = ra.copy()
    rb[::9] = rng.random((23, 7)) < 0.2
    for mirror in (True, False):
        got = paired_distances(scene, a, b, ra, rb, mirror=mirror)
        ref = [distance(scene, a[r], b[r], rattlers_a=ra[r], rattlers_b=rb[r], mirror=mirror)
               for r in range(200)]
        np.testing.assert_array_equal(got, ref)
        assert np.isinf(got).any() and np.isfinite(got).sum() > 150


def test_distance_is_infinite_when_rattlers_differ_and_symmetric(rng):
    scene = Scene(n=4, width=3.0)
    a = rng.uniform(0.5, 2.5, (4, 2))
    b = rng.uniform(0.5, 2.5, (4, 2))
    ra = np.array([False, True, False, False])  # disks 0, 1 small; 2, 3 large
    rb = np.array([True, False, False, False])  # the other small disk rattles: same up to swap
    assert math.isfinite(distance(scene, a, b, rattlers_a=ra, rattlers_b=rb))
    rc = np.array([False, False, True, False])  # a large disk rattles instead
    assert distance(scene, a, b, rattlers_a=ra, rattlers_b=rc) == math.inf
    from_a = distance_from(scene, a, rattlers_a=ra)
    assert from_a(b, rc) == math.inf and from_a(b, rb) == distance(scene, a, b, rattlers_a=ra,
                                                                   rattlers_b=rb)
    d1 = distance(scene, a, b, rattlers_a=ra, rattlers_b=rb)
    d2 = distance(scene, b, a, rattlers_a=rb, rattlers_b=ra)
    assert d1 == pytest.approx(d2)


def test_nearest_and_next_nearest(rng):
    scene = Scene(n=3, width=3.0)
    none = np.zeros(3, bool)
    base = rng.uniform(0.5, 2.5, (3, 2))
    others = np.stack([base + 0.3, base + 0.01, base + 0.1, base + 1.0])
    idx, d = nearest(scene, base, others, k=2, rattlers=none, rattlers_of=np.zeros((4, 3), bool),
                     mirror=False)
    assert idx.tolist() == [1, 2]
    assert d[0] == pytest.approx(math.sqrt(6) * 0.01)
    with pytest.raises(ValueError, match="k must be an integer >= 1"):
        nearest(scene, base, others, k=0, rattlers=none)


def test_queries_group_motif_and_statistics():
    scene = Scene(n=5, width=2.65)
    packings = _packings(scene, 2, 60)
    graphs = [contact_network(scene, p, a.rattlers) for p, a in packings]
    keys = [canonical_key(g) for g in graphs]
    positions = np.array([p for p, _ in packings])
    rattlers = np.array([a.rattlers for _, a in packings])
    groups = group_by_network(scene, keys, positions, rattlers)
    assert sum(len(g.states) for g in groups) == len(packings)
    assert all(keys[s] == g.key for g in groups for s in g.states)
    assert any(len(g.states) > 1 for g in groups)
    for g in groups:  # packings sharing a network from this protocol: the same microstate
        if len(g.states) > 1:
            assert g.max_distance < STATE_SPREAD
    hits = find_motif(graphs, "S1-left, S1-right")
    assert hits == [k for k, g in enumerate(graphs) if naive.small_disk_between_walls(g)]
    assert find_motif(graphs, "D1-bottom") == list(range(len(graphs)))
    table = statistics_table(graphs)
    assert (table["isostatic"] == 2 * table["disks"]).all()
    assert (table["contacts"] == table["pair_contacts"] + table["wall_contacts"]).all()


@pytest.mark.parametrize("text, word", [("", "non-empty"), ("S1", "two tokens"),
                                        ("X1-left", "token 'X1'"), ("S1-S1", "itself")])
def test_bad_motifs(text, word):
    with pytest.raises(ValueError, match=word):
        parse_motif(text)


def test_everything_a_worker_sends_back_pickles():
    from mspackings.workflows._batch import run_batch
    scene = Scene(n=3, width=2.65)
    batch = run_batch(scene.to_dict(), {"name": "deposition"}, 0, 0, 3)
    again = pickle.loads(pickle.dumps(batch))
    assert again.keys == batch.keys and np.array_equal(again.positions, batch.positions)
    g = contact_network(scene, batch.positions[0])
    assert canonical_key(pickle.loads(pickle.dumps(g))) == canonical_key(g)
    a = analyze(scene, batch.positions[0])
    assert pickle.loads(pickle.dumps(a)).reason == a.reason


def test_contacts_key_equals_the_networkx_path():
    from mspackings.graphs import contacts_key
    for scene, seed in ((Scene(n=7, width=4.25314), 1), (Scene(n=5, width=2.65), 3)):
        for p, a in _packings(scene, seed, 40):
            for mirror in (True, False):
                fast = contacts_key(scene.species, a.rattlers, a.pair_contacts, a.wall_contacts, mirror)
                assert fast == canonical_key(contact_network(scene, p, a.rattlers), mirror=mirror)
