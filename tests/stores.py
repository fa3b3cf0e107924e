"""Comparing stores array by array: what the tests mean by "the same catalog".

Two stores are the same when the attributes named and every array of the groups named are
equal, NaN equal to NaN in floating-point arrays (a row not written is NaN in both). Timing
(wall seconds, stage seconds) is left out of attribute dicts: two runs of one job never share
it.
"""

import numpy as np

from mspackings.graphs import SAME_MICROSTATE, distance
from mspackings.stability import same_spectrum
from mspackings.workflows import open_catalog

#: The sampling side of a campaign: its counters, settings and rule records.
CAMPAIGN_ATTRS = ("trials_done", "n_states", "last_new_trial", "saturated",
                  "identity_disagreements", "spread_violations", "scene", "protocol", "seed",
                  "format")
#: Keys of attribute dicts that are timing, never compared.
TIMING = ("wall_seconds", "stage_seconds")


def snapshot(path, groups=("states", "trials"), attrs=()):
    """A store's attributes ``attrs`` and every array of ``groups``, read now.

    Returns
    -------
    attributes : dict
        Name to value; a dict-valued attribute without its timing keys.
    arrays : dict
        ``"group/name"`` to the array (rows below the committed counts).
    """
    cat = open_catalog(path)
    attributes = {}
    for name in attrs:
        value = cat.attrs[name]
        if isinstance(value, dict):
            value = {k: v for k, v in value.items() if k not in TIMING}
        attributes[name] = value
    arrays = {f"{group}/{name}": np.asarray(values)
              for group in groups for name, values in getattr(cat, group).items()}
    return attributes, arrays


def assert_same_arrays(a: dict, b: dict, names=None):
    """Equal arrays under the same names (all of ``a``'s, or ``names``)."""
    if names is None:
        assert a.keys() == b.keys()
        names = a
    for name in names:
        x, y = a[name], b[name]
        assert np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"), name


def assert_same_snapshot(a, b, names=None):
    """Two :func:`snapshot` results agree: attributes, then arrays (``names`` only, if given)."""
    assert a[0] == b[0]
    assert_same_arrays(a[1], b[1], names)


def assert_same_store(path_a, path_b, groups=("states", "trials"), attrs=(), names=None):
    """The stores at two paths hold the same attributes ``attrs`` and arrays of ``groups``."""
    assert_same_snapshot(snapshot(path_a, groups, attrs), snapshot(path_b, groups, attrs),
                         names)


def assert_same_catalog(path_a, path_b):
    """Two campaign stores hold the same catalog: states, trial log and campaign attributes."""
    assert_same_store(path_a, path_b, attrs=CAMPAIGN_ATTRS)


def find_state(scene, cat, positions, rattlers, eigenvalues):
    """States of a stored catalog that are this packing by the catalog's rule."""
    st = cat.states
    lam = eigenvalues[~np.isnan(eigenvalues)]
    hits = []
    for s in range(cat.attrs["n_states"]):
        other = st["eigenvalues"][s]
        if same_spectrum(lam, other[~np.isnan(other)]) and distance(
                scene, st["positions"][s], positions, rattlers_a=st["rattlers"][s],
                rattlers_b=rattlers, mirror=True) < SAME_MICROSTATE:
            hits.append(s)
    return hits
