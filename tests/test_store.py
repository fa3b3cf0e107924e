"""The store's schema (workflows/_schema.py): a new store is the table, the docs show the table,
stores of older formats are read and resumed in their format, and a commit's attribute write
comes once and last."""

from pathlib import Path

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.workflows import open_catalog, run_campaign

SCENE = Scene(n=3, width=2.65)


def test_the_store_table_of_the_docs_is_the_schema():
    from mspackings.workflows._schema import TABLE_BEGIN, TABLE_END, markdown_table
    text = (Path(__file__).resolve().parents[1] / "docs" / "store.md").read_text()
    assert text.count(TABLE_BEGIN) == 1 and text.count(TABLE_END) == 1
    assert text.split(TABLE_BEGIN + "\n")[1].split(TABLE_END)[0] == markdown_table()


def test_a_new_store_holds_the_schema_and_nothing_else(tmp_path):
    import zarr
    from mspackings.workflows._schema import ARRAYS, group_chunk
    from mspackings.workflows._store import CatalogStore
    n = 3
    CatalogStore.create(tmp_path / "s", n, {})
    group = zarr.open_group(str(tmp_path / "s"), mode="r", use_consolidated=False)
    stored = {f"{g}/{name}": arr for g, _ in group.groups() for name, arr in group[g].arrays()}
    assert sorted(stored) == sorted(a.path for a in ARRAYS)
    for a in ARRAYS:
        arr, row = stored[a.path], a.row_shape(n)
        assert arr.shape == (0,) + row and arr.chunks == (group_chunk(a.group),) + row, a.path
        if a.dtype == "str":
            assert arr.dtype.kind == "T" and arr.fill_value == "", a.path
        else:
            assert arr.dtype == np.dtype(a.dtype), a.path
            assert np.array_equal(arr.fill_value, a.fill, equal_nan=arr.dtype.kind == "f"), a.path


@pytest.mark.parametrize("version", [1, 2])
def test_a_store_of_an_older_format_is_read_and_resumed_in_its_format(tmp_path, client, version):
    import zarr
    from mspackings.workflows._schema import ARRAYS
    old = tmp_path / "old"
    run_campaign(SCENE, old, client=client, batch_size=16, min_trials=48, max_trials=48)
    group = zarr.open_group(str(old), mode="r+", use_consolidated=False)
    for a in ARRAYS:  # what the formats after ``version`` added
        if a.since > version and a.group != "explore":
            del group[a.group][a.name]
    del group["explore"]
    attrs = {k: v for k, v in group.attrs.items() if k != "explore"}
    group.attrs.clear()
    group.update_attributes({**attrs, "format": f"mspackings-catalog/{version}"})
    cat = open_catalog(old)
    assert not cat.states["explored"].any() and np.isnan(cat.states["gamma_star"]).all()
    run_campaign(None, old, client=client, batch_size=16, min_trials=64, max_trials=64)
    again = open_catalog(old)
    assert again.attrs["format"] == f"mspackings-catalog/{version}" and "explore" not in group
    assert "explored" not in group["states"] and again.attrs["trials_done"] == 64
    np.testing.assert_array_equal(again.trials["state"][:48], cat.trials["state"])


def test_a_commit_writes_the_root_attributes_once_and_last(tmp_path, monkeypatch):
    """The attribute write is the commit point: one write of the root zarr.json, after the
    arrays."""
    import zarr.storage._local as local
    from mspackings.workflows._batch import run_batch
    from mspackings.workflows._provenance import identity_settings, versions
    from mspackings.workflows._catalog import Catalog
    from mspackings.workflows._store import CatalogStore

    store = CatalogStore.create(tmp_path / "s", SCENE.n, {
        "scene": SCENE.to_dict(), "protocol": {"name": "deposition"}, "seed": 0,
        "identity": identity_settings(True), "versions": versions(), "saturation_factor": 10.0,
        "identity_disagreements": {"count": 0, "trials": []},
        "spread_violations": {"count": 0, "trials": []}})
    cat = Catalog(SCENE)
    cat.merge_batch(run_batch(SCENE.to_dict(), {"name": "deposition"}, 0, 0, 20))
    written = []
    original = local._put

    def spy(path, value, *a, **k):
        written.append(Path(path).relative_to(tmp_path / "s").as_posix())
        return original(path, value, *a, **k)

    monkeypatch.setattr(local, "_put", spy)
    store.commit(cat, {"last_new_trial": cat.last_new_trial}, 1.0)
    assert written.count("zarr.json") == 1 and written[-1] == "zarr.json"
    assert any(w.startswith("trials/state/") for w in written)
    assert open_catalog(tmp_path / "s").attrs["trials_done"] == 20
    # a commit with nothing new writes the commit's rows and the attributes, no column again
    written.clear()
    store.commit(cat, {"last_new_trial": cat.last_new_trial}, 2.0)
    assert {w.split("/")[0] for w in written} == {"commits", "zarr.json"}, written
