"""Exhaustive enumeration: the explored catalog against sampling.

The oracle is sampling, which shares no code with the walk: a saturated campaign's states (run
here at N = 3; stored once for N = 4 from ``mspackings campaign STORE``, the README's default
scene, seed 0: 73,580 trials, 17 states, in ``data/n4_w2.65_saturated_campaign.npz``, and for
N = 5 (seed 0, width 2.65) in ``data/n5_w2.65_saturated_campaign.npz``) must all
be in the explored catalog, by the catalog's own identity rule (same spectrum within the
spectral tolerance and Delta R below Delta R*; both are exact criteria of the model, not fitted
to this code). The soft catalog is also checked state by state with the stability layer.
"""

import dataclasses
import json
import math
import random
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from mspackings.enumerate import Scene
from mspackings.graphs import transition_graph
from mspackings.stability import analyze, hessian, saddles_of
from mspackings.stability._saddles import NEGATIVE_TOL
from mspackings.workflows import open_catalog, run_campaign, run_exploration
from mspackings.workflows._schema import CARRIED_NOT_MS, NOT_CARRIED, VERTEX_KINDS
from mspackings.workflows._summaries import stored_transitions
from mspackings.workflows._walk_store import SAME_SADDLE_ENERGY, SaddleRows, restore_saddles

import naive
from clitools import COMMAND, cli, external_cluster
from stores import assert_same_snapshot, find_state, snapshot

DATA = Path(__file__).parent / "data"
N3 = Scene(n=3, width=2.65)
N4 = Scene(n=4, width=2.65)


#: The walk's closed 1-skeleton at width 2.65, N -> (vertices, edges, MS vertices): a regression
#: table, not an oracle (the oracles are the saturated campaigns below). A change to the walk
#: or to the vertex identity that moves any of these is a change of the enumeration, to be
#: explained and the table rewritten with it.
WALK_COUNTS = {3: (70, 210, 5), 4: (468, 1872, 18), 5: (2686, 13418, 57),
               6: (18322, 109944, 189)}


def assert_walk_counts(n, result):
    assert result.closed
    assert (result.n_vertices, result.n_edges, result.ms_vertices) == WALK_COUNTS[n]


@pytest.fixture(scope="module")
def explored_n3(tmp_path_factory, client):
    path = tmp_path_factory.mktemp("n3") / "store"
    result = run_exploration(N3, path, client=client, chunk=16, commit_interval=0)
    return path, result


@pytest.fixture(scope="module")
def explored_n4(tmp_path_factory, client):
    path = tmp_path_factory.mktemp("n4") / "store"
    result = run_exploration(N4, path, client=client)
    return path, result


def assert_holds_reference(scene, store, name):
    """Every state of a stored saturated campaign is in the explored catalog exactly once."""
    ref = np.load(DATA / name)
    explored = open_catalog(store)
    print(f"N = {scene.n}, width {scene.width}: explored {explored.attrs['n_states']} states, "
          f"the saturated campaign ({int(ref['trials'])} trials) {len(ref['count'])}")
    found = set()
    for s in range(len(ref["count"])):
        hits = find_state(scene, explored, ref["positions"][s], ref["rattlers"][s],
                          ref["eigenvalues"][s])
        assert len(hits) == 1, f"sampled state {s} (count {ref['count'][s]}) found {len(hits)} times"
        found.add(hits[0])
    assert len(found) == len(ref["count"]) <= explored.attrs["n_states"]


def store_arrays(path):
    """An exploration store: its walk's attributes and its states' and walk's arrays."""
    return snapshot(path, groups=("states", "explore"), attrs=("explore",))


def assert_same_store(a, b):
    assert_same_snapshot(store_arrays(a), store_arrays(b))


# --- the catalog against sampling -------------------------------------------------------------

def test_n3_every_state_of_a_saturated_campaign_is_explored(explored_n3, client, tmp_path):
    path, result = explored_n3
    assert result.closed and result.stopped == "done"
    sampled = tmp_path / "sampled"
    campaign = run_campaign(N3, sampled, seed=5, client=client)
    assert campaign.saturated
    explored, cat = open_catalog(path), open_catalog(sampled)
    print(f"N = 3, width 2.65: explored {explored.attrs['n_states']} states, a saturated "
          f"campaign ({campaign.trials_done} trials) {cat.attrs['n_states']}")
    for s in range(cat.attrs["n_states"]):
        hits = find_state(N3, explored, cat.states["positions"][s], cat.states["rattlers"][s],
                          cat.states["eigenvalues"][s])
        assert len(hits) == 1, f"sampled state {s} is in the explored catalog {len(hits)} times"
    assert explored.attrs["n_states"] >= cat.attrs["n_states"]


def test_the_walks_counts_are_the_regression_tables(explored_n3, explored_n4):
    assert_walk_counts(3, explored_n3[1])
    assert_walk_counts(4, explored_n4[1])


@pytest.mark.slow  # two minutes of walk on two cores
def test_the_n6_walks_counts_are_the_regression_tables(client, tmp_path):
    result = run_exploration(Scene(n=6, width=2.65), tmp_path / "e", client=client,
                             saddles=False, escape=False, gamma_star=False)
    assert_walk_counts(6, result)


def test_n4_explored_catalog_holds_the_stored_saturated_campaign(explored_n4):
    path, result = explored_n4
    assert result.closed and result.n_failed == 0
    assert_holds_reference(N4, path, "n4_w2.65_saturated_campaign.npz")


def test_a_campaign_on_the_explored_store_finds_nothing_outside_it(explored_n4, client, tmp_path):
    import shutil
    path, _ = explored_n4
    copy = tmp_path / "copy"
    shutil.copytree(path, copy)
    before = open_catalog(copy)
    run_campaign(None, copy, client=client, min_trials=3000, max_trials=3000,
                 saturation_factor=1e9)
    after = open_catalog(copy)
    assert after.attrs["trials_done"] == 3000
    assert after.attrs["n_states"] == before.attrs["n_states"]  # no state outside the catalog
    origin = after.states["origin"]
    assert set(origin.tolist()) <= {1, 3} and (origin == 3).any()  # explored, or both
    for k in ("positions", "eigenvalues", "explored", "gamma_star"):
        assert np.array_equal(after.states[k], before.states[k], equal_nan=True), k
    assert (after.states["first_trial"][origin == 3] >= 0).all()
    from mspackings.workflows.report import completeness
    c = completeness(after)
    assert c["sampled_only"] == [] and c["trials"] == 3000
    assert c["missing_mass_below_95"] == pytest.approx(3.0 / 3000, rel=0.01)


def test_every_stored_state_is_ms_at_the_scene_gamma_with_forces_below_fmax(explored_n4):
    path, _ = explored_n4
    cat = open_catalog(path)
    for s in range(cat.attrs["n_states"]):
        a = analyze(N4, cat.states["positions"][s])
        assert a.stable, (s, a.reason)
        assert a.max_force < N4.fmax, (s, a.max_force)
        # gamma* is where the state stops existing going up from gamma_min: above the scene's
        assert cat.states["gamma_star"][s] > N4.gamma, s


def test_every_vertex_below_the_ceiling_is_carried_and_every_state_has_a_source(explored_n4):
    path, _ = explored_n4
    e = open_catalog(path).explore
    kinds = np.array(VERTEX_KINDS)[e["vertex_kind"]]
    carried = kinds != "ceiling"
    assert np.isin(["ms", "marginal", "unstable"], kinds).all()
    assert (e["vertex_state"][carried] != NOT_CARRIED).all()
    assert (e["vertex_state"][~carried] == NOT_CARRIED).all()
    # MS vertices carry to MS soft states here (N = 4 at gamma = 1.85e-3: none is lost)
    assert (e["vertex_state"][kinds == "ms"] >= 0).all()
    assert CARRIED_NOT_MS not in e["vertex_state"][kinds == "ms"]


def test_transition_graph_recounts_the_skeleton(explored_n4):
    path, _ = explored_n4
    cat = open_catalog(path)
    e = cat.explore
    g = transition_graph(e["edges"], e["vertex_state"], cat.attrs["n_states"])
    assert g.number_of_nodes() == cat.attrs["n_states"]
    moves = {}
    for source, dropped, target, added in e["edges"]:
        s, t = e["vertex_state"][source], e["vertex_state"][target]
        assert dropped in e["vertex_active"][source] and added in e["vertex_active"][target]
        if s >= 0 and t >= 0 and s != t:
            key = (min(s, t), max(s, t))
            moves[key] = moves.get(key, 0) + 1
    assert {(min(a, b), max(a, b)): d for a, b, d in g.edges(data="moves")} == moves
    assert g.number_of_edges() > 0


def test_stored_saddles_are_index_1_points_above_the_states_they_join(explored_n4):
    path, _ = explored_n4
    cat = open_catalog(path)
    e = cat.explore
    rows, energy = e["saddle_states"], e["saddle_energy"]
    assert len(rows) == cat.attrs["explore"]["n_saddles"] > 0
    d, m = np.asarray(N4.diameters), np.asarray(N4.masses)
    state_energy = [naive.energy(x, d, m, N4.width, N4.gamma) for x in cat.states["positions"]]
    compared = 0
    for (searched, *sides), u, x in zip(rows, energy, e["saddle_positions"]):
        # the energy against the plain formula, summed in another order: about 30 terms, each
        # at most about 0.02 here (m g y with g = gamma), rounded to 1e-16 of it: 1e-15 is 10x
        assert u == pytest.approx(naive.energy(x, d, m, N4.width, N4.gamma), rel=0, abs=1e-15)
        lam = np.linalg.eigvalsh(hessian(N4, x, contact_force=0.0))
        assert (lam < -NEGATIVE_TOL * np.abs(lam).max()).sum() == 1  # index 1, the search's rule
        for s in sides:
            # damped dynamics from a saddle only lose energy. A state's stored packing is
            # another packing of it; without rattlers it is the same minimum (its energy to
            # F^2 / lambda), while a rattler may rest higher in its cage there, so those states
            # are left out
            if s >= 0 and not cat.states["rattlers"][s].any():
                assert state_energy[s] < u
                compared += 1
    assert compared > len(rows)  # most sides were compared
    # one row per transition: no two rows join the same states at the same energy
    for a in range(len(rows)):
        for b in range(a):
            if sorted(rows[a][1:]) == sorted(rows[b][1:]):
                assert abs(energy[a] - energy[b]) > SAME_SADDLE_ENERGY
    # every stored row is a saddle the search finds again from the state it names
    for searched in sorted(set(rows[:, 0].tolist()))[:3]:
        found = saddles_of(N4, cat.states["positions"][searched])
        at = rows[:, 0] == searched
        for u, x in zip(energy[at], e["saddle_positions"][at]):
            assert any(np.abs(f.positions - x).max() < 1e-12 and f.energy == u for f in found)
    # the transition graph joins exactly the pairs of states the saddles join
    graph = stored_transitions(cat)
    pairs = {tuple(sorted(r[1:])) for r in rows.tolist() if min(r[1:]) >= 0 and r[1] != r[2]}
    assert {tuple(sorted((a, b))) for a, b, k in graph.edges(data="saddles") if k} == pairs
    for a, b, data in graph.edges(data=True):
        if data["saddles"]:
            assert data["barrier"][a] == data["saddle_energy"] - graph.nodes[a]["energy"]


@pytest.mark.slow  # a walk on a cluster
def test_keys_from_the_trace_task_are_the_walkers_and_give_the_same_walk():
    from mspackings.enumerate.hard import Walker, seed_vertex, trace_jobs, walk
    from mspackings.workflows._explore_tasks import trace_task
    plain = walk(N3, [seed_vertex(N3)], mirror=True)
    keyed = Walker(N3, plain.ceiling, True)
    keyed.add_seed(seed_vertex(N3))
    while not keyed.closed:
        vid = keyed.next_vertex
        jobs, _ = trace_jobs(keyed, vid, 1)
        batch = trace_task(N3.to_dict(), keyed.ceiling, True, jobs)
        assert (batch.first_vertex, batch.end_vertex) == (vid, vid + 1)
        for row in range(len(batch)):
            if batch.status[row] == 0:
                assert batch.key[row] == keyed.key(batch.vertex(row))
        assert keyed.process_batch(batch)
    assert len(keyed.vertices) == len(plain.vertices) and list(keyed.edges) == list(plain.edges)
    for a, b in zip(keyed.vertices, plain.vertices):
        assert np.array_equal(a.positions, b.positions) and a.active == b.active


def test_a_restored_saddle_table_knows_its_rows():
    x = np.zeros((2, 2))
    rows = SaddleRows()
    assert rows.add(0, (1, 2), 0.5, x) and rows.add(1, (2, 1), 0.25, x)
    assert not rows.add(2, (2, 1), 0.5 + 0.1 * SAME_SADDLE_ENERGY, x)  # the same transition
    again = restore_saddles({"saddle_states": np.array(rows.states),
                             "saddle_energy": np.array(rows.energy),
                             "saddle_positions": np.array(rows.positions)})
    assert not again.add(3, (1, 2), 0.25, x)
    assert again.add(3, (1, 2), 0.25 + 10 * SAME_SADDLE_ENERGY, x)
    assert again.add(3, (1, 3), 0.5, x)  # another pair at that energy
    assert len(again) == 4 and again.states[-1] == (3, 1, 3)


def test_report_of_an_explored_store_before_any_trial(explored_n4, tmp_path):
    import json
    from mspackings.workflows import report
    path, result = explored_n4
    summary = report.report(path, tmp_path / "rep")
    c = summary["completeness"]
    assert c["walk_closed"] and c["vertices"] == result.n_vertices and c["edges"] == result.n_edges
    assert c["states"] == c["explored_only"] == result.n_states and c["trials"] == 0
    assert "saturation.png" not in summary["figures"] and "gamma_star_catalog.png" in summary["figures"]
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "walk closed" in text and "explored only" in text
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["states_sampled"] == 0


def test_columns_a_killed_commit_rewrote_are_read_from_what_was_committed(explored_n4, tmp_path):
    """A commit rewrites first_trial, explored and gamma* whole before its attributes; after a
    kill in between, readers must not trust them (they come from the trial log and the
    committed walk)."""
    import shutil
    import zarr
    path, _ = explored_n4
    copy = tmp_path / "copy"
    shutil.copytree(path, copy)
    before = open_catalog(copy)
    group = zarr.open_group(str(copy), mode="r+", use_consolidated=False)
    s = before.attrs["n_states"]
    group["states"]["explored"][:] = np.zeros(s, dtype=bool)      # what a killed commit may leave
    group["states"]["first_trial"][:] = np.arange(s) + 10**6
    group["explore"]["vertex_state"][:] = -1 * np.ones_like(group["explore"]["vertex_state"][:])
    after = open_catalog(copy)
    assert (after.states["first_trial"] == -1).all()                # no trial yet
    # vertex_state rows are rewritten on every carry commit too: the explored flags then come
    # from the committed escape record and the rows below n_carried, here all overwritten
    assert not np.array_equal(after.states["explored"], before.states["explored"])
    group["explore"]["vertex_state"][:] = before.explore["vertex_state"]
    again = open_catalog(copy)
    assert np.array_equal(again.states["explored"], before.states["explored"])
    assert np.array_equal(again.states["gamma_star"], before.states["gamma_star"], equal_nan=True)


def test_an_exploration_of_format_3_is_read_reported_and_sampled_in_its_format(explored_n3,
                                                                               tmp_path, env):
    import shutil

    import zarr
    from mspackings.workflows.report import completeness
    store = tmp_path / "old"
    shutil.copytree(explored_n3[0], store)
    group = zarr.open_group(str(store), mode="r+", use_consolidated=False)
    for name in ("saddle_states", "saddle_energy", "saddle_positions"):
        del group["explore"][name]
    e = dict(group.attrs["explore"])
    e["n_saddles"] = e.pop("saddles_found")  # what /3 counted under that name
    group.update_attributes({"explore": e, "format": "mspackings-catalog/3"})
    cat = open_catalog(store)
    c = completeness(cat)
    assert c["saddles"] is None and c["saddles_found"] == e["n_saddles"] > 0
    assert c["states"] == explored_n3[1].n_states and c["walk_closed"]
    cli("campaign", str(store), "--min-trials", "64", "--max-trials", "64", "-q", env=env,
        check=0)
    again = open_catalog(store)
    assert again.attrs["format"] == "mspackings-catalog/3" and again.attrs["trials_done"] == 64
    assert "saddle_energy" not in group["explore"]


def test_explore_refuses_a_vibrated_or_older_store_without_touching_it(tmp_path, env):
    import zarr
    from mspackings.enumerate import Vibrated
    from mspackings.workflows import FORMAT

    def tree(p):
        return {str(f.relative_to(p)): f.read_bytes() for f in sorted(p.rglob("*")) if f.is_file()}

    store = tmp_path / "v"
    run_exploration(N3, store, workers=1, max_vertices=2, escape=False, gamma_star=False)
    group = zarr.open_group(str(store), mode="r+", use_consolidated=False)
    group.update_attributes({"protocol": Vibrated(small_diameter=4.0).to_dict()})
    before = tree(store)
    proc = cli("explore", str(store), env=env)
    assert proc.returncode == 2 and "deposition stores only" in proc.stderr, proc.stderr
    assert tree(store) == before
    group.update_attributes({"protocol": {"name": "deposition"}, "format": "mspackings-catalog/3"})
    before = tree(store)
    proc = cli("explore", str(store), env=env)
    assert proc.returncode == 2 and FORMAT in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert tree(store) == before


# --- the run: workers, resumes, kills ---------------------------------------------------------

def test_worker_count_and_chunk_size_do_not_change_the_store(explored_n3, tmp_path):
    path, _ = explored_n3
    one = tmp_path / "one"
    run_exploration(N3, one, workers=1, chunk=1000, commit_interval=1000)
    assert_same_store(path, one)


@pytest.mark.slow  # a scheduler and two workers started by hand: 31 s
def test_an_external_scheduler_with_two_workers_gives_the_same_store(explored_n3, tmp_path, env):
    path, _ = explored_n3
    with external_cluster(tmp_path, env) as address:
        proc = cli("explore", str(tmp_path / "ext"), "--n", "3", "--width", "2.65",
                   "--scheduler", address, "--json", "-q", env=env, check=0)
    assert json.loads(proc.stdout)["closed"]
    assert_same_store(path, tmp_path / "ext")


@pytest.mark.parametrize("point", [
    pytest.param("before-arrays", marks=pytest.mark.slow), "after-arrays",
    pytest.param("after-attrs", marks=pytest.mark.slow)])
def test_kill_at_a_commit_point_then_resume_gives_the_same_store(explored_n3, tmp_path, env, point):
    path, _ = explored_n3
    store = tmp_path / "k"
    args = ("explore", str(store), "--n", "3", "--width", "2.65", "--chunk", "16",
            "--commit-interval", "0", "-q")
    killed = cli(*args, env={**env, "MSPACKINGS_KILL_AT": f"{point}:3"})
    assert killed.returncode == -9
    assert open_catalog(store).attrs["n_commits"] >= 1
    cli(*args, env=env, check=0)
    assert_same_store(path, store)


@pytest.mark.slow  # a kill and a resume
def test_a_kill_inside_the_saddle_stage_then_resume_gives_the_same_store(explored_n3, tmp_path,
                                                                          env):
    path, _ = explored_n3
    args = ("--n", "3", "--width", "2.65", "--chunk", "16", "--commit-interval", "0", "-q")
    upto_carry = tmp_path / "c"
    cli("explore", str(upto_carry), *args, "--no-saddles", "--no-escape", "--no-gamma-star",
        env=env, check=0)
    # the walk's and the carry's commits and the last one: the full run's next commits are
    # the saddle stage's, one a state searched from
    c = open_catalog(upto_carry).attrs["n_commits"]
    store = tmp_path / "k"
    killed = cli("explore", str(store), *args, env={**env, "MSPACKINGS_KILL_AT": f"after-arrays:{c + 2}"})
    assert killed.returncode == -9
    e = open_catalog(store).attrs["explore"]
    assert 0 < e["saddle_searched"] < open_catalog(path).attrs["n_states"]  # inside the stage
    assert e["n_saddles"] > 0  # with saddle rows committed, and more written past them
    cli("explore", str(store), *args, env=env, check=0)
    assert_same_store(path, store)


@pytest.mark.slow  # many kills and resumes
def test_kill_9_at_random_moments_loses_nothing_committed(explored_n3, tmp_path, env):
    path, _ = explored_n3
    store = tmp_path / "r"
    args = [*COMMAND, "explore", str(store), "--n", "3", "--width", "2.65", "--chunk", "16",
            "--commit-interval", "0", "-q"]
    rng = random.Random(7)
    seen = (0, 0)
    for _ in range(2):
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(3.0, 9.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if (store / "zarr.json").exists():
            e = open_catalog(store).attrs["explore"]
            now = (e["vertices_done"], e["n_vertices"])
            assert now >= seen
            seen = now
    cli(*args[3:], env=env, check=0)
    assert_same_store(path, store)


def test_an_open_walk_reports_its_frontier_and_this_runs_rate(tmp_path):
    from mspackings.workflows._cli_jobs import _open_walk_line
    store = tmp_path / "o"
    first = run_exploration(N3, store, workers=1, max_vertices=20, saddles=False,
                            escape=False, gamma_star=False)
    assert first.stopped == "max-vertices" and not first.closed
    assert first.frontier == first.n_vertices - first.vertices_done > 0
    assert first.run_vertices_done == first.vertices_done > 0
    assert 0 < first.frontier_seconds < math.inf and "would take about" in _open_walk_line(first)
    # a resumed run's rate counts only the vertices it processed in its own walk time
    again = run_exploration(None, store, workers=1, max_vertices=40, saddles=False,
                            escape=False, gamma_star=False)
    assert again.run_vertices_done == again.vertices_done - first.vertices_done > 0
    assert again.frontier_seconds == pytest.approx(
        again.frontier * again.walk_seconds / again.run_vertices_done)
    idle = dataclasses.replace(again, run_vertices_done=0)
    assert math.isnan(idle.frontier_seconds) and "no rate" in _open_walk_line(idle)
    assert idle.to_dict()["frontier_seconds"] is None


def test_sampled_only_states_are_reported_and_seed_a_further_walk(explored_n4, client, tmp_path,
                                                                  env):
    store = tmp_path / "s"
    first = run_exploration(N4, store, client=client, max_vertices=3, escape=False,
                            gamma_star=False)
    assert first.stopped == "max-vertices" and not first.closed
    sampling = cli("campaign", str(store), "--min-trials", "2000", "--max-trials", "2000",
                   "--saturation-factor", "1e9", "-q", env=env, check=0)
    cat = open_catalog(store)
    sampled_only = np.flatnonzero(cat.states["origin"] == 2)
    assert sampled_only.size > 0
    assert "WARNING" in sampling.stderr and "outside the explored catalog" in sampling.stderr
    # a walk still capped at 3 vertices: the seeds made from the sampled states carry to them
    capped = cli("explore", str(store), "--max-vertices", "3", "--no-escape", "--no-gamma-star",
                 "-q", env=env, check=0)
    assert "WARNING" not in capped.stderr
    assert re.search(r"open walk: \d+ of \d+ vertices processed, frontier [1-9]", capped.stdout)
    after = open_catalog(store)
    assert after.attrs["explore"]["seeded_states"] == sampled_only.tolist()
    assert (after.states["origin"][sampled_only] == 3).all()
    final = run_exploration(None, store, client=client, escape=False, gamma_star=False)
    assert final.closed and final.sampled_only == ()
    assert final.n_states >= 17 and final.n_vertices == explored_n4[1].n_vertices


# --- degenerate and bad input -----------------------------------------------------------------

def test_a_degenerate_scene_is_walked_counted_and_carried(client, tmp_path):
    """Equal disks, width 3 diameters: three disks fill the floor exactly (seven constraints
    for six unknowns), so seeds and traces end on degenerate points; the walk must count
    them and stop, and the soft relaxation of those points still finds the soft states."""
    scene = Scene(n=4, width=3.0, ratio=1.0)
    store = tmp_path / "d"
    result = run_exploration(scene, store, client=client, escape=False, gamma_star=False)
    assert result.closed
    assert result.n_degenerate > 0
    cat = open_catalog(store)
    assert cat.attrs["explore"]["n_dead_ends"] == result.n_degenerate + result.n_failed
    for s in range(cat.attrs["n_states"]):
        assert analyze(scene, cat.states["positions"][s]).stable
    sampled = tmp_path / "sampled"
    run_campaign(scene, sampled, client=client, min_trials=400, max_trials=400,
                 saturation_factor=1e9)
    samples = open_catalog(sampled)
    for s in range(samples.attrs["n_states"]):
        assert find_state(scene, cat, samples.states["positions"][s], samples.states["rattlers"][s],
                          samples.states["eigenvalues"][s]), f"sampled state {s} not explored"


def test_bad_input_is_one_line_exit_2_and_changes_nothing(explored_n3, tmp_path, env):
    path, _ = explored_n3
    before = store_arrays(path)
    for args in (["--n", "0"], ["--ceiling", "0.5"], ["--seeds", "0"], ["--width", "abc"]):
        proc = cli("explore", str(tmp_path / "new"), *args, env=env)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, (args, proc.stderr)
        assert proc.stderr.startswith("mspackings: error:")
        assert not (tmp_path / "new").exists()
    proc = cli("explore", str(path), "--width", "3.0", env=env)
    assert proc.returncode == 2 and "width" in proc.stderr
    (tmp_path / "file").write_text("x")
    assert cli("explore", str(tmp_path / "file"), env=env).returncode == 2
    assert_same_snapshot(before, store_arrays(path))


@pytest.mark.slow
def test_n5_explored_catalog_holds_the_stored_saturated_campaign(client, tmp_path):
    """N = 5, width 2.65: every state of a saturated campaign (seed 0, run to the 10x rule,
    stored in ``data/n5_w2.65_saturated_campaign.npz`` by ``data/saturated_reference.py``) is
    in the explored catalog exactly once; the campaign shares no code with the walk."""
    scene = Scene(n=5, width=2.65)
    store = tmp_path / "e"
    result = run_exploration(scene, store, client=client)
    assert_walk_counts(5, result)
    assert_holds_reference(scene, store, "n5_w2.65_saturated_campaign.npz")
