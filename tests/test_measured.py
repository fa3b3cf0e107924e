"""Measured packings in, simulated packings out: export and import recover a catalog's states
and counts, units convert, bad input is refused in one line, and compare's sampling level is
that of two independent campaigns."""

import json

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.graphs import distance
from mspackings.workflows import open_catalog, run_campaign
from mspackings.workflows._experiment import UNUSABLE, export_packings, import_measured

from clitools import cli
from tolerances import NOISY_COPY, ROUNDING

SCENE = Scene(n=4, width=2.65)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    path = tmp_path_factory.mktemp("sim") / "sim.zarr"
    run_campaign(SCENE, path, seed=4, workers=1, batch_size=64, max_trials=1500, min_trials=0)
    return path


def _read_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1)


def _write_csv(path, rows):
    with open(path, "w") as fh:
        fh.write("trial,x,y,diameter\n")
        np.savetxt(fh, rows, fmt=["%d", "%.17g", "%.17g", "%.17g"], delimiter=",")


def test_export_import_recovers_states_and_counts(simulated, tmp_path):
    sim = open_catalog(simulated)
    L = SCENE.width
    csv = tmp_path / "exp.csv"
    written = export_packings(simulated, csv, position_noise=6e-6, seed=9)
    assert written == int((sim.trials["state"] >= 0).sum())
    rows = _read_csv(csv)
    # disks come shuffled: the scene's order (small first) would be sorted in every trial
    blocks = rows[:, 3].reshape(-1, SCENE.n)
    assert np.mean(np.all(np.diff(blocks, axis=1) >= 0, axis=1)) < 0.5
    # mirrored copies of the first 30 packings, as new trials
    labels = np.unique(rows[:, 0])
    mirrored = rows[np.isin(rows[:, 0], labels[:30])].copy()
    mirrored[:, 0] += 100_000
    mirrored[:, 1] = L - mirrored[:, 1]
    # one broken trial of each kind
    base = rows[rows[:, 0] == labels[0]]
    broken = {}
    for label, kind in enumerate(("disks", "nan", "outside", "overlap", "diameter"), 200_000):
        b = base.copy()
        b[:, 0] = label
        if kind == "disks":
            b = b[:-1]
        elif kind == "nan":
            b[1, 2] = np.nan
        elif kind == "outside":
            b[0, 1] = L + 0.2
        elif kind == "overlap":  # a disk 0.3 above another of its size: inside the cell
            i, j = np.flatnonzero(b[:, 3] == b[0, 3])[:2]
            b[j, 1:3] = b[i, 1:3] + [0.0, 0.3]
        else:
            b[2, 3] = 1.12
        broken[label] = kind
        mirrored = np.vstack([mirrored, b])
    _write_csv(csv, np.vstack([rows, mirrored]))
    res = import_measured(csv, tmp_path / "m.zarr", SCENE)
    assert res.skipped == {k: 1 for k in ("disks", "nan", "diameter", "outside", "overlap")}
    assert {res.skipped_trials[kind][0]: kind for kind in res.skipped} == broken
    assert res.trials_kept == written + 30 and res.n_states == sim.attrs["n_states"]
    m = open_catalog(tmp_path / "m.zarr")
    assert m.attrs["protocol"]["name"] == "measured" and m.attrs["seed"] is None
    assert m.attrs["saturated"] is None and m.attrs["saturation_factor"] is None
    state_of_label = dict(zip(m.trials["label"].tolist(), m.trials["state"].tolist()))
    assert all(state_of_label[label] == UNUSABLE for label in broken)
    # each measured microstate is one simulated state, with its count (plus the mirrored copies)
    none = np.zeros(SCENE.n, dtype=bool)
    extra = np.bincount(sim.trials["state"][labels[:30].astype(int)], minlength=sim.attrs["n_states"])
    for i in range(m.attrs["n_states"]):
        d = [distance(SCENE, m.states["positions"][i], p, rattlers_a=none, rattlers_b=none)
             for p in sim.states["positions"]]
        j = int(np.argmin(d))
        assert d[j] < NOISY_COPY
        assert m.states["count"][i] == sim.states["count"][j] + extra[j]
        assert sim.states["first_trial"][j] == m.trials["label"][m.states["first_trial"][i]]
    assert m.states["spread"].max() < 1e-3  # the noise, far below Delta R*
    assert m.states["model_stable"].all()
    assert np.isnan(m.states["eigenvalues"]).all()
    lam = m.states["model_eigenvalues"]
    assert np.all(np.nan_to_num(lam, nan=1.0) > 0)


def test_import_units_and_compare(simulated, tmp_path):
    csv, mm = tmp_path / "exp.csv", tmp_path / "exp_mm.npz"
    export_packings(simulated, csv, seed=1)
    rows = _read_csv(csv)
    np.savez(mm, trial=rows[:, 0], x=rows[:, 1] * 3.97, y=rows[:, 2] * 3.97,
             diameter=rows[:, 3] * 3.97)
    a = import_measured(csv, tmp_path / "a.zarr", SCENE)
    b = import_measured(mm, tmp_path / "b.zarr", SCENE, length_unit="mm", small_diameter=3.97)
    assert a.to_dict() | {"store": ""} == b.to_dict() | {"store": ""}
    ca, cb = open_catalog(tmp_path / "a.zarr"), open_catalog(tmp_path / "b.zarr")
    np.testing.assert_allclose(ca.states["positions"], cb.states["positions"], atol=ROUNDING,
                               rtol=0)  # the unit converted and back
    assert np.array_equal(ca.trials["state"], cb.trials["state"])
    cli("compare", tmp_path / "a.zarr", simulated, "--out", tmp_path / "cmp", check=0)
    out = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert out["k_star"] == out["states_a"] == out["states_b"]
    assert out["rms"] < ROUNDING and out["all_disks"]


def test_import_and_export_refuse_bad_input(simulated, tmp_path):
    good = tmp_path / "g.csv"
    export_packings(simulated, good)
    bad_header = tmp_path / "h.csv"
    bad_header.write_text("trial,x,y\n0,1,1\n")
    empty = tmp_path / "e.csv"
    empty.write_text("trial,x,y,diameter\n")
    store = tmp_path / "s.zarr"
    cases = [
        (["import", store, empty, "--width", "2.65"], "no rows"),
        (["import", store, tmp_path / "missing.csv", "--width", "2.65"], "does not exist"),
        (["import", store, bad_header, "--width", "2.65"], "diameter"),
        (["import", store, good, "--width", "2.65", "--length-unit", "mm"], "small_diameter"),
        (["import", store, good, "--width", "2.65", "--same-microstate", "0"], "same_microstate"),
        (["import", store, good, "--width", "0.5"], "width"),
        (["import", simulated, good, "--width", "2.65"], "exists"),
        (["export", simulated, tmp_path / "x.txt"], ".csv or .npz"),
        (["export", simulated, tmp_path / "x.csv", "--position-noise", "-1"], "position_noise"),
    ]
    before = open_catalog(simulated).trials["state"].copy()
    for args, needle in cases:
        proc = cli(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith("mspackings: error:") and needle in proc.stderr, proc.stderr
        assert proc.stderr.count("\n") == 1
    assert not store.exists()
    assert np.array_equal(open_catalog(simulated).trials["state"], before)
    proc = cli("import", store, good, "--width", "2.65", check=0)
    assert "kept" in proc.stdout
    proc = cli("campaign", store)
    assert proc.returncode == 2 and "measured" in proc.stderr
    proc = cli("export", store, tmp_path / "y.csv")
    assert proc.returncode == 2 and "measured" in proc.stderr


def test_compare_sampling_level_matches_two_independent_campaigns(simulated, tmp_path):
    # two campaigns of one scene and protocol differ by sampling alone: their rms must be of
    # the size compare's estimate from the halves of each catalog predicts
    other = tmp_path / "other.zarr"
    run_campaign(SCENE, other, seed=11, workers=1, batch_size=64, max_trials=1500, min_trials=0)
    from mspackings.workflows.report import compare
    result = compare(other, simulated)
    assert result["k_star"] >= result["states_a"] - 2
    assert result["rms_sampling"] / 3 < result["rms"] < 3 * result["rms_sampling"]
