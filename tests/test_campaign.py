"""Saturation campaigns on Dask with a Zarr catalog."""

import hashlib
import json
import math
import queue
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.stability import same_spectrum
from mspackings.workflows import FORMAT, StoreError, open_catalog, run_campaign
from mspackings.workflows._reader import store_lock

import naive
from clitools import cli, external_cluster
from stores import assert_same_catalog

SCENE = Scene(n=3, width=2.65)
CLI_SCENE = ["--n", "3", "--width", "2.65"]
SEED = 5


def tree_digest(path):
    h = hashlib.sha256()
    for p in sorted(Path(path).rglob("*")):
        h.update(str(p.relative_to(path)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client):
    path = tmp_path_factory.mktemp("ref") / "store"
    result = run_campaign(SCENE, path, seed=SEED, client=client, batch_size=16, commit_interval=0)
    return path, result


def test_campaign_saturates_and_the_store_keeps_its_rules(reference):
    path, result = reference
    assert result.stopped == "saturated" and result.saturated
    cat = open_catalog(path)
    a, st, tr = cat.attrs, cat.states, cat.trials
    assert a["format"] == FORMAT and Scene.from_dict(a["scene"]) == SCENE and a["seed"] == SEED
    t, s = a["trials_done"], a["n_states"]
    assert tr["state"].shape == (t,) and st["count"].shape == (s,) and s >= 3
    assert not np.any(tr["state"] == -9)
    # counts equal the per-trial log; first trials are where each state first appears
    np.testing.assert_array_equal(st["count"], np.bincount(tr["state"][tr["state"] >= 0], minlength=s))
    for k in range(s):
        assert np.flatnonzero(tr["state"] == k)[0] == st["first_trial"][k]
    assert np.all(np.diff(st["first_trial"]) > 0) and a["last_new_trial"] == st["first_trial"][-1]
    # the run ended at the smallest trial count that meets the rule
    factor = a["saturation_factor"]
    assert t >= factor * (a["last_new_trial"] + 1) and t >= 100
    assert (t - 1) < max(100, factor * (a["last_new_trial"] + 1))
    # states are distinct by spectrum; scatter within a state stays far below Delta R*
    for i in range(s):
        for j in range(i):
            assert not same_spectrum(st["eigenvalues"][i], st["eigenvalues"][j])
    assert np.all(st["spread"] < 1e-6)
    assert a["identity_disagreements"]["count"] == 0 and a["spread_violations"]["count"] == 0
    assert all(k.startswith("nauty-") for k in st["graph_key"])
    assert cat.commits["trials_done"][-1] == t and np.all(np.diff(cat.commits["wall_seconds"]) >= 0)
    assert a["identity"]["graph_key_algorithm"].startswith("nauty-")
    assert set(a["versions"]) >= {"mspackings", "numpy", "numba", "dask", "zarr", "networkx"}


def test_a_batch_merges_as_its_trials_do_one_by_one():
    # merge_batch looks a batch's trials up together, joins runs of them at once and computes
    # their Delta R together at the end; the log, counts, spreads, first trials, violations
    # and disagreements must be those of merging trial by trial, with a stop in the middle of
    # a batch, a saturation rule that stops the merge mid-batch, and explored states (never
    # sampled) that the batch's trials join for the first time
    from mspackings.enumerate import Deposition
    from mspackings.workflows._batch import run_batch
    from mspackings.workflows._catalog import Catalog
    scene = Scene(n=7, width=4.25314)
    batches = [run_batch(scene.to_dict(), Deposition().to_dict(), 3, s, s + 150)
               for s in range(0, 600, 150)]
    other = run_batch(scene.to_dict(), Deposition().to_dict(), 4, 0, 150)
    explored = [row for row in range(other.size) if other.stable[row]][:40]
    for stop, saturation, seeded in ((None, None, False), (520, None, False),
                                     (None, (1.08, 100), False), (None, None, True),
                                     (None, (1.05, 0), True)):
        whole, single = Catalog(scene), Catalog(scene)
        for cat in (whole, single) if seeded else ():
            for row in explored:
                cat.add_explored(other.positions[row], other.rattlers[row],
                                 other.eigenvalues[row], other.keys[row])
        for batch in batches:
            if whole.merge_batch(batch, stop=stop, saturation=saturation) < batch.size:
                break
        for trial in range(600 if stop is None else stop):
            batch, row = batches[trial // 150], trial % 150
            single.merge_trial(trial, bool(batch.converged[row]), bool(batch.stable[row]),
                               batch.positions[row], batch.rattlers[row],
                               batch.eigenvalues[row], batch.keys[row])
            if saturation and single.trials_done >= saturation[1] \
                    and single.saturated(saturation[0]):
                break
        assert whole.trials_done == single.trials_done
        if saturation:  # it stopped at the first trial at which the rule holds
            assert single.trials_done < 600 and single.saturated(saturation[0])
        if seeded:
            assert 0 < sum(1 for t in single.first_trial if t >= 0) < single.n_states
        assert whole.n_states == single.n_states > 20
        assert whole.trial_state == single.trial_state
        np.testing.assert_array_equal(whole.trial_distance, single.trial_distance)
        for name in ("count", "spread", "first_trial", "last_new_trial", "violations",
                     "disagreements", "explored"):
            assert getattr(whole, name) == getattr(single, name), name


def test_a_batch_out_of_order_is_refused_and_an_infinite_factor_never_saturates():
    from mspackings.workflows._batch import run_batch
    from mspackings.workflows._catalog import Catalog
    first = run_batch(SCENE.to_dict(), {"name": "deposition"}, 0, 0, 30)
    cat = Catalog(SCENE)
    assert cat.merge_batch(first, saturation=(math.inf, 0)) == 30 and cat.last_new_trial >= 0
    with pytest.raises(ValueError, match="expected 30, got 0"):
        cat.merge_batch(first)
    assert cat.trials_done == 30 and cat.merge_batch(first, stop=0) == 0


def test_a_failure_inside_a_merge_commits_nothing_of_it(reference, tmp_path, client, monkeypatch):
    # a batch half-merged (here KeyboardInterrupt with the signal handlers off, as a library
    # caller may run it) must not reach the store: it keeps its last commit, and resumes
    from mspackings.workflows._catalog import Catalog
    path = tmp_path / "s"
    run_campaign(SCENE, path, seed=SEED, client=client, batch_size=16, max_trials=64)
    before = tree_digest(path)
    merge = Catalog.merge_batch

    def half_then_interrupt(self, batch, stop=None, saturation=None):
        merge(self, batch, stop=batch.start + batch.size // 2)
        raise KeyboardInterrupt
    monkeypatch.setattr(Catalog, "merge_batch", half_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_campaign(None, path, client=client, batch_size=16, max_trials=128,
                     handle_signals=False)
    assert tree_digest(path) == before
    monkeypatch.setattr(Catalog, "merge_batch", merge)
    run_campaign(None, path, client=client, batch_size=16)
    assert_same_catalog(reference[0], path)


def test_batch_size_and_worker_count_do_not_change_the_catalog(reference, tmp_path, env):
    path, _ = reference
    from distributed import Client, LocalCluster
    run_campaign(SCENE, tmp_path / "b5", seed=SEED, batch_size=5, workers=2)
    assert_same_catalog(path, tmp_path / "b5")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as one:
        run_campaign(SCENE, tmp_path / "w1", seed=SEED, batch_size=40, client=one)
    assert_same_catalog(path, tmp_path / "w1")


def test_an_external_scheduler_gives_the_same_catalog(reference, tmp_path, env):
    path, _ = reference
    with external_cluster(tmp_path, env) as address:
        proc = cli("campaign", str(tmp_path / "ext"), *CLI_SCENE, "--seed", str(SEED),
                   "--scheduler", address, "--json", "-q", env=env, check=0)
    assert json.loads(proc.stdout)["stopped"] == "saturated"
    assert_same_catalog(path, tmp_path / "ext")


@pytest.mark.parametrize("point", [
    pytest.param("before-arrays", marks=pytest.mark.slow), "after-arrays",
    pytest.param("after-attrs", marks=pytest.mark.slow)])
def test_kill_at_a_commit_point_then_resume_gives_the_same_catalog(reference, tmp_path, env, point):
    path, _ = reference
    store = tmp_path / "k"
    # batches of 4 with at most 4 per worker in flight: 130 trials need several merges
    args = ("campaign", str(store), *CLI_SCENE, "--seed", str(SEED), "--batch-size", "4",
            "--commit-interval", "0", "-q")
    killed = cli(*args, env={**env, "MSPACKINGS_KILL_AT": f"{point}:2"})
    assert killed.returncode == -9
    before = open_catalog(store).attrs["trials_done"]
    assert before > 0
    cli(*args, env=env, check=0)
    assert_same_catalog(path, store)


@pytest.mark.slow  # many kills and resumes
def test_kill_9_at_random_moments_loses_nothing_committed(reference, tmp_path, env):
    path, _ = reference
    store = tmp_path / "r"
    args = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())",
            "campaign", str(store), *CLI_SCENE, "--seed", str(SEED), "--batch-size", "4",
            "--commit-interval", "0", "-q"]
    rng = random.Random(2024)
    seen = 0
    for attempt in range(3):
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(2.0, 8.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if (store / "zarr.json").exists():
            now = open_catalog(store).attrs["trials_done"]
            assert now >= seen  # nothing committed is lost
            seen = now
    cli(*args[3:], env=env, check=0)
    assert_same_catalog(path, store)


def test_sigint_commits_and_exits_130(tmp_path, env):
    """SIGINT once a batch is merged (seen in the -v progress lines, a line a merge; nothing is
    committed before the signal with a 1000 s commit interval): exit 130, the merged trials
    committed."""
    store = tmp_path / "s"
    args = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())",
            "campaign", str(store), *CLI_SCENE, "--seed", "1", "--min-trials", "100000",
            "--commit-interval", "1000", "--batch-size", "32", "-v"]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stderr] + [lines.put(None)],
                     daemon=True).start()
    merged, seen = 0, []
    while merged == 0:
        line = lines.get(timeout=600)  # a deadline for a failure, not a wait for the event
        assert line is not None, "".join(seen)
        seen.append(line)
        found = re.match(r"trials\s+(\d+)", line)
        merged = int(found.group(1)) if found else 0
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen)
    assert "interrupted" in out
    assert open_catalog(store).attrs["trials_done"] >= merged


def test_resume_takes_options_from_the_store_and_refuses_others(reference, tmp_path, env):
    path, result = reference
    store = tmp_path / "copy"
    shutil.copytree(path, store)
    digest = tree_digest(store)
    for bad, word in ((["--n", "4"], "--n 4 differs"), (["--gamma", "1e-3"], "differs"),
                      (["--seed", "9"], "seed 9 differs")):
        proc = cli("campaign", str(store), *bad, env=env, check=2)
        assert proc.stderr.startswith("mspackings: error:") and word in proc.stderr
        assert proc.stderr.count("\n") == 1
    assert tree_digest(store) == digest
    # allowed changes: max-trials and saturation factor; resumes from the store's scene and seed
    proc = cli("campaign", str(store), "--saturation-factor", "20", "--max-trials",
               str(result.trials_done + 50), "--json", "-q", env=env, check=0)
    summary = json.loads(proc.stdout)
    assert summary["trials_done"] == result.trials_done + 50 or summary["stopped"] == "saturated"
    prefix = open_catalog(store).trials["state"][:result.trials_done]
    np.testing.assert_array_equal(prefix, open_catalog(path).trials["state"])


def test_bad_input_is_one_line_exit_2_and_changes_nothing(tmp_path, env, reference):
    path, _ = reference
    a_file = tmp_path / "file"
    a_file.write_text("x")
    other = tmp_path / "other"
    other.mkdir()
    (other / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group",
                                                  "attributes": {"format": "something/9"}}))
    damaged = tmp_path / "damaged"
    shutil.copytree(path, damaged)
    shutil.rmtree(damaged / "states")
    cases = [
        (["states", str(damaged)], "damaged catalog: it has no 'states' group"),
        (["campaign", str(damaged)], "damaged catalog: it has no 'states' group"),
        (["export", str(path), str(tmp_path / "no-such-dir" / "x.csv")], "does not exist"),
        (["campaign", str(tmp_path / "a"), "--n", "-3"], "n must be an integer >= 1"),
        (["campaign", str(tmp_path / "a"), "--width", "0.5"], "width must be"),
        (["campaign", str(tmp_path / "a"), "--gamma", "nan"], "gamma must be"),
        (["campaign", str(tmp_path / "a"), "--fmax", "1e-17"], "fmax must be"),
        (["campaign", str(a_file)], "is a file"),
        (["campaign", str(other)], "has format 'something/9'"),
        (["campaign", str(tmp_path / "a"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"],
         "not allowed with"),
        (["campaign", str(tmp_path / "a"), "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"],
         "no answer within 1 s"),
        (["campaign", str(tmp_path / "a"), "--batch-size", "0"], "--batch-size must be"),
        (["campaign", str(tmp_path / "a"), "--n", "7", "--width", "4.25314", "--height", "2.6"],
         "height: the random start"),
        (["campaign", str(tmp_path / "a"), "--n", "three"], "expected an integer"),
        (["states", str(tmp_path / "missing")], "not an mspackings catalog"),
        (["info", str(other)], "has format"),
        # nothing can be made under the kernel's process file system: refused before a cluster
        (["campaign", "/proc/mspackings-none/store"], "cannot be created"),
        (["explore", "/proc/mspackings-none/store", "--n", "3"], "cannot be created"),
    ]
    for args, word in cases:
        proc = cli(*args, env=env)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith("mspackings: error:") and word in proc.stderr, proc.stderr
        assert proc.stderr.count("\n") == 1, proc.stderr
    assert not (tmp_path / "a").exists()
    # a store in use is refused, untouched
    digest = tree_digest(path)
    with store_lock(path):
        proc = cli("campaign", str(path), env=env, check=2)
        assert "in use" in proc.stderr
        with pytest.raises(StoreError, match="in use"):
            run_campaign(None, path)
    assert tree_digest(path) == digest


def test_states_and_info_commands(reference, env):
    path, result = reference
    proc = cli("states", str(path), "--json", env=env, check=0)
    rows = json.loads(proc.stdout)
    assert len(rows) == result.n_states
    assert sum(r["count"] for r in rows) == result.ms_trials
    assert abs(sum(r["probability"] for r in rows) - 1) < 1e-12
    proc = cli("states", str(path), "--by-network", "--json", env=env, check=0)
    groups = json.loads(proc.stdout)
    assert sorted(s for g in groups for s in g["states"]) == list(range(result.n_states))
    text = cli("states", str(path), env=env, check=0).stdout
    assert len(text.strip().splitlines()) == result.n_states + 1
    info = json.loads(cli("info", str(path), "--json", env=env, check=0).stdout)
    assert info["trials_done"] == result.trials_done and info["format"] == FORMAT


def _naive_spectral_states(scene, seed, trials):
    from mspackings.enumerate import Deposition
    from mspackings.workflows._batch import run_batch
    batch = run_batch(scene.to_dict(), Deposition().to_dict(), seed, 0, trials)
    return naive.spectral_states(batch.converged, batch.stable, batch.eigenvalues)


def test_no_mirror_keeps_mirror_images_apart_and_mirror_on_is_the_spectral_rule(
        reference, tmp_path, client):
    from mspackings.graphs import distance
    path, result = reference
    on = open_catalog(path)
    t = on.attrs["trials_done"]
    np.testing.assert_array_equal(on.trials["state"], _naive_spectral_states(SCENE, SEED, t))
    run_campaign(SCENE, tmp_path / "off", seed=SEED, client=client, mirror=False,
                 min_trials=t, max_trials=t, saturation_factor=1e9)
    off = open_catalog(tmp_path / "off")
    assert off.attrs["identity"]["mirror"] is False and off.attrs["trials_done"] == t
    assert off.attrs["identity_disagreements"]["count"] == 0
    assert off.attrs["spread_violations"]["count"] == 0
    s_on, s_off = on.trials["state"], off.trials["state"]
    np.testing.assert_array_equal(s_on < 0, s_off < 0)  # the same trials, the same outcomes
    parent = {}  # each state without the mirror lies inside one state with it
    for a, b in zip(s_off[s_off >= 0], s_on[s_on >= 0]):
        assert parent.setdefault(int(a), int(b)) == b
    children = {}
    for a, b in parent.items():
        children.setdefault(b, []).append(a)
    assert max(len(c) for c in children.values()) <= 2
    pairs = [c for c in children.values() if len(c) == 2]
    assert pairs, "the test needs a scene with an asymmetric state"
    st = off.states
    for a, b in pairs:  # the two halves of a split state are mirror images of each other
        args = dict(rattlers_a=st["rattlers"][a], rattlers_b=st["rattlers"][b])
        assert distance(SCENE, st["positions"][a], st["positions"][b], mirror=True, **args) < 1e-6
        assert distance(SCENE, st["positions"][a], st["positions"][b], mirror=False, **args) > 0.01
        assert st["graph_key"][a] != st["graph_key"][b]
    assert off.attrs["n_states"] == on.attrs["n_states"] + len(pairs)


def test_a_store_of_older_rules_is_read_but_not_resumed(reference, tmp_path):
    import zarr
    path, _ = reference
    old = tmp_path / "old"
    shutil.copytree(path, old)
    group = zarr.open_group(str(old), mode="r+", use_consolidated=False)
    attrs = dict(group.attrs)
    del attrs["rules_revision"]  # as every store before revision 2
    group.attrs.clear()
    group.update_attributes(attrs)
    assert open_catalog(old).attrs["trials_done"] == open_catalog(path).attrs["trials_done"]
    digest = tree_digest(old)
    with pytest.raises(StoreError, match="rules revision 1, this version runs revision 2"):
        run_campaign(None, old)
    assert tree_digest(old) == digest


def test_no_mirror_counts_a_same_spectrum_stranger_as_a_spread_violation():
    from mspackings.workflows import Catalog
    scene = Scene(n=3, width=3.0, ratio=1.0)
    none = np.zeros(3, dtype=bool)
    lam = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    a = np.array([[0.6, 0.5], [1.7, 0.5], [1.1, 1.4]])
    mirror = a * [-1, 1] + [3.0, 0.0]
    stranger = np.array([[0.6, 0.5], [2.4, 0.5], [1.5, 1.4]])
    cat = Catalog(scene, mirror=False)
    for trial, p in enumerate((a, mirror, a, stranger)):
        cat.merge_trial(trial, True, True, p, none, lam, "k")
    assert cat.trial_state == [0, 1, 0, 2]  # the mirror image and the stranger found states
    assert cat.violations == [3]  # only the stranger: the spectrum's state is not its mirror
    on = Catalog(scene, mirror=True)
    for trial, p in enumerate((a, mirror, a, stranger)):
        on.merge_trial(trial, True, True, p, none, lam, "k")
    assert on.trial_state == [0, 0, 0, 0] and on.violations == [3]


def test_the_progress_rate_forgets_the_start():
    from mspackings.workflows._rate import RecentRate
    rate = RecentRate(0, 0.0, window=30.0)
    assert rate.update(100, 60.0) == pytest.approx(100 / 60.0)  # a slow first batch: compiling
    for t in range(61, 200):
        last = rate.update(100 + 1000 * (t - 60), float(t))
    assert last == pytest.approx(1000.0)  # 1000 a second over the last 30 s, not the mean


def test_a_first_run_says_it_compiles(tmp_path, monkeypatch, capsys):
    import numba

    from mspackings.enumerate import _jit, compiled_before
    from mspackings.workflows import _cli_jobs
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert not compiled_before()
    show = _cli_jobs._progress_printer(quiet=False, verbose=True)
    show({"starting": True})
    assert "compiling the engine, once per machine" in capsys.readouterr().err
    (tmp_path / "enumerate_0").mkdir()
    (tmp_path / "enumerate_0" / "_kernels.kernels.locals.deposit-1.py311.nbi").write_text("")
    assert compiled_before() and _jit.cache_folder() == str(tmp_path)
    show({"starting": True})
    assert capsys.readouterr().err == ""
