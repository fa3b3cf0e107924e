"""Reports and catalog comparison: the figures and numbers of a real campaign, compare against
edited copies of a store, the scaling fit over stores."""

import json
import math
import shutil

import numpy as np
import pytest
import zarr

from mspackings.enumerate import Scene
from mspackings.workflows import open_catalog, run_campaign
from mspackings.workflows import report as rep
from mspackings.workflows._batch import run_batch
from mspackings.workflows._catalog import Catalog
from mspackings.workflows._provenance import identity_settings, versions
from mspackings.workflows._store import CatalogStore

from clitools import cli
from tolerances import NOISY_COPY


def build_store(path, scene, seed, trials):
    """A catalog made in this process through the campaign's own merge and store code."""
    cat = Catalog(scene)
    for start in range(0, trials, 50):
        cat.merge_batch(run_batch(scene.to_dict(), {"name": "deposition"}, seed, start,
                                  min(trials, start + 50)))
    store = CatalogStore.create(path, scene.n, {
        "scene": scene.to_dict(), "protocol": {"name": "deposition", "max_steps": 2_000_000,
                                               "time_step": None, "newton": True},
        "seed": seed, "identity": identity_settings(True), "versions": versions(),
        "saturation_factor": 10.0, "identity_disagreements": {"count": 0, "trials": []},
        "spread_violations": {"count": 0, "trials": []}})
    store.commit(cat, {"last_new_trial": cat.last_new_trial, "saturated": cat.saturated(10.0)}, 1.0)
    return path


@pytest.fixture(scope="module")
def n4_store(tmp_path_factory):
    return build_store(tmp_path_factory.mktemp("n4") / "s", Scene(n=4, width=2.65), 3, 600)


def _edit_copy(src, dst, edit):
    shutil.copytree(src, dst)
    g = zarr.open_group(str(dst), mode="r+", use_consolidated=False)
    edit(g)
    return dst


# --- compare ---------------------------------------------------------------------------------
def test_compare_with_itself_its_mirror_and_a_perturbed_copy(n4_store, tmp_path):
    s = open_catalog(n4_store).attrs["n_states"]
    assert s >= 5
    same = rep.compare(n4_store, n4_store)
    assert same["k_star"] == s and same["rms"] == 0.0 and same["unmatched"] == []
    assert max(same["delta_r_nearest"]) == 0.0

    def mirror(g):
        p = g["states/positions"][:]
        p[..., 0] = 2.65 - p[..., 0]
        g["states/positions"][:] = p

    def perturb(g):
        p = g["states/positions"][:]
        g["states/positions"][:] = p + 1e-5 * np.random.default_rng(0).standard_normal(p.shape)

    for edit in (mirror, perturb):
        other = _edit_copy(n4_store, tmp_path / edit.__name__, edit)
        res = rep.compare(other, n4_store)
        assert res["k_star"] == s and res["rms"] == 0.0
        assert max(res["delta_r_nearest"]) < NOISY_COPY


def test_compare_with_a_copy_missing_states(n4_store, tmp_path):
    cat = open_catalog(n4_store)
    s = cat.attrs["n_states"]
    drop = [1, 3]
    keep = [k for k in range(s) if k not in drop]

    def remove(g):
        for name in ("positions", "rattlers", "eigenvalues", "count", "first_trial", "graph_key", "spread"):
            arr = g[f"states/{name}"]
            values = arr[:][keep]
            arr.resize((len(keep),) + arr.shape[1:])
            arr[:] = values
        state = g["trials/state"][:]
        mapping = {old: new for new, old in enumerate(keep)}
        g["trials/state"][:] = np.array([mapping.get(int(x), -1) if x >= 0 else x for x in state], dtype=np.int32)
        g.attrs.update({"n_states": len(keep)})

    missing = _edit_copy(n4_store, tmp_path / "missing", remove)
    res = rep.compare(n4_store, missing, out=tmp_path / "cmp")
    assert res["k_star"] == s - 2 and sorted(res["unmatched"]) == drop
    assert res["unmatched_not_ms_in_b"] == 0  # the same scene: they are MS there too
    for f in ("compare.json", "compare_distances.png", "compare_probabilities.png"):
        assert (tmp_path / "cmp" / f).stat().st_size > 0
    back = rep.compare(missing, n4_store)
    assert back["k_star"] == s - 2 and back["unmatched"] == []


def test_compare_refuses_other_systems(n4_store, tmp_path):
    other = build_store(tmp_path / "n3", Scene(n=3, width=2.65), 0, 50)
    proc = cli("compare", n4_store, other)
    assert proc.returncode == 2 and proc.stderr.startswith("mspackings: error:")
    assert "different systems" in proc.stderr and proc.stderr.count("\n") == 1


# --- report of a real campaign ----------------------------------------------------------------
def test_report_of_a_real_small_campaign(tmp_path, monkeypatch):
    store = tmp_path / "c"
    result = run_campaign(Scene(n=3, width=2.65), store, seed=4, workers=1)
    out = tmp_path / "out"
    summary = rep.report(store, out, stiffness=True, stiffness_states=2)
    for name in summary["figures"] + ["report.json", "report.md"]:
        assert (out / name).stat().st_size > 1000 or name.endswith(".md")
    assert set(summary["figures"]) == {"saturation.png", "probabilities.png", "unseen.png",
                                       "distances.png", "centroids.png", "stiffness.png"}
    data = json.loads((out / "report.json").read_text())
    assert data["trials"] == result.trials_done and data["states"] == result.n_states
    p = np.array(data["probabilities"]["p"])
    assert np.all(np.diff(p) <= 0) and p.sum() == pytest.approx(1.0)
    assert data["distances"]["pairs_sampled"] == result.n_states * (result.n_states - 1) // 2
    assert data["further_trials_needed_at_least"] == 0 and data["saturated"]
    assert "lower bound" in (out / "report.md").read_text()
    stored = open_catalog(store)
    g = zarr.open_group(str(store), mode="r")
    gamma_star = g["stiffness/gamma_star"][:]
    assert np.isfinite(gamma_star).sum() + np.isnan(gamma_star).sum() == result.n_states
    assert stored.attrs["trials_done"] == result.trials_done
    # the sweep is stored and reused, not recomputed
    monkeypatch.setattr(rep, "stiffness_threshold", lambda *a, **k: pytest.fail("recomputed"))
    again = rep.report(store, tmp_path / "out2", stiffness=True, stiffness_states=2)
    assert again["stiffness"]["gamma_star"] == pytest.approx(summary["stiffness"]["gamma_star"], nan_ok=True)


def test_scaling_fits_a(tmp_path, n4_store):
    n3 = build_store(tmp_path / "n3", Scene(n=3, width=2.65), 0, 300)
    res = rep.scaling([n3, n4_store], out=tmp_path / "sc")
    s3, s4 = open_catalog(n3).attrs["n_states"], open_catalog(n4_store).attrs["n_states"]
    assert res["a"] == pytest.approx(math.log(s4 / s3))
    assert (tmp_path / "sc" / "scaling.png").stat().st_size > 0
