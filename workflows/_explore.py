"""Exhaustive enumeration on Dask: the hard-disk vertex walk, carried to the soft catalog.

Stages, each resumable and each merged on the client in a fixed order, so the store (vertex
and state numbering included) is the same for any number of workers, chunk size or scheduler:

1. *walk*: a breadth-first walk over the vertices of the hard-disk constraint polytope
   (:class:`mspackings.enumerate.Walker`). Vertices are processed strictly in id order; Dask
   tasks trace the edges of vertices ahead of the one being merged (a trace is a pure function
   of the vertex and the dropped constraint), so parallelism changes only the speed.
2. *carry*: every MS or marginal vertex, in id order, is relaxed at the scene's gamma
   (:func:`mspackings.stability.soften`), classified as a trial is, and joined to the catalog
   by the catalog's identity rule (:meth:`Catalog.add_explored`).
3. *escape*: every state, in state order, is displaced along its softest modes and relaxed
   (:func:`mspackings.stability.escape_moves`); an MS result outside the catalog is a new state
   (one that may exist only for soft disks) and is escaped from in its turn.
4. *gamma**: the stiffness threshold of every state (:func:`stiffness_threshold`).

States that trials found and exploration did not are seeds of a further walk
(:func:`mspackings.enumerate.seed_from_packing`): running ``explore`` again after a campaign
continues the walk from them.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from contextlib import ExitStack
from dataclasses import asdict, dataclass

import numpy as np

from mspackings.enumerate import (DeadEnd, Deposition, Edge, Scene, Trace, Vertex, Walker,
                                  default_ceiling, deposit_hard, seed_from_packing,
                                  trace_edge_compiled, vertex_from_positions)
from mspackings.stability import escape_moves, soften, stiffness_threshold

from ._batch import classify_packing
from ._campaign import (DEFAULT_COMMIT_INTERVAL, DEFAULT_SATURATION_FACTOR, DEFAULT_WORKERS,
                        create_store)
from ._cluster import LocalClient
from ._catalog import Catalog
from ._store import (CARRIED_NOT_MS, DEAD_END_STATUS, EMPTY_EXPLORATION, FORMAT, NOT_CARRIED,
                     VERTEX_KINDS, CatalogStore, StoreError, check_new_store_path, store_lock)
from ._validate import check_int, check_number, prepare

__all__ = ["ExploreResult", "run_exploration", "default_seeds", "DEFAULT_SEEDS", "TRACE_CHUNK"]

#: Deposition seeds of a new walk (drop orders, see :func:`default_seeds`).
DEFAULT_SEEDS = 4
#: Edge traces per Dask task of the walk; packings per task of the other stages.
TRACE_CHUNK = 512
#: The walk stops, not closed, beyond this many vertices.
DEFAULT_MAX_VERTICES = 10_000_000
PACKING_CHUNK = 16


@dataclass(frozen=True)
class ExploreResult:
    """How an exploration run ended."""

    store: str
    stopped: str  # "done", "max-vertices" or "interrupted"
    closed: bool
    n_vertices: int
    n_edges: int
    n_degenerate: int
    n_failed: int
    ms_vertices: int
    marginal_vertices: int
    n_states: int
    explored_states: int
    sampled_only: tuple
    traces: int
    wall_seconds: float
    run_seconds: float
    walk_seconds: float
    client_seconds: float

    @property
    def traces_per_second(self) -> float:
        return self.traces / self.walk_seconds if self.walk_seconds > 0 else math.nan

    def to_dict(self) -> dict:
        out = asdict(self)
        out["sampled_only"] = list(self.sampled_only)
        return {**out, "traces_per_second": self.traces_per_second}


def default_seeds(scene: Scene, count: int = DEFAULT_SEEDS, ceiling: float | None = None):
    """Vertices by sequential hard-disk deposition in ``count`` drop orders, and the landings
    that were degenerate.

    The orders are: by index, reversed, the large disks first, the small disks first, then
    rotations of the index order; the drop positions follow a golden-ratio sequence shifted per
    seed. Seeds that coincide are merged by the walk.

    Returns
    -------
    vertices : list of Vertex
    degenerate : list of ndarray
        (n, 2) positions of landings where more than ``2n`` constraints closed at once.
    """
    n = scene.n
    species = scene.species
    orders = [list(range(n)), list(range(n))[::-1],
              sorted(range(n), key=lambda i: (-species[i], i)),
              sorted(range(n), key=lambda i: (species[i], i))]
    orders += [list(np.roll(np.arange(n), k)) for k in range(1, max(1, count))]
    out, degenerate = [], []
    for s, order in enumerate(orders[:count]):
        x = [0.5 + (scene.width - 1.0) * ((k + 1 + 0.37 * s) * 0.6180339887498949 % 1.0)
             for k in range(n)]
        try:
            positions, active = deposit_hard(scene, x=x, order=order, ceiling=ceiling)
        except RuntimeError:  # the deposition did not settle: no seed
            continue
        vertex = vertex_from_positions(scene, positions, active, ceiling)
        if vertex is None:
            degenerate.append(positions)
        else:
            out.append(vertex)
    return out, degenerate


# --- tasks (plain arguments, run on workers) --------------------------------------------------

def _trace_task(scene: dict, ceiling: float, jobs) -> list:
    """[(vertex id, {drop: Trace})] for jobs [(vertex id, Vertex, drops)]."""
    scene_obj = Scene.from_dict(scene)
    return [(vid, {k: trace_edge_compiled(scene_obj, vertex, k, ceiling) for k in drops})
            for vid, vertex, drops in jobs]


def _carry_task(scene: dict, mirror: bool, jobs) -> list:
    """[(id, converged, stable, positions, rattlers, eigenvalues, key)] of softened packings;
    jobs [(id, positions, active or None, forces or None)]."""
    scene_obj = Scene.from_dict(scene)
    out = []
    for vid, positions, active, forces in jobs:
        relaxed = soften(scene_obj, positions, active, forces)
        out.append((vid, relaxed.converged, *_classified(scene_obj, relaxed, mirror)))
    return out


def _escape_task(scene: dict, mirror: bool, jobs) -> list:
    """[(state, [(converged, stable, positions, rattlers, eigenvalues, key), ...])]."""
    scene_obj = Scene.from_dict(scene)
    return [(state, [(r.converged, *_classified(scene_obj, r, mirror))
                     for r in escape_moves(scene_obj, positions)])
            for state, positions in jobs]


def _gamma_star_task(scene: dict, jobs) -> list:
    """[(state, gamma*)]; NaN where the path was lost on the way down."""
    scene_obj = Scene.from_dict(scene)
    return [(state, stiffness_threshold(scene_obj, positions).gamma_star)
            for state, positions in jobs]


def _classified(scene_obj, relaxed, mirror):
    """(stable, positions, rattlers, eigenvalues, key); not stable when not converged."""
    if not relaxed.converged:
        n = scene_obj.n
        return False, relaxed.positions, np.zeros(n, bool), np.full(2 * n, np.nan), ""
    stable, rattlers, eigenvalues, key = classify_packing(scene_obj, relaxed.positions, mirror)
    return stable, relaxed.positions, rattlers, eigenvalues, key


# --- the run ------------------------------------------------------------------------------------

class _Interrupt:
    """SIGINT/SIGTERM set a flag that the loops test between merges."""

    def __init__(self, enabled):
        self.event = threading.Event()
        self.previous = {}
        if enabled and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, lambda *_: self.event.set())

    def __bool__(self):
        return self.event.is_set()

    def restore(self):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


def run_exploration(scene: Scene | dict | None, store, *, client=None,
                    workers: int = DEFAULT_WORKERS,
                    mirror: bool | None = None, seed: int | None = None,
                    ceiling: float | None = None, seeds: int = DEFAULT_SEEDS,
                    max_vertices: int = DEFAULT_MAX_VERTICES, escape: bool = True,
                    gamma_star: bool = True, chunk: int = TRACE_CHUNK,
                    commit_interval: float = DEFAULT_COMMIT_INTERVAL, progress=None,
                    handle_signals: bool = True) -> ExploreResult:
    """Enumerate a scene's MS states into a catalog store (format /3), or resume that.

    Parameters
    ----------
    scene : Scene, dict or None
        The system, as for :func:`run_campaign` (a dict of Scene options completes the
        default scene for a new store; on a resume anything given must match the store's).
    store : str or path-like
        Store directory: created if missing; an existing store of this format is resumed (its
        walk continued, from its sampled-only states too).
    client : distributed.Client, optional
        Default a local cluster of ``workers`` processes with one thread each.
    workers : int
    mirror : bool, optional
        Identify mirror images (default True, as the campaign); must match a stored store's.
    seed : int, optional
        The seed a later ``campaign`` on this store samples with (default 0).
    ceiling : float, optional
        Height of the artificial ceiling; default all diameters stacked plus one. A resumed
        walk keeps its own.
    seeds : int
        Deposition seeds of a new walk (:func:`default_seeds`).
    max_vertices : int
        The walk stops, not closed, when a new vertex would exceed this.
    escape, gamma_star : bool
        Run the escape and gamma* stages.
    chunk : int
        Edge traces per Dask task.
    commit_interval : float
        Seconds between commits during the walk, at least.
    progress : callable, optional
        Called with a dict after merges: stage, vertices done, frontier, MS vertices, states,
        traces per second; once first with stage ``"start"`` and ``starting`` True.
    handle_signals : bool
        Commit and return on SIGINT/SIGTERM (main thread only).

    Returns
    -------
    ExploreResult
    """
    seeds = check_int("seeds", seeds, 1)
    max_vertices = check_int("max_vertices", max_vertices, 1)
    chunk = check_int("chunk", chunk, 1)
    workers = check_int("workers", workers, 1)
    check_number("commit_interval", commit_interval, 0.0)
    if ceiling is not None:
        check_number("ceiling", ceiling, 0.0, low_open=True)
    path = check_new_store_path(store)
    scene, seed, protocol, mirror, attrs = prepare(path, scene, seed, None, mirror,
                                                   command="exploration")
    exists = attrs is not None
    with ExitStack() as stack:
        if exists:
            stack.enter_context(store_lock(path))
            if attrs["format"] != FORMAT:
                raise StoreError(f"store {str(path)!r} has format {attrs['format']!r}; "
                                 f"exploration needs {FORMAT!r}: start a new store")
            if attrs["protocol"].get("name") != Deposition.name:
                raise StoreError(f"store {str(path)!r} holds a {attrs['protocol'].get('name')!r} "
                                 f"catalog; exploration adds to deposition stores only")
            writer = CatalogStore.open_for_resume(path, attrs)
            stored = writer.read()
            settings = stored.attrs.get("explore_settings") or {}
            if settings and ceiling is not None and float(ceiling) != settings["ceiling"]:
                raise StoreError(f"ceiling {ceiling:g} differs from the store's walk "
                                 f"({settings['ceiling']:g}); a resumed walk keeps its ceiling")
        else:
            stored = None
            settings = {}
        walk_ceiling = settings.get("ceiling", default_ceiling(scene) if ceiling is None else float(ceiling))
        if not walk_ceiling > float(np.max(scene.diameters)):
            raise ValueError(f"ceiling must exceed the largest diameter "
                             f"({float(np.max(scene.diameters)):g}), got {walk_ceiling:g}")
        if client is None:
            client = stack.enter_context(LocalClient(workers))
        if not exists:
            writer = create_store(path, scene, seed, protocol, mirror, stack, {
                "saturation_factor": DEFAULT_SATURATION_FACTOR, "explore_settings": {},
                "identity_disagreements": {"count": 0, "trials": []},
                "spread_violations": {"count": 0, "trials": []}})
        run = _Exploration(scene, writer, stored, mirror, walk_ceiling, client, chunk,
                           commit_interval, progress, _Interrupt(handle_signals))
        try:
            return run.run(seeds, max_vertices, escape, gamma_star)
        finally:
            run.interrupt.restore()


class _Exploration:
    """One run: the walker, the catalog, the store writer and the Dask client."""

    def __init__(self, scene, writer, stored, mirror, ceiling, client, chunk, commit_interval,
                 progress, interrupt):
        self.scene, self.writer, self.mirror, self.ceiling = scene, writer, mirror, ceiling
        self.client, self.chunk, self.commit_interval = client, chunk, commit_interval
        self.progress, self.interrupt = progress, interrupt
        self.scene_dict = scene.to_dict()
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))
        self.start = time.perf_counter()
        self.client_seconds = self.walk_seconds = 0.0
        self.last_commit = time.perf_counter()
        self.walker = Walker(scene, ceiling, mirror)
        if stored is None:
            self.catalog = Catalog(scene, mirror=mirror)
            self.info = dict(EMPTY_EXPLORATION)
            self.attrs = {"identity_disagreements": {"count": 0, "trials": []},
                          "spread_violations": {"count": 0, "trials": []}, "last_new_trial": -1,
                          "saturated": False}
            self.wall_before = 0.0
            self.vertex_state = []
            self.dead_end_state = []
            self.seeded = []
        else:
            a = stored.attrs
            self.catalog = Catalog.from_stored(scene, stored, mirror)
            self.info = {**EMPTY_EXPLORATION, **a.get("explore", {})}
            self.attrs = {k: a[k] for k in ("identity_disagreements", "spread_violations",
                                            "last_new_trial", "saturated")}
            self.wall_before = float(a["wall_seconds"])
            self._restore(stored.explore)
            self.seeded = list(self.info.get("seeded_states", []))
        self._reached = {int(k) for k in np.flatnonzero(self.catalog.explored)}

    # --- store ----------------------------------------------------------------------------
    def _restore(self, e):
        """Re-enter the committed walk: vertices in id order, then edges and dead ends."""
        for k in range(len(e["vertex_kind"])):
            positions = np.array(e["vertex_positions"][k])
            forces = np.array(e["vertex_forces"][k])
            positions.setflags(write=False)
            forces.setflags(write=False)
            self.walker.restore_vertex(Vertex(positions, tuple(int(c) for c in e["vertex_active"][k]),
                                              forces, VERTEX_KINDS[e["vertex_kind"][k]],
                                              float(e["vertex_energy"][k])))
        for (source, dropped, target, added), length in zip(e["edges"], e["edge_length"]):
            self.walker.restore_edge(Edge(int(source), int(dropped), int(target), int(added),
                                          float(length)))
        for (source, dropped, status), positions in zip(e["dead_ends"], e["dead_end_positions"]):
            trace = Trace(DEAD_END_STATUS[status], None, None, np.array(positions), math.nan, 0)
            self.walker.restore_dead_end(DeadEnd(int(source), int(dropped), trace))
        self.dead_end_state = [int(v) for v in e["dead_end_state"]]
        self.walker.next_vertex = int(self.info["vertices_done"])
        self.walker.n_traces = int(self.info["traces"])
        self.vertex_state = [int(v) for v in e["vertex_state"]]

    def _walk_rows(self) -> dict:
        w = self.walker
        dead = [(d.source, d.dropped, DEAD_END_STATUS.index(d.status)) for d in w.dead_ends]
        self.vertex_state += [NOT_CARRIED] * (len(w.vertices) - len(self.vertex_state))
        self.dead_end_state += [NOT_CARRIED] * (len(w.dead_ends) - len(self.dead_end_state))
        return {"vertex_positions": [v.positions for v in w.vertices],
                "vertex_active": [np.asarray(v.active, dtype=np.int32) for v in w.vertices],
                "vertex_forces": [v.forces for v in w.vertices],
                "vertex_kind": np.array([VERTEX_KINDS.index(v.kind) for v in w.vertices], dtype=np.int8),
                "vertex_energy": np.array([v.energy for v in w.vertices]),
                "vertex_state": np.asarray(self.vertex_state, dtype=np.int32),
                "edges": np.array([(e.source, e.dropped, e.target, e.added) for e in w.edges],
                                  dtype=np.int32).reshape(-1, 4),
                "edge_length": np.array([e.length for e in w.edges]),
                "dead_ends": np.array(dead, dtype=np.int32).reshape(-1, 3),
                "dead_end_positions": [d.trace.positions for d in w.dead_ends],
                "dead_end_state": np.asarray(self.dead_end_state, dtype=np.int32)}

    def commit(self):
        t = time.perf_counter()
        w = self.walker
        self.info.update({"n_vertices": len(w.vertices), "n_edges": len(w.edges),
                          "n_dead_ends": len(w.dead_ends),
                          "n_degenerate": len(w.degenerate), "n_failed": len(w.failed),
                          "vertices_done": w.next_vertex, "traces": w.n_traces,
                          "closed": w.closed, "seeded_states": self.seeded,
                          "ms_vertices": w.kind_counts["ms"],
                          "marginal_vertices": w.kind_counts["marginal"],
                          "disagreements": self.catalog.explored_disagreements,
                          "wall_seconds": self.info.get("wall_seconds", 0.0)})
        wall = self.wall_before + time.perf_counter() - self.start
        self.writer.commit(self.catalog, {**self.attrs, "explore": self.info,
                                          "explore_settings": {"ceiling": self.ceiling}},
                           wall, walk=self._walk_rows())
        self.last_commit = time.perf_counter()
        self.client_seconds += time.perf_counter() - t

    def _maybe_commit(self):
        if time.perf_counter() - self.last_commit >= self.commit_interval:
            self.commit()

    def _report(self, stage, rate=math.nan):
        if self.progress is None:
            return
        w = self.walker
        self.progress({"stage": stage, "starting": stage == "start",
                       "vertices_done": w.next_vertex,
                       "n_vertices": len(w.vertices), "frontier": len(w.vertices) - w.next_vertex,
                       "ms_vertices": w.kind_counts["ms"],
                       "n_states": self.catalog.n_states, "traces": w.n_traces,
                       "traces_per_second": rate,
                       "seconds": self.wall_before + time.perf_counter() - self.start})

    # --- stages ---------------------------------------------------------------------------
    def run(self, n_seeds, max_vertices, escape, gamma_star) -> ExploreResult:
        stopped = "done"
        self._report("start")  # before the seeds' trials: a new machine compiles the engine now
        self._seed(n_seeds)
        if not self._timed("walk", self._walk, max_vertices):
            stopped = "interrupted" if self.interrupt else "max-vertices"
        if stopped != "interrupted":
            self._timed("carry", self._carry)
        if stopped != "interrupted" and escape and not self.interrupt:
            self._timed("escape", self._escape)
        if stopped != "interrupted" and gamma_star and not self.interrupt:
            self._timed("gamma_star", self._gamma_star)
        if self.interrupt:
            stopped = "interrupted"
        self.info["stage"] = stopped
        self.info["wall_seconds"] = float(self.info.get("wall_seconds", 0.0)) + time.perf_counter() - self.start
        self.commit()
        w = self.walker
        return ExploreResult(
            str(self.writer.path), stopped, w.closed, len(w.vertices), len(w.edges),
            len(w.degenerate), len(w.failed), self.info["ms_vertices"],
            self.info["marginal_vertices"], self.catalog.n_states,
            sum(self.catalog.explored), tuple(self.catalog.sampled_only()), w.n_traces,
            self.wall_before + time.perf_counter() - self.start, time.perf_counter() - self.start,
            self.walk_seconds, self.client_seconds)

    def _timed(self, stage, method, *args):
        """Run one stage; its seconds add up in ``info["stage_seconds"]`` (over resumes)."""
        t = time.perf_counter()
        try:
            return method(*args)
        finally:
            seconds = dict(self.info.get("stage_seconds") or {})
            seconds[stage] = seconds.get(stage, 0.0) + time.perf_counter() - t
            self.info["stage_seconds"] = seconds

    def _seed(self, n_seeds):
        """Deposition seeds for a new walk; sampled-only states as seeds of a further walk."""
        if not self.walker.vertices and not self.walker.dead_ends:
            vertices, degenerate = default_seeds(self.scene, n_seeds, self.ceiling)
            for vertex in vertices:
                self.walker.add_seed(vertex)
            for positions in degenerate:
                self.walker.add_degenerate_seed(positions)
            self.info["seeds"] = len(self.walker.vertices)
            self.info["degenerate_seeds"] = len(degenerate)
        for state in self.catalog.sampled_only():
            if state in self.seeded:
                continue
            self.seeded.append(state)
            vertex = seed_from_packing(self.scene, self.catalog.positions[state], self.ceiling)
            if vertex is None:  # counted, and the state stays sampled-only (reported)
                self.info["seed_failures"] = int(self.info.get("seed_failures", 0)) + 1
            else:
                self.walker.add_seed(vertex)

    def _walk(self, max_vertices) -> bool:
        """Process vertices in id order with traces computed ahead on the workers."""
        from distributed import wait

        w = self.walker
        t_walk = time.perf_counter()
        traces_before = w.n_traces
        ahead: dict = {}
        in_flight: dict = {}
        submitted = w.next_vertex
        limit = 4 * self.workers
        ok = True
        try:
            while not w.closed:
                if self.interrupt:
                    ok = False
                    break
                while len(in_flight) < limit and submitted < len(w.vertices):
                    jobs, count = [], 0
                    while submitted < len(w.vertices) and count < self.chunk:
                        drops = w.pending(submitted)
                        jobs.append((submitted, w.vertices[submitted], drops))
                        count += len(drops)
                        submitted += 1
                    future = self.client.submit(_trace_task, self.scene_dict, self.ceiling, jobs,
                                                pure=False)
                    in_flight[future] = [vid for vid, _, _ in jobs]
                t = time.perf_counter()
                while w.next_vertex in ahead:
                    if not w.process(ahead.pop(w.next_vertex), tracer=trace_edge_compiled,
                                     max_vertices=max_vertices):
                        ok = False
                        break
                self.client_seconds += time.perf_counter() - t
                if not ok or w.closed:
                    break
                done, _ = wait(list(in_flight), return_when="FIRST_COMPLETED")
                for future in done:
                    in_flight.pop(future)
                    for vid, traces in future.result():
                        ahead[vid] = traces
                elapsed = time.perf_counter() - t_walk
                self._report("walk", (w.n_traces - traces_before) / elapsed if elapsed > 0 else math.nan)
                self._maybe_commit()
        finally:
            for future in in_flight:
                future.cancel()
            self.walk_seconds += time.perf_counter() - t_walk
        return ok

    def _map(self, task, jobs, *args):
        """Run chunks of jobs on the workers; yield their results in job order."""
        futures = [self.client.submit(task, self.scene_dict, *args, jobs[i:i + PACKING_CHUNK],
                                      pure=False)
                   for i in range(0, len(jobs), PACKING_CHUNK)]
        try:
            for future in futures:
                yield from future.result()
        finally:
            for future in futures:
                future.cancel()

    def _carry(self):
        """Soften every MS or marginal vertex not yet carried, join the catalog in id order;
        then every degenerate point (a seed or a trace's end where more than 2n constraints
        close: the soft disks resolve what the hard limit cannot), in the order met."""
        w = self.walker
        self._walk_rows()  # grows vertex_state and dead_end_state
        start = int(self.info["n_carried"])
        jobs = [(vid, v.positions, v.active, v.forces) for vid, v in
                enumerate(w.vertices[start:], start) if v.kind in ("ms", "marginal")]
        start_dead = int(self.info.get("n_carried_dead_ends", 0))
        jobs += [(-1 - k, w.dead_ends[k].trace.positions, None, None)
                 for k in range(start_dead, len(w.dead_ends))
                 if w.dead_ends[k].status == "degenerate"]
        for vid, converged, stable, positions, rattlers, eigenvalues, key in \
                self._map(_carry_task, jobs, self.mirror):
            state = CARRIED_NOT_MS
            if converged and stable:
                state, _ = self.catalog.add_explored(positions, rattlers, eigenvalues, key)
            if vid >= 0:
                self.vertex_state[vid] = state
            else:
                self.dead_end_state[-1 - vid] = state
            if state >= 0:
                self._reached.add(state)
        self.info["n_carried"] = len(w.vertices)
        self.info["n_carried_dead_ends"] = len(w.dead_ends)
        self._report("carry")
        self.commit()

    def _escape(self):
        """Escape moves from every state not yet escaped from, in state order, new ones too."""
        while int(self.info.get("escaped", 0)) < self.catalog.n_states and not self.interrupt:
            first = int(self.info.get("escaped", 0))
            jobs = [(s, self.catalog.positions[s]) for s in range(first, self.catalog.n_states)]
            record = self.info.setdefault("escape_explored", [])
            for state, moves in self._map(_escape_task, jobs, self.mirror):
                for converged, stable, positions, rattlers, eigenvalues, key in moves:
                    if converged and stable:
                        hit, _ = self.catalog.add_explored(positions, rattlers, eigenvalues, key)
                        if hit not in self._reached:
                            self._reached.add(hit)
                            record.append(hit)  # the committed record of what escapes reached
            self.info["escaped"] = first + len(jobs)
            self._report("escape")
            self.commit()

    def _gamma_star(self):
        """gamma* of every state whose gamma* is not computed yet, in state order."""
        first = int(self.info.get("gamma_star_done", 0))
        jobs = [(s, self.catalog.positions[s]) for s in range(first, self.catalog.n_states)]
        for state, value in self._map(_gamma_star_task, jobs):
            self.catalog.gamma_star[state] = value
        self.info["gamma_star_done"] = self.catalog.n_states
        self._report("gamma*")
        self.commit()
