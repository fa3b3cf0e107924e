"""Vibrated campaigns: the same catalog for any split of the work, the command line's settings,
and a resume after a kill between a commit's arrays and its attributes."""

import json
import os

import numpy as np
import pytest

from mspackings.enumerate import Scene, Vibrated, run_vibrated
from mspackings.stability import analyze
from mspackings.workflows import open_catalog, run_campaign

from clitools import cli
from stores import assert_same_store

SCENE = Scene(n=4, width=2.65)
VIB = Vibrated(small_diameter=4.0, chains=3)


def test_vibrated_campaign_same_catalog_any_split(tmp_path):
    ref = tmp_path / "ref.zarr"
    run_campaign(SCENE, ref, seed=2, protocol=VIB, workers=2, batch_size=4, max_trials=40,
                 min_trials=0)
    # one worker, other batch sizes, resumed at a multiple of K and in the middle of a cycle
    other = tmp_path / "other.zarr"
    run_campaign(SCENE, other, seed=2, protocol=VIB, workers=1, batch_size=7, max_trials=13,
                 min_trials=0)
    # a commit after every batch: the first one lands inside the cycle the resume began in,
    # whose rows before the resume this run only recomputes
    run_campaign(None, other, workers=1, batch_size=2, max_trials=21, min_trials=0,
                 commit_interval=0)
    run_campaign(None, other, workers=2, batch_size=5, max_trials=40, min_trials=0)
    assert_same_store(ref, other)
    a, b = open_catalog(ref), open_catalog(other)
    assert a.attrs["protocol"] == VIB.to_dict() and a.attrs["trials_done"] == 40
    assert b.commits["chain_positions"].shape == (b.attrs["n_commits"], 3, 4, 2)
    # the store's trial log agrees with the library run trial for trial
    direct = run_vibrated(SCENE, 2, 14, VIB)
    ms = [analyze(SCENE, p).stable for p in direct.positions[:40]]
    assert np.array_equal(a.trials["state"] >= 0, ms)


def test_vibrated_cli_requires_and_keeps_its_settings(tmp_path):
    store = tmp_path / "v.zarr"
    base = ["campaign", store, "--n", "4", "--width", "2.65", "-q"]
    proc = cli(*base, "--protocol", "vibrated")
    assert proc.returncode == 2 and "--small-diameter" in proc.stderr
    proc = cli(*base, "--chains", "2")
    assert proc.returncode == 2 and "--protocol vibrated" in proc.stderr
    cli(*base, "--protocol", "vibrated", "--small-diameter", "4", "--chains", "2",
        "--max-trials", "6", "--min-trials", "0", "--workers", "1", check=0)
    for extra, needle in ((["--chains", "3"], "chains"), (["--protocol", "deposition"], "protocol"),
                          (["--small-diameter", "5"], "small-diameter")):
        proc = cli("campaign", store, *extra, "--workers", "1")
        assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    proc = cli("campaign", store, "--max-trials", "10", "--min-trials", "0", "--workers", "1",
               "--json", check=0)
    assert json.loads(proc.stdout)["trials_done"] == 10


@pytest.mark.slow  # a kill and a resume
def test_vibrated_kill_between_arrays_and_attributes_then_resume(tmp_path):
    # the chain packings are stored per commit: a kill after the arrays but before the
    # attributes leaves a newer row that the resume must not use
    base = ["--n", "4", "--width", "2.65", "--protocol", "vibrated", "--small-diameter", "4",
            "--chains", "3", "--seed", "6", "--batch-size", "2", "--max-trials", "30",
            "--min-trials", "0", "--workers", "1", "--commit-interval", "0", "-q"]
    ref, store = tmp_path / "ref.zarr", tmp_path / "k.zarr"
    cli("campaign", ref, *base, check=0)
    killed = cli("campaign", store, *base, env={**os.environ, "MSPACKINGS_KILL_AT": "after-arrays:3"})
    assert killed.returncode == -9
    cat = open_catalog(store)
    assert cat.attrs["n_commits"] == 2 and 0 < cat.attrs["trials_done"] < 30
    cli("campaign", store, "--workers", "1", "--max-trials", "30", "--min-trials", "0", "-q",
        check=0)
    assert open_catalog(store).attrs["trials_done"] == 30
    assert_same_store(ref, store, attrs=("trials_done", "n_states"))
