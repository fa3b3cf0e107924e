"""The cluster benchmark: trials per second of a campaign on 1 and on 2 local workers, and the
share of the wall time the client spends merging and committing."""

from __future__ import annotations

import logging
import os
import statistics
import tempfile
import time

from ._bench_common import SCENE, machine, printer

__all__ = ["scaling"]


def _tasks_done(dask_worker=None) -> int:
    """Tasks a Dask worker has run (``client.run`` passes the worker)."""
    return dask_worker.state.executed_count if dask_worker is not None else 0


def _warm(client, folder, workers) -> None:
    """Short campaigns until every worker has run a task (one task warms one worker)."""
    from mspackings.workflows import run_campaign
    for attempt in range(5):
        run_campaign(SCENE, os.path.join(folder, f"warm{attempt}"), seed=1, client=client,
                     batch_size=16, max_trials=128 * workers, saturation_factor=1e9,
                     min_trials=0)
        if all(client.run(_tasks_done).values()):
            return
    raise RuntimeError("the warm-up reached not every worker in 5 campaigns")


def scaling(trials: int = 20_000, repeats: int = 3, out=None) -> float:
    """Trials per second of a campaign on 1 and on 2 local workers, and their ratio.

    Each timed run gets a cluster of its own, warmed by a short campaign first, so that it finds
    its workers started and their kernels loaded (a fresh cluster spends about 2 s per worker
    loading them, which would count against the shorter 2-worker run) and no other cluster's
    idle processes beside it on the machine. The worker counts alternate; medians are quoted.
    The client's share is its merge and commits against the wall time; its process's CPU (the
    in-process Dask scheduler and comms too) is printed beside that, and beside what the same
    process spends with its cluster idle.

    Parameters
    ----------
    trials : int
        Trials of each timed campaign (N = 7).
    repeats : int
        Timed campaigns per worker count.
    out : file, optional
        Where the lines go (default standard output).

    Returns
    -------
    float
        The median rate on 2 workers over that on 1.
    """
    from distributed import Client, LocalCluster

    from mspackings.workflows import run_campaign

    from ._campaign import DEFAULT_BATCH
    say = printer(out)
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
                _warm(client, tmp, workers)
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
