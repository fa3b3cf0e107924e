"""Contact networks, exact canonical keys, distances between packings, queries over states.

The NetworkX layer: :func:`contact_network` turns a packing into a coloured graph (rattlers left
out), :func:`canonical_key` gives it an exact key (nauty's certificate), :func:`distance` is
the model's (docs/model.md) Delta R, and the queries group states by network, find motifs and count contacts;
:func:`transition_graph` joins states by the single-contact moves of the hard-disk walk.
It works on in-memory arrays and never reads a store.
"""

from ._canonical import canonical_key, colour_classes, contacts_key, key_algorithm
from ._distance import SAME_MICROSTATE, distance, distance_from, nearest, paired_distances
from ._network import contact_network, network_statistics
from ._transitions import transition_graph
from ._queries import NetworkGroup, find_motif, group_by_network, parse_motif, statistics_table

__all__ = [
    "contact_network", "network_statistics",
    "canonical_key", "contacts_key", "colour_classes", "key_algorithm",
    "distance", "distance_from", "paired_distances", "nearest", "SAME_MICROSTATE",
    "transition_graph",
    "NetworkGroup", "group_by_network", "parse_motif", "find_motif", "statistics_table",
]
