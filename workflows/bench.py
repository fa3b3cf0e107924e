"""Benchmarks: ``python -m mspackings.workflows.bench WHAT [--trials T]``, WHAT one of the below.

``deposit``: side by side in one process, trials per second of the engine (a campaign's batch,
classification included) and of the plain baseline (:mod:`._baseline`) for N = 3, 5, 7, 10 and
their ratios; where an N = 7 trial's time goes (start, dynamics, classification); ns per step
for N = 3, 7, 15, 30; then, at N = 7 (width 4.25314, gamma 1.85e-3, fmax 1e-14), the outcome
agreement of the Newton finish with plain MD and the table of error against run time for the
force threshold.

``timestep``: error against run time for the time step: the state distribution at dt = 0.05,
0.111, 0.157 and 0.222 (N = 5, width 2.65, height 6; ``--trials`` per dt, default 100,000),
chi-square and total-variation distance against dt = 0.05.

``change --before FOLDER [--scene n5|n7]``: the state distribution of this engine against an
earlier commit's (its ``enumerate/`` unpacked in FOLDER), each on a seed of its own, for a
change that alters trajectories: chi-square and total-variation distance (N = 5 width 2.65
height 6 with 150,000 trials, N = 7 in the square cell with 100,000 by default).

``scaling``: trials per second of a campaign on 1 and on 2 local workers (N = 7), and the share
of wall time the client spends merging and committing.

``vibrated``: the vibrated-bed protocol (N = 4 and 7): ms per cycle against ms per deposition
trial, the time step's effect on the state distribution (``--trials``: cycles per chain), and the
correlation of the states along a chain.

Timings are medians over interleaved chunks (the machines are shared and noisy); ratios are
what to quote.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mspackings.enumerate import (VIBRATED_TIME_STEP_FRACTION, Deposition, Scene, Vibrated,
                                  random_start, relax, run_trials, run_vibrated, time_step,
                                  trial_rng)
from mspackings.stability import SpectrumIndex, analyze

from .cli import BENCHMARKS
from ._baseline import BASELINE_DT, plain_relax

SCENE = Scene(n=7, width=4.25314, gamma=1.85e-3, fmax=1e-14)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}; {os.cpu_count()} logical cores; Python {platform.python_version()}; {platform.system()}"


def _baseline_trial(scene, start):
    pos = start.copy()
    return pos, plain_relax(pos, scene.diameters, scene.masses, scene.width, scene.gravity,
                            scene.wall_energy, scene.damping, scene.fmax, BASELINE_DT, 4_000_000)


#: Scenes of the speed table, (n, width, height or None for the scene's default, fmax).
#: N = 10 needs a taller start box than the default (whose start is accepted at a rate below
#: 1e-6), and with it an fmax above the double-precision floor of that box.
SPEED_SCENES = ((3, 2.65, None, 1e-14), (5, 2.65, None, 1e-14), (7, 4.25314, None, 1e-14),
                (10, 4.25314, 12.0, 2e-14))
#: Scenes of the ns-per-step table (tall start boxes at large N, fmax at the box's floor).
STEP_SCENES = ((3, 2.65, None, 1e-14), (7, 4.25314, None, 1e-14), (15, 6.0, 20.0, 1e-13),
               (30, 8.0, 40.0, 3e-13))


def _scene(n, width, height, fmax, **extra):
    return Scene(n=n, width=width, fmax=fmax, **({} if height is None else {"height": height}),
                 **extra)


def speed(trials: int = 400, repeats: int = 5, seed: int = 2009, say=print):
    """Trials per second of the engine (a campaign's batch: ``run_batch``, start, dynamics and
    classification) and of the plain baseline (``random_start`` + :func:`._baseline.plain_relax`)
    for the scenes of :data:`SPEED_SCENES`, interleaved, with their ratio (median over repeats).
    The baseline runs a tenth of the trials of each repeat (it is the slow one)."""
    from ._batch import run_batch
    say(f"\n[speed] trials per second, one core, median of {repeats} interleaved repeats; the "
        f"engine a batch of {trials} trials (classification included), the baseline {trials // 10}")
    say(f"  {'N':>3} {'engine /s':>10} {'baseline /s':>12} {'ratio':>7}   (ratio range)")
    ratios = {}
    for n, width, height, fmax in SPEED_SCENES:
        scene = _scene(n, width, height, fmax, gamma=SCENE.gamma)
        sd, pd = scene.to_dict(), Deposition().to_dict()
        run_batch(sd, pd, seed, 0, 2)
        _baseline_trial(scene, random_start(scene, trial_rng(seed, 0)))
        rate_e, rate_b = [], []
        for r in range(repeats):
            first = 1 + r * trials
            t = time.perf_counter()
            run_batch(sd, pd, seed, first, first + trials)
            rate_e.append(trials / (time.perf_counter() - t))
            t = time.perf_counter()
            for k in range(first, first + trials // 10):
                _baseline_trial(scene, random_start(scene, trial_rng(seed, k)))
            rate_b.append((trials // 10) / (time.perf_counter() - t))
        rs = [a / b for a, b in zip(rate_e, rate_b)]
        ratios[n] = statistics.median(rs)
        say(f"  {n:3d} {statistics.median(rate_e):10.1f} {statistics.median(rate_b):12.2f} "
            f"{ratios[n]:6.1f}x   ({min(rs):.1f} to {max(rs):.1f})")
    return ratios


def stages(trials: int = 400, repeats: int = 5, seed: int = 2009, say=print):
    """Where an N = 7 trial's time goes: start, dynamics, classification (median of repeats).

    The start is timed as a batch of trials with a one-step budget (the start and one force
    evaluation); the dynamics as the full batch less that; classification per converged trial.
    """
    from ._batch import _classify
    scene = SCENE
    one_step = Deposition(max_steps=1)
    run_trials(scene, seed, range(2), one_step)
    start_ms, dyn_ms, cls_ms, steps = [], [], [], []
    for r in range(repeats):
        ks = range(1 + r * trials, 1 + (r + 1) * trials)
        t = time.perf_counter()
        run_trials(scene, seed, ks, one_step)
        t_start = time.perf_counter() - t
        t = time.perf_counter()
        res = run_trials(scene, seed, ks)
        t_all = time.perf_counter() - t
        t = time.perf_counter()
        _classify(scene, res, True)
        t_cls = time.perf_counter() - t
        start_ms.append(1e3 * t_start / trials)
        dyn_ms.append(1e3 * (t_all - t_start) / trials)
        cls_ms.append(1e3 * t_cls / trials)
        steps.append(float(np.median(res.steps)))
    a, b, c = (statistics.median(x) for x in (start_ms, dyn_ms, cls_ms))
    total = a + b + c
    say(f"\n[stages] N = 7, ms per trial (median of {repeats} repeats of {trials} trials; "
        f"median {statistics.median(steps):.0f} steps at dt = {time_step(scene):.4f})")
    for name, value in (("random start", a), ("dynamics + Newton finish", b),
                        ("classification (analyze + key)", c)):
        say(f"  {name:32s} {value:7.3f} ms  {value / total:6.1%}")
    say(f"  {'total':32s} {total:7.3f} ms")


def step_cost(trials: int = 40, repeats: int = 5, seed: int = 2009, say=print):
    """ns per integrator step, engine (Newton off: steps only) against the baseline's step."""
    from mspackings.enumerate import kernels_for
    say(f"\n[step cost] ns per step (median of {repeats} repeats; the same starts for both; "
        f"engine dt = the scene's, baseline dt = {BASELINE_DT})")
    say(f"  {'N':>3} {'engine ns':>10} {'baseline ns':>12} {'ratio':>7}")
    for n, width, height, fmax in STEP_SCENES:
        scene = _scene(n, width, height, fmax)
        k, p = kernels_for(scene), scene.params
        dt = time_step(scene)
        starts = [random_start(scene, trial_rng(seed, j)) for j in range(trials)]
        count = max(1, trials // (10 if n < 15 else 4))
        e_ns, b_ns = [], []
        for _ in range(repeats):
            steps, t = 0, time.perf_counter()
            for x in starts:
                steps += k.integrate(x.copy(), np.zeros_like(x), p, dt, 4_000_000, np.inf,
                                     0.0, 1, 1, 0)[1]
            e_ns.append(1e9 * (time.perf_counter() - t) / steps)
            steps, t = 0, time.perf_counter()
            for x in starts[:count]:
                steps += _baseline_trial(scene, x)[1][1]
            b_ns.append(1e9 * (time.perf_counter() - t) / steps)
        e, b = statistics.median(e_ns), statistics.median(b_ns)
        say(f"  {n:3d} {e:10.0f} {b:12.0f} {b / e:6.2f}x")


def deposit(trials: int = 1000, out=sys.stdout):
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    scene = SCENE
    say(f"machine: {machine()}")
    say(f"scene: N={scene.n} width={scene.width} gamma={scene.gamma} fmax={scene.fmax}; "
        f"engine dt={time_step(scene):.4f} (1/10 of the wall-contact period), "
        f"baseline dt={BASELINE_DT}")
    speed(max(100, trials // 2), say=say)
    stages(max(100, trials // 2), say=say)
    step_cost(say=say)
    starts = [random_start(scene, trial_rng(2009, k)) for k in range(trials)]
    engine, plain = Deposition(), Deposition(newton=False)
    chunk = 25
    final_e = []
    for c in range(0, trials, chunk):
        final_e += [relax(scene, s, engine).positions for s in starts[c:c + chunk]]

    # 2. outcome agreement of the Newton finish with plain MD at the engine's dt
    agree = not_ms_engine = not_ms_plain = 0
    t = time.perf_counter()
    plain_res = [relax(scene, s, plain) for s in starts]
    plain_rate = trials / (time.perf_counter() - t)
    for p_final, r in zip(final_e, plain_res):
        a, q = analyze(scene, p_final), analyze(scene, r.positions)
        not_ms_engine += not a.stable
        not_ms_plain += not q.stable
        ok = (np.array_equal(a.rattlers, q.rattlers) and a.contact_set() == q.contact_set()
              and np.abs(p_final[~a.rattlers] - r.positions[~a.rattlers]).max() <= 1e-9)
        agree += ok
    say(f"\n[newton finish] plain MD at the engine's dt: {plain_rate:.1f} trials/s")
    say(f"  same contact network and non-rattler positions within 1e-9: {agree}/{trials} = {agree / trials:.4f}")
    say(f"  not MS: engine {not_ms_engine}/{trials}, plain MD {not_ms_plain}/{trials}")

    # 4. error against run time: force threshold (same trajectory, plain MD)
    say("\n[error vs run time: force threshold] plain MD, same trajectory; Delta R (non-rattlers)"
        " to the packing at fmax=1e-14")
    say(f"  {'fmax':>8} {'median dR':>11} {'max dR':>10} {'steps':>8} {'ms/trial':>9}")
    sub = starts[: min(200, trials)]
    ref = [relax(scene, s, plain).positions for s in sub]
    mobile = [~analyze(scene, p).rattlers for p in ref]  # rattler positions carry no meaning
    for fmax in (1e-6, 1e-8, 1e-10, 1e-12, 1e-14):
        sc = Scene(n=7, width=scene.width, fmax=fmax)
        t = time.perf_counter()
        res = [relax(sc, s, plain) for s in sub]
        ms = 1e3 * (time.perf_counter() - t) / len(sub)
        d = [np.linalg.norm((r.positions - p)[m]) for r, p, m in zip(res, ref, mobile)]
        say(f"  {fmax:8.0e} {np.median(d):11.2e} {np.max(d):10.2e} {np.median([r.steps for r in res]):8.0f} {ms:9.3f}")

    say("\n[error vs run time: time step] see `bench timestep` (100,000 trials per time step)")


#: Time steps of the time-step table: the baseline's, the engine's, and two larger ones.
TIME_STEPS = (0.05, 0.111, 0.157, 0.222)


def time_steps(trials: int = 100_000, seed: int = 77, out=sys.stdout):
    """Error against run time for the time step: the state distribution at each dt of
    :data:`TIME_STEPS` against the smallest's (N = 5, width 2.65, height 6; ``trials`` per dt).

    Trajectories are chaotic, so a time step is judged by the distribution of outcomes it
    gives (states by spectrum, not MS, unconverged), each dt on its own seed: a chi-square
    against dt = 0.05 with rare outcomes pooled, and the total-variation distance beside its sampling level (the median TV
    between two multinomial resamples of the reference).
    """
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    kwargs, _ = DISTRIBUTION_SCENES["n5"]
    scene = Scene(**kwargs)
    say(f"machine: {machine()}")
    say(f"[error vs run time: time step] {kwargs}, {trials} trials per time step, seeds "
        f"{seed} to {seed + len(TIME_STEPS) - 1} (independent samples)")
    index = SpectrumIndex()
    ids, cost = {}, {}
    for i, dt in enumerate(TIME_STEPS):
        # a seed of its own per dt: on the same starts most trials end in the same state at
        # any dt, and two correlated samples would make the chi-square look better than it is
        t = time.perf_counter()
        res = run_trials(scene, seed + i, range(trials), Deposition(time_step=dt))
        cost[dt] = 1e3 * (time.perf_counter() - t) / trials
        ids[dt] = _state_ids(scene, res, index, outcomes=True)
    ref = ids[TIME_STEPS[0]]
    rng = np.random.default_rng(0)
    ref_counts = _counts(ref)
    null = np.median([_tv(_resample(rng, ref_counts), _resample(rng, ref_counts))
                      for _ in range(200)])
    say(f"  {'dt':>6} {'ms/trial':>9} {'states':>7} {'not MS':>7} {'TV':>6} {'chi2':>8} {'dof':>4} "
        f"{'p':>8}   (TV sampling level {null:.4f})")
    for dt in TIME_STEPS:
        stat, dof, p = chi_square(ref, ids[dt])
        say(f"  {dt:6.3f} {cost[dt]:9.3f} {len(_counts(ids[dt])):7d} "
            f"{int(np.sum(ids[dt] == -1)):7d} {_tv(ref_counts, _counts(ids[dt])):6.4f} "
            f"{stat:8.1f} {dof:4d} {p:8.3g}")


#: Force tolerance of :func:`change`'s classification, in fmax: another engine's force kernel
#: rounds differently (each contact force is a difference of numbers near 1, good to about
#: ulp(1) = 2.2e-16), so a packing it stopped just below fmax may lie a few 1e-17 above it by
#: this engine's forces (measured: up to 1.008 fmax, 0.5 % of N = 7 trials of an engine whose
#: force kernel had another form); 1.1 fmax covers six contacts at 1.7e-16 each.
CHANGE_FORCE_SLACK = 1.1


def _state_ids(scene, trials, index, outcomes: bool = False,
               force_tolerance: float | None = None) -> np.ndarray:
    """State of each trial by spectrum in a shared index (-1: not converged or not MS; with
    ``outcomes``, -2 for not converged)."""
    out = np.full(trials.trial.size, -1)
    if outcomes:
        out[~trials.converged] = -2
    for row in np.flatnonzero(trials.converged):
        a = analyze(scene, trials.positions[row], force_tolerance=force_tolerance)
        if a.stable:
            k = index.find(a.eigenvalues)
            out[row] = index.add(a.eigenvalues) if k < 0 else k
    return out


def _counts(ids) -> dict:
    keys, counts = np.unique(ids[ids >= 0], return_counts=True)
    return dict(zip(keys.tolist(), counts.tolist()))


#: The large-sample scenes of the throughput issue: (scene, trials).
DISTRIBUTION_SCENES = {
    "n5": (dict(n=5, width=2.65, height=6.0), 150_000),
    "n7": (dict(n=7, width=4.25314, height=4.25314), 100_000),
}


def chi_square(ids_a, ids_b, min_expected: float = 5.0):
    """Two-sample chi-square over outcomes (state ids; -1 not MS, -2 unconverged are outcomes too).

    Outcomes whose expected count in either sample is below ``min_expected`` are pooled into one
    bin (the chi-square approximation needs it). Returns (statistic, degrees of freedom, p).
    """
    from scipy.stats import chi2_contingency
    ids_a, ids_b = np.asarray(ids_a), np.asarray(ids_b)
    keys = np.union1d(ids_a, ids_b)
    table = np.array([[np.sum(ids == k) for k in keys] for ids in (ids_a, ids_b)], dtype=float)
    expected = table.sum(axis=0) * table.sum(axis=1)[:, None] / table.sum()
    rare = expected.min(axis=0) < min_expected
    table = np.column_stack([table[:, ~rare], table[:, rare].sum(axis=1)]) if rare.any() else table
    table = table[:, table.sum(axis=0) > 0]
    if table.shape[1] < 2:
        return 0.0, 0, 1.0
    stat, p, dof, _ = chi2_contingency(table, correction=False)
    return float(stat), int(dof), float(p)


def distribution(which: str = "n7", trials: int | None = None, seed: int = 2026, out=sys.stdout):
    """The engine's state distribution against plain MD's (``newton=False``) on the same trials."""
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    kwargs, default = DISTRIBUTION_SCENES[which]
    scene, trials = Scene(**kwargs), trials or default
    say(f"machine: {machine()}")
    say(f"scene: {kwargs}, seed {seed}, {trials} trials; engine against plain MD (newton=False)")
    index = SpectrumIndex()
    ids = {}
    for name, protocol in (("engine", Deposition()), ("plain MD", Deposition(newton=False))):
        t = time.perf_counter()
        res = run_trials(scene, seed, range(trials), protocol)
        seconds = time.perf_counter() - t
        ids[name] = _state_ids(scene, res, index, outcomes=True)
        say(f"  {name:8s} {trials / seconds:8.1f} trials/s  median steps {np.median(res.steps):.0f}  "
            f"not MS {int(np.sum(ids[name] == -1))}  unconverged {int(np.sum(ids[name] == -2))}")
    a, b = ids["engine"], ids["plain MD"]
    stat, dof, p = chi_square(a, b)
    say(f"  states seen {len(np.unique(np.concatenate([a, b])[np.concatenate([a, b]) >= 0]))}; "
        f"trials in another outcome than plain MD's: {int(np.sum(a != b))}")
    say(f"  chi-square {stat:.2f} on {dof} degrees of freedom (rare outcomes pooled): p = {p:.3g}")


def _load_engine(folder):
    """The ``enumerate`` package of an earlier commit, unpacked in ``folder`` (by ``git archive
    REV enumerate | tar -x -C folder``), imported under a name of its own."""
    import importlib.util

    root = Path(folder) / "enumerate"
    init = root / "__init__.py"
    if not init.is_file():
        raise SystemExit(f"--before: {folder!s} holds no enumerate/__init__.py; make it with "
                         f"git archive REV enumerate | tar -x -C {folder!s}")
    name = "mspackings_before_enumerate"
    spec = importlib.util.spec_from_file_location(name, init,
                                                  submodule_search_locations=[str(root)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def change(before: str, which: str = "n7", trials: int | None = None, seed: int = 4242,
           out=sys.stdout):
    """The state distribution of the engine against that of an earlier commit's engine.

    For a change that alters trajectories (time step, settling test, start sampler): each engine
    runs ``trials`` deposition trials of the scene on a seed of its own (independent samples), the
    packings of both are classified by this commit's MS test (force tolerance
    ``CHANGE_FORCE_SLACK`` fmax, for the other engine's rounding) and spectral index, and the outcome
    counts (states, not MS, unconverged) are compared by a chi-square with rare outcomes pooled
    and by their total-variation distance beside its sampling level.
    """
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    old = _load_engine(before)
    kwargs, default = DISTRIBUTION_SCENES[which]
    trials = trials or default
    say(f"machine: {machine()}")
    say(f"scene: {kwargs}, {trials} trials each; engine of {before} on seed {seed}, this "
        f"engine on seed {seed + 1}")
    scene = Scene(**kwargs)
    index = SpectrumIndex()
    ids = {}
    for name, engine, s in (("before", old, seed), ("now", None, seed + 1)):
        t = time.perf_counter()
        if engine is None:
            res = run_trials(scene, s, range(trials))
        else:
            res = engine.run_trials(engine.Scene(**kwargs), s, range(trials))
        seconds = time.perf_counter() - t
        ids[name] = _state_ids(scene, res, index, outcomes=True,
                               force_tolerance=CHANGE_FORCE_SLACK * scene.fmax)
        say(f"  {name:6s} {trials / seconds:8.1f} trials/s  median steps "
            f"{np.median(res.steps):.0f}  states {len(_counts(ids[name]))}  "
            f"not MS {int(np.sum(ids[name] == -1))}  "
            f"unconverged {int(np.sum(ids[name] == -2))}")
    a, b = ids["before"], ids["now"]
    rng = np.random.default_rng(0)
    counts_a = _counts(a)
    null = np.median([_tv(_resample(rng, counts_a), _resample(rng, counts_a)) for _ in range(200)])
    stat, dof, p = chi_square(a, b)
    say(f"  TV {_tv(counts_a, _counts(b)):.4f} (sampling level {null:.4f}); chi-square {stat:.2f} "
        f"on {dof} degrees of freedom (rare outcomes pooled): p = {p:.3g}")
    return p


def vibrated(cycles: int = 300, out=sys.stdout):
    """The vibrated-bed protocol against deposition: cost, time step, chain correlation."""
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    say(f"machine: {machine()}")
    protocol = Vibrated(small_diameter=4.0)
    k = protocol.chains
    say(f"protocol: {protocol.to_dict()}")
    say("\n[cost] ms per trial, medians of 5 interleaved chunks of "
        f"{2 * k} trials (a vibrated trial is one cycle)")
    for scene in (Scene(n=4, width=2.65), SCENE):
        run_vibrated(scene, 0, 1, protocol)  # compile
        run_trials(scene, 0, range(2))
        vib, dep = [], []
        for chunk in range(5):
            t = time.perf_counter()
            run_vibrated(scene, chunk + 1, 2, protocol)
            vib.append(1e3 * (time.perf_counter() - t) / (2 * k))
            t = time.perf_counter()
            run_trials(scene, chunk + 1, range(2 * k))
            dep.append(1e3 * (time.perf_counter() - t) / (2 * k))
        v, d = statistics.median(vib), statistics.median(dep)
        steps = sum(stage[3] for stage in protocol.stages(scene))
        say(f"  N={scene.n}: vibrated {v:.2f} ms ({steps} vibration steps a cycle), "
            f"deposition {d:.2f} ms; ratio {v / d:.2f}")

    small = Scene(n=4, width=2.65)
    say(f"\n[error vs run time: time step] N=4 width 2.65, {k} chains x {cycles} cycles each; "
        f"total variation distance of the state distribution between the two time steps, and "
        f"between the two halves of the chains of one run (half the sample: an upper level)")
    index = SpectrumIndex()
    ids = {}
    for dt in (time_step(small, VIBRATED_TIME_STEP_FRACTION),
               time_step(small, VIBRATED_TIME_STEP_FRACTION) / 2):
        t = time.perf_counter()
        trials = run_vibrated(small, 5, cycles, Vibrated(small_diameter=4.0, time_step=dt))
        seconds = time.perf_counter() - t
        ids[dt] = _state_ids(small, trials, index)
        chain = trials.trial % k
        halves = _tv(_counts(ids[dt][chain < k // 2]), _counts(ids[dt][chain >= k // 2]))
        say(f"  dt={dt:.4f}  {1e3 * seconds / trials.trial.size:.2f} ms/trial  "
            f"states {len(_counts(ids[dt]))}  TV between chain halves {halves:.3f}")
    a, b = ids.values()
    say(f"  TV between the two time steps: {_tv(_counts(a), _counts(b)):.3f}")

    say("\n[chain correlation] chance that cycles j and j + lag of one chain give the same "
        "state (dt as above, the first run), against independent trials (sum of P^2)")
    chains = a.reshape(cycles, k)  # trial j K + c is row j, column c
    p = np.array(list(_counts(a).values()), dtype=float)
    p /= p.sum()
    for lag in (1, 2, 5, 10):
        if lag < cycles:
            same = np.mean((chains[lag:] == chains[:-lag]) & (chains[lag:] >= 0))
            say(f"  lag {lag:3d}: {same:.3f}")
    say(f"  independent: {np.sum(p ** 2):.3f}")


def _tv(a: dict, b: dict) -> float:
    keys = set(a) | set(b)
    na, nb = sum(a.values()), sum(b.values())
    return 0.5 * sum(abs(a.get(k, 0) / na - b.get(k, 0) / nb) for k in keys)


def _resample(rng, counts: dict) -> dict:
    keys = list(counts)
    p = np.array([counts[k] for k in keys], dtype=float)
    draw = rng.multinomial(int(p.sum()), p / p.sum())
    return dict(zip(keys, draw.tolist()))


def _tasks_done(dask_worker=None) -> int:
    """Tasks a Dask worker has run (``client.run`` passes the worker)."""
    return dask_worker.state.executed_count if dask_worker is not None else 0


def scaling(trials: int = 20_000, repeats: int = 3, out=sys.stdout):
    """Trials per second of a campaign on 1 and on 2 local workers, and their ratio.

    Each timed run gets a cluster of its own, warmed by a short campaign first, so that it finds
    its workers started and their kernels loaded (a fresh cluster spends about 2 s per worker
    loading them, which would count against the shorter 2-worker run) and no other cluster's
    idle processes beside it on the machine. The worker counts alternate; medians are quoted.
    The client's share is its merge and commits against the wall time; its process's CPU (the
    in-process Dask scheduler and comms too) is printed beside that, and beside what the same
    process spends with its cluster idle.
    """
    from distributed import Client, LocalCluster

    from mspackings.workflows import run_campaign

    from ._campaign import DEFAULT_BATCH
    say = lambda *a: print(*a, file=out, flush=True)  # noqa: E731
    say(f"machine: {machine()}")
    say(f"scene: N = {SCENE.n}, width {SCENE.width}; {trials} trials a run, batch size "
        f"{DEFAULT_BATCH} (the default), "
        f"{repeats} runs per worker count, alternating")
    runs = {1: [], 2: []}
    for repeat in range(repeats):
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                    Client(cluster) as client, tempfile.TemporaryDirectory() as tmp:
                # short tasks until every worker has run one (one task warms one worker)
                for attempt in range(5):
                    run_campaign(SCENE, os.path.join(tmp, f"warm{attempt}"), seed=1,
                                 client=client, batch_size=16, max_trials=128 * workers,
                                 saturation_factor=1e9, min_trials=0)
                    if all(client.run(_tasks_done).values()):
                        break
                else:
                    raise RuntimeError("the warm-up reached not every worker in 5 campaigns")
                cpu, wall = time.process_time(), time.perf_counter()
                time.sleep(2.0)
                idle = (time.process_time() - cpu) / (time.perf_counter() - wall)
                cpu = time.process_time()
                r = run_campaign(SCENE, os.path.join(tmp, "s"), seed=1 + repeat, client=client,
                                 max_trials=trials, saturation_factor=1e9)
                cpu = time.process_time() - cpu
            runs[workers].append(r)
            say(f"  workers={workers}: {r.trials_per_second:8.1f} trials/s over "
                f"{r.run_seconds:.1f} s; client merge {r.merge_seconds / r.run_seconds:.2%} "
                f"and commits {r.commit_seconds / r.run_seconds:.2%} of the wall time; the "
                f"client's process used {cpu / r.run_seconds:.1%} of a core ({idle:.1%} idle)")
    rate = {w: statistics.median(r.trials_per_second for r in runs[w]) for w in runs}
    ratios = [b.trials_per_second / a.trials_per_second for a, b in zip(runs[1], runs[2])]
    share = {w: statistics.median((r.merge_seconds + r.commit_seconds) / r.run_seconds
                                  for r in runs[w]) for w in runs}
    say(f"  median trials/s: 1 worker {rate[1]:.1f}, 2 workers {rate[2]:.1f}")
    say(f"  scaling 1 -> 2 workers: {rate[2] / rate[1]:.2f}x (median; runs "
        f"{', '.join(f'{x:.2f}' for x in ratios)})")
    say(f"  client merge + commits: median {share[1]:.2%} of the wall time with 1 worker, "
        f"{share[2]:.2%} with 2")
    return rate[2] / rate[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mspackings.workflows.bench")
    parser.add_argument("what", choices=BENCHMARKS)
    parser.add_argument("--trials", type=int, default=None)
    parser.add_argument("--scene", choices=sorted(DISTRIBUTION_SCENES), default="n7",
                        help="distribution: the scene (n5: width 2.65, height 6; n7: the square cell)")
    parser.add_argument("--before", default=None,
                        help="change: a folder holding an earlier commit's enumerate/ (made by "
                             "git archive REV enumerate | tar -x -C FOLDER)")
    args = parser.parse_args(argv)
    if args.what == "deposit":
        deposit(args.trials or 1000)
    elif args.what == "distribution":
        distribution(args.scene, args.trials)
    elif args.what == "change":
        if args.before is None:
            parser.error("change needs --before FOLDER")
        change(args.before, args.scene, args.trials)
    elif args.what == "timestep":
        time_steps(args.trials or 100_000)
    elif args.what == "vibrated":
        vibrated(args.trials or 300)
    else:
        scaling(args.trials or 20_000)
    return 0


if __name__ == "__main__":
    sys.exit(main())
