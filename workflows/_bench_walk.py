"""The walk's benchmark: the cost of an edge on a worker (its trace and its end vertex's key)
and on the client (the ordered merge), measured apart in one process, and the walk's speed-up
with the worker count that these two costs allow.

The merge is serial (strictly in vertex order, on the client) and the traces are not, so the
client's cost an edge bounds the walk's speed on any cluster: with ``W`` workers the walk takes
at least ``max(t_trace / W, t_merge)`` an edge. The projection states that bound and nothing
more; its assumptions are printed with it.
"""

from __future__ import annotations

import pickle
import statistics
import time

from mspackings.enumerate import Scene
from mspackings.enumerate.hard import Walker, default_ceiling, trace_jobs

from ._bench_common import machine, printer
from ._explore_tasks import DEFAULT_SEEDS, default_seeds, trace_task

__all__ = ["walk_costs", "WALK_SCENES", "PROJECTED_WORKERS"]

#: The benchmark's scenes by ``--scene`` name: the walked series' width, N = 5 and N = 7.
WALK_SCENES = {"n5": dict(n=5, width=2.65), "n7": dict(n=7, width=2.65)}
#: Worker counts of the projection.
PROJECTED_WORKERS = (1, 2, 8, 64)
#: Edges a recorded trace task holds: the tasks of docs/benchmarks.md's tables (``explore``
#: takes 2048 by default; a task's size changes how many of its traces the merge throws
#: away, which the cost an edge merged includes).
CHUNK = 512


def _new_walker(scene, ceiling):
    walker = Walker(scene, ceiling, True)
    for seed in default_seeds(scene, DEFAULT_SEEDS, ceiling)[0]:
        walker.add_seed(seed)
    return walker


def _record(scene, ceiling):
    """The walk in one process, traced in tasks of ``CHUNK`` edges as the exploration submits
    them: (seconds in trace tasks, seconds merging, edges, the tasks' pickled batches in merge
    order)."""
    walker, scene_dict = _new_walker(scene, ceiling), scene.to_dict()
    merged = []
    trace_seconds = merge_seconds = 0.0
    while not walker.closed:
        jobs, _ = trace_jobs(walker, walker.next_vertex, CHUNK)
        t = time.perf_counter()
        batch = trace_task(scene_dict, ceiling, True, jobs)
        trace_seconds += time.perf_counter() - t
        t = time.perf_counter()
        walker.process_batch(batch)
        merge_seconds += time.perf_counter() - t
        merged.append(pickle.dumps(batch, protocol=pickle.HIGHEST_PROTOCOL))
    return trace_seconds, merge_seconds, walker.n_traces, merged


def _replay(scene, ceiling, merged) -> float:
    """Seconds the client takes to unpickle and merge a recorded walk's batches (seeds
    excluded)."""
    walker = _new_walker(scene, ceiling)
    t = time.perf_counter()
    for pickled in merged:
        walker.process_batch(pickle.loads(pickled))
    seconds = time.perf_counter() - t
    if not walker.closed:
        raise RuntimeError("the replayed merge did not close the walk it recorded")
    return seconds


def walk_costs(which: str = "n5", repeats: int = 3, out=None, scene: Scene | None = None) -> dict:
    """Microseconds an edge on a worker and on the client, and the projected speed-ups.

    Parameters
    ----------
    which : str
        A key of :data:`WALK_SCENES`.
    repeats : int
        Recordings of the walk (trace tasks timed) and replays of its merge (medians quoted).
    out : file, optional
        Where the tables go (default standard output).
    scene : Scene, optional
        Another scene instead of ``which`` (the tests' tiny walk).

    Returns
    -------
    dict
        ``trace_us`` and ``merge_us`` (medians, per traced edge), ``edges`` (the traces), and
        ``speedup`` and ``client_share`` by worker count.

    Notes
    -----
    The recording keeps every task's pickled batch in memory for the replay (about 150 bytes
    a trace at N = 7).
    """
    say = printer(out)
    if scene is None:
        if which not in WALK_SCENES:
            raise ValueError(f"which must be one of {sorted(WALK_SCENES)}, got {which!r}")
        scene = Scene(**WALK_SCENES[which])
    ceiling = default_ceiling(scene)
    say(f"[walk] N = {scene.n}, width {scene.width:g}; {machine()}")
    tiny = Scene(n=2, width=scene.width)
    _record(tiny, default_ceiling(tiny))  # the tracer's compile or load counts in no recording
    traced, merged_during = [], []
    for _ in range(repeats):
        trace_s, merge_s, edges, merged = _record(scene, ceiling)
        traced.append(1e6 * trace_s / edges)
        merged_during.append(1e6 * merge_s / edges)
    replays = [1e6 * _replay(scene, ceiling, merged) / edges for _ in range(repeats)]
    t_trace, t_merge = statistics.median(traced), statistics.median(replays)
    say(f"  {edges} traces; a worker's trace task: {t_trace:.1f} us an edge (median of "
        f"{repeats}: {', '.join(f'{v:.1f}' for v in traced)}), the trace and the end "
        f"vertex's solve and key, one core")
    say(f"  the client's ordered merge, its batches unpickled: {t_merge:.1f} us an edge "
        f"(median of {repeats} replays: "
        f"{', '.join(f'{v:.1f}' for v in replays)}; {statistics.median(merged_during):.1f} "
        f"while recording)")
    say("  projected walk on W workers: at least max(t_trace / W, t_merge) an edge")
    say("   workers   us an edge   speed-up (at most)   client share")
    base = max(t_trace, t_merge)
    speedup, share = {}, {}
    for workers in PROJECTED_WORKERS:
        per_edge = max(t_trace / workers, t_merge)
        speedup[workers], share[workers] = base / per_edge, t_merge / per_edge
        say(f"   {workers:7d}   {per_edge:10.1f}   {speedup[workers]:17.1f}x   "
            f"{100 * share[workers]:11.0f} %")
    say(f"  ceiling on any cluster: {base / t_merge:.1f}x over one worker, reached at "
        f"{max(1.0, t_trace / t_merge):.1f} workers")
    say("  assumptions: traces scale perfectly over the workers (no scheduler, transfer or "
        "straggler cost); the client has a core of its own and merges at the replayed cost; "
        "tracing and merging overlap fully (traces are computed ahead of the merge)")
    return {"trace_us": t_trace, "merge_us": t_merge, "edges": edges, "speedup": speedup,
            "client_share": share}
