"""Experiments: measured packings in, simulated packings out, the vibrated-bed protocol."""

import json
import math
import os
import subprocess
import sys

import naive
import numpy as np
import pytest

from mspackings.enumerate import (STANDARD_GRAVITY, VIBRATED_TIME_STEP_FRACTION, Scene, Vibrated,
                                  random_start, relax, run_chain, run_vibrated, time_step,
                                  trial_rng, vibrate_cycle)
from mspackings.enumerate import kernels_for
from mspackings.graphs import distance
from mspackings.stability import analyze
from mspackings.workflows import open_catalog, run_campaign
from mspackings.workflows._experiment import UNUSABLE, export_packings, import_measured

SCENE = Scene(n=4, width=2.65)
VIB = Vibrated(small_diameter=4.0, chains=3)


def cli(*args, check=None):
    exe = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())"]
    proc = subprocess.run(exe + [str(a) for a in args], capture_output=True, text=True, timeout=300)
    if check is not None:
        assert proc.returncode == check, proc.stderr
    return proc


# --- the vibrated protocol ------------------------------------------------------------------
def test_time_unit_and_amplitudes():
    scene = Scene(n=4, width=2.65, gamma=1.85e-3)
    t0 = VIB.time_unit(scene)
    assert t0 == pytest.approx(math.sqrt(1.85e-3 * 4e-3 / STANDARD_GRAVITY), rel=1e-15)
    shake, rest, tap = VIB.stages(scene)
    # back to physical units: A sigma_s (2 pi f)^2 / g is the peak acceleration asked for
    for (name, amp, omega, steps, dt), f, accel, seconds in ((shake, 50, 10.0, 0.1), (tap, 400, 0.5, 0.5)):
        assert omega / t0 == pytest.approx(2 * math.pi * f)
        assert amp * 4e-3 * (2 * math.pi * f) ** 2 / STANDARD_GRAVITY == pytest.approx(accel)
        # a whole number of periods (5 and 200 here), in steps no longer than the protocol's
        assert steps * dt * t0 == pytest.approx(seconds, rel=1e-12)
        dt_max = time_step(scene, VIBRATED_TIME_STEP_FRACTION)  # 1/20 of the shortest period
        assert dt_max * (1 - 1.0 / steps) < dt <= dt_max
    assert rest[1] == 0.0 and rest[4] == time_step(scene, VIBRATED_TIME_STEP_FRACTION)
    assert rest[3] * rest[4] * t0 == pytest.approx(0.4, rel=1e-3)
    # stage lengths round to whole periods; less than one period is refused in one line
    odd = Vibrated(small_diameter=4.0, shake_seconds=0.104).stages(scene)[0]
    assert odd[3] * odd[4] * t0 == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="shake_seconds: 0.005 s at 50 Hz is less than one period"):
        Vibrated(small_diameter=4.0, shake_seconds=0.005).stages(scene)
    with pytest.raises(ValueError, match="small_diameter"):
        Vibrated(small_diameter=0.0)
    with pytest.raises(ValueError, match="chains"):
        Vibrated(small_diameter=4.0, chains=0)
    # a cycle too long to run (stages of hours, or a tiny gamma) is refused in one line
    with pytest.raises(ValueError, match="small_diameter: a cycle of"):
        Vibrated(small_diameter=4.0, rest_seconds=1e5).stages(scene)


def _floor_energy_balance(dt, start):
    scene = Scene(n=4, width=2.65, damping=0.0)
    k = kernels_for(scene)
    pos = start.copy()
    pos[:, 1] -= pos[:, 1].min() - 0.5  # the lowest disk touches the floor
    vel = np.zeros_like(pos)
    d, m = scene.diameters, scene.masses
    e0 = naive.energy(pos, d, m, scene.width, scene.gravity)  # independent of the kernels
    amp, omega, phase = 0.05, 0.6, 0.3
    steps = int(round(60.0 / dt))
    work, e1 = k.vibrate(pos, vel, scene.params, dt, steps, amp, omega, phase)
    # the floor at y_f is the plain model with every disk lowered by y_f, plus m g y_f each
    y_f = amp * (math.sin(omega * steps * dt + phase) - math.sin(phase))
    shifted = pos - [0.0, y_f]
    e1_ref = (naive.energy(shifted, d, m, scene.width, scene.gravity) + y_f * scene.gravity * m.sum()
              + 0.5 * float(np.sum(m[:, None] * vel ** 2)))
    assert e1 == pytest.approx(e1_ref, rel=1e-12, abs=1e-15)
    return e1_ref - e0, work


def test_vibrated_floor_is_the_only_energy_source():
    # without damping the energy gained equals the work of the floor: within 2 % of that work
    # at dt = 0.01 from every start, and less, summed over 20 starts (drawn by the literal
    # sampler), at dt = 0.01 than at 0.04. The order of the error is not established, and this
    # test does not claim it: one trajectory's error scatters by a factor of ten either way
    # between time steps, and the sum over 60 starts fell 4.4, 1.4 and 4.0 times per halving
    # from dt = 0.04 to 0.005 (60 time units), while over 5 time units it grew from 0.02 to
    # 0.01 (an open question about the floor's work accounting, not about deposition). The
    # line, 2 over two halvings, only asks that the error falls.
    scene = Scene(n=4, width=2.65, damping=0.0)
    rng = np.random.default_rng(12)
    errors = {0.04: 0.0, 0.01: 0.0}
    for _ in range(20):
        start = naive.rejection_start(rng, scene.diameters, scene.width, scene.height)
        for dt in errors:
            gain, work = _floor_energy_balance(dt, start)
            assert abs(work) > 1e-3
            errors[dt] += abs(gain - work)
            if dt == 0.01:
                assert abs(gain - work) < 0.02 * abs(work)
    assert errors[0.01] < errors[0.04] / 2
    # a still floor: conserved without damping, never gained with it
    for damping in (0.0, 0.25):
        scene = Scene(n=4, width=2.65, damping=damping)
        k = kernels_for(scene)
        pos = random_start(scene, trial_rng(4, 2))
        vel = np.zeros_like(pos)
        e0 = k.potential_energy(pos, scene.params)
        work, e1 = k.vibrate(pos, vel, scene.params, 0.01, 5000, 0.0, 1.0, 0.0)
        assert work == 0.0
        if damping == 0.0:
            assert e1 == pytest.approx(e0, rel=1e-4)
        else:
            assert e1 < e0


def test_floor_is_continuous_across_stage_boundaries():
    # the energy a stage ends with (floor where it is then) is the energy the next starts with
    # (floor at y = 0): the floor ends every stage at y_f = 0. A floor that jumped would change
    # the energy of the floor springs; a bed resting on the floor (Gamma 0.8 lifts nothing)
    # shows it (the old stage lengths: a jump of 2e-4 sigma_s, 1e-5 of the energy)
    scene = Scene(n=4, width=2.65)
    start = relax(scene, random_start(scene, trial_rng(3, 1))).positions
    gentle = Vibrated(small_diameter=4.0, max_steps=1, shake_acceleration=0.8,
                      tap_acceleration=0.8)
    log = []
    vibrate_cycle(scene, start, gentle, trial_rng(5, 0), energy_log=log)
    for (_, _, _, after), (_, _, before, _) in zip(log, log[1:]):
        assert before == pytest.approx(after, rel=1e-13)
    # without damping each stage's energy gain is the floor's work, to O(dt^2), over the cycle
    scene = Scene(n=4, width=2.65, damping=0.0)
    mismatch = []
    for dt in (0.02, 0.01):
        log = []
        vibrate_cycle(scene, start, Vibrated(small_diameter=4.0, time_step=dt, max_steps=1),
                      trial_rng(5, 0), energy_log=log)
        assert [row[0] for row in log] == ["shake", "rest", "tap"]
        shake_work = log[0][1]
        assert abs(shake_work) > 1e-3  # the shake throws the bed
        mismatch.append(sum(abs(after - before - work) for _, work, before, after in log))
    assert mismatch[1] < 0.02 * abs(shake_work)
    assert mismatch[1] < mismatch[0] / 3  # second order in dt


def test_vibrated_chains_reproducible_and_stable():
    a = run_vibrated(SCENE, 11, 4, VIB)
    b = run_vibrated(SCENE, 11, 4, VIB)
    assert np.array_equal(a.trial, np.arange(12))
    assert np.array_equal(a.positions, b.positions)
    # a chain split at any cycle continues bit-identically from its end packing
    first, end = run_chain(SCENE, 11, 1, range(2), VIB)
    rest, _ = run_chain(SCENE, 11, 1, range(2, 4), VIB, start=end)
    assert np.array_equal(np.concatenate([first.positions, rest.positions]), a.positions[1::3])
    assert np.array_equal(rest.trial, [7, 10])
    assert a.converged.all()
    stable = [analyze(SCENE, p) for p in a.positions]
    assert sum(s.stable for s in stable) >= 10
    for s, p in zip(stable, a.positions):  # every MS packing is in force balance
        if s.stable:
            assert s.max_force < SCENE.fmax
    # the shake moves the bed: successive cycles of a chain are not all one packing
    assert len({tuple(np.round(np.sort(p[:, 1]), 6)) for p in a.positions[0::3]}) > 1
    log = []
    vibrate_cycle(SCENE, a.positions[0], VIB, trial_rng(0, 0), energy_log=log)
    assert [row[0] for row in log] == ["shake", "rest", "tap"]
    assert log[0][1] > 0 and log[1][1] == 0.0  # energy comes in while shaking, none at rest
    with pytest.raises(ValueError, match="start"):
        run_chain(SCENE, 11, 0, range(2, 3), VIB)
    with pytest.raises(ValueError, match="chain"):
        run_chain(SCENE, 11, 3, range(2), VIB)


def test_vibrated_campaign_same_catalog_any_split(tmp_path):
    ref = tmp_path / "ref.zarr"
    run_campaign(SCENE, ref, seed=2, protocol=VIB, workers=2, batch_size=4, max_trials=40,
                 min_trials=0)
    # one worker, other batch sizes, resumed at a multiple of K and in the middle of a cycle
    other = tmp_path / "other.zarr"
    run_campaign(SCENE, other, seed=2, protocol=VIB, workers=1, batch_size=7, max_trials=13,
                 min_trials=0)
    run_campaign(None, other, workers=1, batch_size=2, max_trials=21, min_trials=0)
    run_campaign(None, other, workers=2, batch_size=5, max_trials=40, min_trials=0)
    a, b = open_catalog(ref), open_catalog(other)
    assert a.attrs["protocol"] == VIB.to_dict() and a.attrs["trials_done"] == 40
    for group in ("states", "trials"):
        for name in getattr(a, group):
            assert np.array_equal(getattr(a, group)[name], getattr(b, group)[name],
                                  equal_nan=name != "graph_key"), name
    assert b.commits["chain_positions"].shape == (b.attrs["n_commits"], 3, 4, 2)
    # the store's trial log agrees with the library run trial for trial
    direct = run_vibrated(SCENE, 2, 14, VIB)
    ms = [analyze(SCENE, p).stable for p in direct.positions[:40]]
    assert np.array_equal(a.trials["state"] >= 0, ms)


# --- export and import -----------------------------------------------------------------------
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
        assert d[j] < 1e-4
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
    assert np.allclose(ca.states["positions"], cb.states["positions"], atol=1e-12, rtol=0)
    assert np.array_equal(ca.trials["state"], cb.trials["state"])
    cli("compare", tmp_path / "a.zarr", simulated, "--out", tmp_path / "cmp", check=0)
    out = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert out["k_star"] == out["states_a"] == out["states_b"]
    assert out["rms"] < 1e-12 and out["all_disks"]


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


def test_vibrated_kill_between_arrays_and_attributes_then_resume(tmp_path):
    # the chain packings are stored per commit: a kill after the arrays but before the
    # attributes leaves a newer row that the resume must not use
    base = ["--n", "4", "--width", "2.65", "--protocol", "vibrated", "--small-diameter", "4",
            "--chains", "3", "--seed", "6", "--batch-size", "2", "--max-trials", "30",
            "--min-trials", "0", "--workers", "1", "--commit-interval", "0", "-q"]
    ref, store = tmp_path / "ref.zarr", tmp_path / "k.zarr"
    cli("campaign", ref, *base, check=0)
    env = {**os.environ, "MSPACKINGS_KILL_AT": "after-arrays:3"}
    exe = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())"]
    killed = subprocess.run(exe + ["campaign", str(store), *base], env=env, capture_output=True,
                            timeout=300)
    assert killed.returncode == -9
    cat = open_catalog(store)
    assert cat.attrs["n_commits"] == 2 and 0 < cat.attrs["trials_done"] < 30
    cli("campaign", store, "--workers", "1", "--max-trials", "30", "--min-trials", "0", "-q",
        check=0)
    a, b = open_catalog(ref), open_catalog(store)
    assert a.attrs["trials_done"] == b.attrs["trials_done"] == 30
    assert np.array_equal(a.trials["state"], b.trials["state"])
    assert np.array_equal(a.states["positions"], b.states["positions"])


def test_compare_sampling_level_matches_two_independent_campaigns(simulated, tmp_path):
    # two campaigns of one scene and protocol differ by sampling alone: their rms must be of
    # the size compare's estimate from the halves of each catalog predicts
    other = tmp_path / "other.zarr"
    run_campaign(SCENE, other, seed=11, workers=1, batch_size=64, max_trials=1500, min_trials=0)
    from mspackings.workflows.report import compare
    result = compare(other, simulated)
    assert result["k_star"] >= result["states_a"] - 2
    assert result["rms_sampling"] / 3 < result["rms"] < 3 * result["rms_sampling"]


def test_vibrated_benchmark_runs_and_reports_each_table():
    import io

    from mspackings.workflows import bench
    out = io.StringIO()
    bench.vibrated(cycles=11, out=out)
    text = out.getvalue()
    for needle in ("[cost]", "N=4: vibrated", "N=7: vibrated", "TV between the two time steps",
                   "lag  10:", "independent:"):
        assert needle in text, text
