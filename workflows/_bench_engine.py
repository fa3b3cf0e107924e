"""The engine's benchmarks: its speed against the plain baseline, where a trial's time goes,
the cost of a step, the Newton finish against plain MD, and error against run time for the
force threshold (``deposit``) and for the time step (``timestep``).

Timings are medians over interleaved chunks (the machines are shared and noisy); ratios are
what to quote.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from mspackings.enumerate import (Deposition, Scene, random_start, relax, run_trials, time_step,
                                  trial_rng)
from mspackings.stability import SpectrumIndex, analyze

from ._baseline import BASELINE_DT, plain_relax
from ._bench_common import DISTRIBUTION_SCENES, SCENE, machine, printer, state_ids
from ._estimators import chi_square, outcome_counts, sampling_level, total_variation

__all__ = ["SPEED_SCENES", "STEP_SCENES", "TIME_STEPS", "speed", "stages", "step_cost",
           "deposit", "time_steps"]

#: Scenes of the speed table, (n, width, height or None for the scene's default, fmax).
#: N = 10 needs a taller start box than the default (whose start is accepted at a rate below
#: 1e-6), and with it an fmax above the double-precision floor of that box.
SPEED_SCENES = ((3, 2.65, None, 1e-14), (5, 2.65, None, 1e-14), (7, 4.25314, None, 1e-14),
                (10, 4.25314, 12.0, 2e-14))
#: Scenes of the ns-per-step table (tall start boxes at large N, fmax at the box's floor).
STEP_SCENES = ((3, 2.65, None, 1e-14), (7, 4.25314, None, 1e-14), (15, 6.0, 20.0, 1e-13),
               (30, 8.0, 40.0, 3e-13))
#: Time steps of the time-step table: the baseline's, the vibrated bed's (1/20 of the shortest
#: contact period), one between, and deposition's (1/10).
TIME_STEPS = (0.05, 0.111, 0.157, 0.222)
#: Non-rattler positions of two relaxations of one trial that agree within this are one packing
#: (two balanced points of one network below fmax differ by about fmax / lambda_min, 1e-10).
SAME_PACKING = 1e-9


def _baseline_trial(scene, start):
    pos = start.copy()
    return pos, plain_relax(pos, scene.diameters, scene.masses, scene.width, scene.gravity,
                            scene.wall_energy, scene.damping, scene.fmax, BASELINE_DT, 4_000_000)


def _scene(n, width, height, fmax, **extra):
    return Scene(n=n, width=width, fmax=fmax, **({} if height is None else {"height": height}),
                 **extra)


def speed(trials: int = 400, repeats: int = 5, seed: int = 2009, say=print) -> dict:
    """Trials per second of the engine and of the plain baseline, with their ratio.

    The engine runs a campaign's batch (``run_batch``: start, dynamics and classification), the
    baseline ``random_start`` and :func:`._baseline.plain_relax`, on the scenes of
    :data:`SPEED_SCENES`, interleaved; the baseline runs a tenth of the trials of each repeat
    (it is the slow one).

    Parameters
    ----------
    trials, repeats : int
        Trials of the engine per repeat, and repeats (medians are quoted).
    seed : int
    say : callable
        Where the table's lines go.

    Returns
    -------
    dict
        The median ratio engine / baseline, by N.
    """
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


def stages(trials: int = 400, repeats: int = 5, seed: int = 2009, say=print) -> None:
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


def step_cost(trials: int = 40, repeats: int = 5, seed: int = 2009, say=print) -> None:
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


def _finish_agreement(scene, starts, say) -> None:
    """The Newton finish against plain MD at the engine's dt on the same starts."""
    final_e = []
    for c in range(0, len(starts), 25):
        final_e += [relax(scene, s).positions for s in starts[c:c + 25]]
    agree = not_ms_engine = not_ms_plain = 0
    t = time.perf_counter()
    plain_res = [relax(scene, s, Deposition(newton=False)) for s in starts]
    plain_rate = len(starts) / (time.perf_counter() - t)
    for p_final, r in zip(final_e, plain_res):
        a, q = analyze(scene, p_final), analyze(scene, r.positions)
        not_ms_engine += not a.stable
        not_ms_plain += not q.stable
        agree += (np.array_equal(a.rattlers, q.rattlers) and a.contact_set() == q.contact_set()
                  and np.abs(p_final[~a.rattlers] - r.positions[~a.rattlers]).max()
                  <= SAME_PACKING)
    trials = len(starts)
    say(f"\n[newton finish] plain MD at the engine's dt: {plain_rate:.1f} trials/s")
    say(f"  same contact network and non-rattler positions within {SAME_PACKING:g}: "
        f"{agree}/{trials} = {agree / trials:.4f}")
    say(f"  not MS: engine {not_ms_engine}/{trials}, plain MD {not_ms_plain}/{trials}")


def _force_threshold_error(scene, starts, say) -> None:
    """Error against run time for the force threshold: plain MD on the same trajectory."""
    plain = Deposition(newton=False)
    say("\n[error vs run time: force threshold] plain MD, same trajectory; Delta R (non-rattlers)"
        " to the packing at fmax=1e-14")
    say(f"  {'fmax':>8} {'median dR':>11} {'max dR':>10} {'steps':>8} {'ms/trial':>9}")
    ref = [relax(scene, s, plain).positions for s in starts]
    mobile = [~analyze(scene, p).rattlers for p in ref]  # rattler positions carry no meaning
    for fmax in (1e-6, 1e-8, 1e-10, 1e-12, 1e-14):
        sc = Scene(n=7, width=scene.width, fmax=fmax)
        t = time.perf_counter()
        res = [relax(sc, s, plain) for s in starts]
        ms = 1e3 * (time.perf_counter() - t) / len(starts)
        d = [np.linalg.norm((r.positions - p)[m]) for r, p, m in zip(res, ref, mobile)]
        say(f"  {fmax:8.0e} {np.median(d):11.2e} {np.max(d):10.2e} "
            f"{np.median([r.steps for r in res]):8.0f} {ms:9.3f}")


def deposit(trials: int = 1000, out=None) -> None:
    """The deposition benchmark: the speed, stage and step tables, then at N = 7 the Newton
    finish against plain MD and the error against run time for the force threshold.

    Parameters
    ----------
    trials : int
        Trials of the agreement table (the speed and stage tables run half as many, at least
        100; the force-threshold table at most 200).
    out : file, optional
        Where the tables go (default standard output).
    """
    say = printer(out)
    scene = SCENE
    say(f"machine: {machine()}")
    say(f"scene: N={scene.n} width={scene.width} gamma={scene.gamma} fmax={scene.fmax}; "
        f"engine dt={time_step(scene):.4f} (1/10 of the wall-contact period), "
        f"baseline dt={BASELINE_DT}")
    speed(max(100, trials // 2), say=say)
    stages(max(100, trials // 2), say=say)
    step_cost(say=say)
    starts = [random_start(scene, trial_rng(2009, k)) for k in range(trials)]
    _finish_agreement(scene, starts, say)
    _force_threshold_error(scene, starts[: min(200, trials)], say)
    say("\n[error vs run time: time step] see `bench timestep` (100,000 trials per time step)")


def time_steps(trials: int = 100_000, seed: int = 77, out=None) -> None:
    """Error against run time for the time step: the state distribution at each dt of
    :data:`TIME_STEPS` against the smallest's (N = 5, width 2.65, height 6; ``trials`` per dt).

    Trajectories are chaotic, so a time step is judged by the distribution of outcomes it
    gives (states by spectrum, not MS, unconverged), each dt on its own seed: a chi-square
    against dt = 0.05 with rare outcomes pooled, and the total-variation distance beside its
    sampling level (:func:`._estimators.sampling_level` of the reference).
    """
    say = printer(out)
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
        ids[dt] = state_ids(scene, res, index, outcomes=True)
    ref = ids[TIME_STEPS[0]]
    ref_counts = outcome_counts(ref)
    null = sampling_level(np.random.default_rng(0), ref_counts)
    say(f"  {'dt':>6} {'ms/trial':>9} {'states':>7} {'not MS':>7} {'TV':>6} {'chi2':>8} {'dof':>4} "
        f"{'p':>8}   (TV sampling level {null:.4f})")
    for dt in TIME_STEPS:
        stat, dof, p = chi_square(ref, ids[dt])
        counts = outcome_counts(ids[dt])
        say(f"  {dt:6.3f} {cost[dt]:9.3f} {len(counts):7d} {int(np.sum(ids[dt] == -1)):7d} "
            f"{total_variation(ref_counts, counts):6.4f} {stat:8.1f} {dof:4d} {p:8.3g}")
