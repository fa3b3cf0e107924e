"""The stages of one exploration run (:func:`._explore.run_exploration`): seeds, the walk, the
carry to the soft scene, the saddle search, the escape moves and gamma*, each merged on the
client in a fixed order and committed through the runner's job (:mod:`._runner`)."""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np

from mspackings.enumerate.hard import Walker, seed_from_packing, trace_jobs
from mspackings.stability import degenerate_bases

from ._catalog import Catalog
from ._explore_tasks import (carry_task, default_seeds, escape_task, gamma_star_task,
                             saddle_task, trace_task)
from ._rate import RecentRate
from ._schema import CARRIED_NOT_MS, EMPTY_EXPLORATION, FIRST_REACH, NOT_CARRIED, VERTEX_KINDS
from ._walk_store import SaddleRows, restore_saddles, restore_walk, walk_rows

__all__ = ["Exploration", "PACKING_CHUNK", "CARRY_CHUNK"]

#: Packings per Dask task of the carry, saddle, escape and gamma* stages.
PACKING_CHUNK = 16
#: Vertices per Dask task of the carry (each a soft relaxation and an MS test, about half a
#: millisecond at N = 7).
CARRY_CHUNK = 256
#: Trace tasks in flight per worker. A vertex's edges are traced on a worker before the
#: merge has marked the edges that lower vertices' traces reach, and those traces are thrown
#: away: at N = 7, 2 workers and 2048 edges a task, 7 % of the traces with one task ahead
#: per worker, 11 % with two, and the walk was no faster with two (measured, docs/benchmarks.md).
TASKS_AHEAD = 1


class Exploration:
    """One run: the walker, the catalog and its store writer, on a runner's job."""

    def __init__(self, job, writer, stored, ceiling):
        t = job.target
        self.job, self.writer = job, writer
        self.scene, self.mirror, self.ceiling = t.scene, t.mirror, ceiling
        self.chunk = job.settings.batch_size
        self.scene_dict = t.scene.to_dict()
        self.client_seconds = self.walk_seconds = 0.0
        self.walk_client_cpu = self.walk_main_cpu = 0.0
        self.walker = Walker(t.scene, ceiling, t.mirror)
        if stored is None:
            self.catalog = Catalog(t.scene, mirror=t.mirror)
            self.info = dict(EMPTY_EXPLORATION)
            self.attrs = {"identity_disagreements": {"count": 0, "trials": []},
                          "spread_violations": {"count": 0, "trials": []}, "last_new_trial": -1,
                          "saturated": False}
            self.wall_before = 0.0
            self.vertex_state, self.dead_end_state = [], []
            self.saddle_rows = SaddleRows()
            self.seeded = []
        else:
            a = stored.attrs
            self.catalog = Catalog.from_stored(t.scene, stored, t.mirror)
            self.info = {**EMPTY_EXPLORATION, **a.get("explore", {})}
            self.attrs = {k: a[k] for k in ("identity_disagreements", "spread_violations",
                                            "last_new_trial", "saturated")}
            self.wall_before = float(a["wall_seconds"])
            self.vertex_state, self.dead_end_state = restore_walk(self.walker, stored.explore,
                                                                  self.info)
            self.saddle_rows = restore_saddles(stored.explore)
            self.seeded = list(self.info.get("seeded_states", []))
        self._reached = {int(k) for k in np.flatnonzero(self.catalog.explored)}
        self.resumed_at_vertex = self.walker.next_vertex  # this run's rate counts from here

    @property
    def interrupted(self) -> bool:
        return bool(self.job.signals)

    # --- store ----------------------------------------------------------------------------
    def _grow_states(self):
        """One carried state per vertex and dead end, NOT_CARRIED for those the walk added."""
        w = self.walker
        self.vertex_state += [NOT_CARRIED] * (len(w.vertices) - len(self.vertex_state))
        self.dead_end_state += [NOT_CARRIED] * (len(w.dead_ends) - len(self.dead_end_state))

    def commit(self):
        t = time.perf_counter()
        w = self.walker
        self.info.update({"n_vertices": len(w.vertices), "n_edges": len(w.edges),
                          "n_dead_ends": len(w.dead_ends),
                          "n_degenerate": len(w.degenerate), "n_failed": len(w.failed),
                          "vertices_done": w.next_vertex, "traces": w.n_traces,
                          "client_traces": w.client_traces,
                          "closed": w.closed, "seeded_states": self.seeded,
                          "ms_vertices": w.kind_counts["ms"],
                          "marginal_vertices": w.kind_counts["marginal"],
                          "disagreements": self.catalog.explored_disagreements,
                          "n_saddles": len(self.saddle_rows),
                          "wall_seconds": self.info.get("wall_seconds", 0.0)})
        self._grow_states()
        wall = self.wall_before + self.job.seconds()
        self.job.commit(lambda: self.writer.commit(
            self.catalog, {**self.attrs, "explore": self.info,
                           "explore_settings": {"ceiling": self.ceiling}},
            wall, walk=walk_rows(w, self.vertex_state, self.dead_end_state, self.saddle_rows)))
        self.client_seconds += time.perf_counter() - t

    def _maybe_commit(self):
        if self.job.commit_due():
            self.commit()

    def _report(self, stage, rate=math.nan):
        w = self.walker
        self.job.report({"stage": stage, "starting": stage == "start",
                         "vertices_done": w.next_vertex,
                         "n_vertices": len(w.vertices), "frontier": len(w.vertices) - w.next_vertex,
                         "ms_vertices": w.kind_counts["ms"],
                         "n_states": self.catalog.n_states, "traces": w.n_traces,
                         "traces_per_second": rate,
                         "seconds": self.wall_before + self.job.seconds()})

    # --- stages ---------------------------------------------------------------------------
    def run(self, n_seeds, max_vertices, saddles, escape, gamma_star) -> str:
        """All stages (those not done yet) and the last commit; how the run stopped."""
        stopped = "done"
        self._report("start")  # before the seeds' trials: a new machine compiles the engine now
        self._seed(n_seeds)
        if not self._timed("walk", self._walk, max_vertices):
            stopped = "interrupted" if self.interrupted else "max-vertices"
        if stopped != "interrupted":
            self._timed("carry", self._carry)
        if stopped != "interrupted" and saddles and not self.interrupted:
            self._timed("saddles", self._saddles)
        if stopped != "interrupted" and escape and not self.interrupted:
            self._timed("escape", self._escape)
        if stopped != "interrupted" and gamma_star and not self.interrupted:
            self._timed("gamma_star", self._gamma_star)
        if self.interrupted:
            stopped = "interrupted"
        self.info["stage"] = stopped
        self.info["wall_seconds"] = float(self.info.get("wall_seconds", 0.0)) + self.job.seconds()
        self.commit()
        return stopped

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
        t_walk, cpu_walk, main_walk = time.perf_counter(), time.process_time(), time.thread_time()
        rate = RecentRate(w.n_traces, t_walk)
        ahead: dict = {}
        in_flight: dict = {}
        submitted = w.next_vertex
        limit = TASKS_AHEAD * self.job.workers
        ok = True
        try:
            while not w.closed:
                if self.interrupted:
                    ok = False
                    break
                while len(in_flight) < limit and submitted < len(w.vertices):
                    jobs, submitted = trace_jobs(w, submitted, self.chunk)
                    future = self.job.client.submit(trace_task, self.scene_dict, self.ceiling,
                                                    self.mirror, jobs, pure=False)
                    in_flight[future] = jobs.first_vertex
                t = time.perf_counter()
                while w.next_vertex in ahead:
                    if not w.process_batch(ahead.pop(w.next_vertex), max_vertices):
                        ok = False
                        break
                self.client_seconds += time.perf_counter() - t
                if not ok or w.closed:
                    break
                done, _ = wait(list(in_flight), return_when="FIRST_COMPLETED")
                t = time.perf_counter()
                for future in done:
                    in_flight.pop(future)
                    batch = future.result()
                    ahead[batch.first_vertex] = batch
                self.client_seconds += time.perf_counter() - t
                self._report("walk", rate.update(w.n_traces, time.perf_counter()))
                self._maybe_commit()
        finally:
            for future in in_flight:
                future.cancel()
            self.walk_seconds += time.perf_counter() - t_walk
            self.walk_client_cpu += time.process_time() - cpu_walk
            self.walk_main_cpu += time.thread_time() - main_walk
        return ok

    def _map(self, task, jobs, *args, chunk=PACKING_CHUNK):
        """Run chunks of ``chunk`` jobs on the workers, a bounded number in flight; yield their
        results in job order. ``jobs``: a sequence (its length and slices; the carry's builds
        each slice when it is submitted)."""
        starts = range(0, len(jobs), chunk)
        ahead = max(4, 4 * self.job.workers)
        futures = deque()
        try:
            for first in starts:
                futures.append(self.job.client.submit(task, self.scene_dict, *args,
                                                      jobs[first:first + chunk], pure=False))
                if len(futures) >= ahead:
                    yield from futures.popleft().result()
            while futures:
                yield from futures.popleft().result()
        finally:
            for future in futures:
                future.cancel()

    def _carry(self):
        """Soften every vertex not yet carried, join the catalog in id order; then every
        degenerate point (a seed or a trace's end where more than 2n constraints close: the soft
        disks resolve what the hard limit cannot), in the order met. Commits when due (the
        vertices carried so far) and stops on a signal.

        Every vertex, not only the minima of the hard limit: at a finite gamma a state may lie
        next to a vertex whose balance needs a negative force, and the carry of that vertex can
        land on it (docs/model.md, *Completeness at the scene's gamma*). A ceiling vertex is left out: its
        balance needs the walk's lid, which the scene does not have. A vertex is carried when
        no committed carry reached it (beyond ``n_carried``: a kill between a commit's columns
        and its attributes leaves the columns ahead) or its state says it was never carried (a
        store whose carry took the minima only).
        """
        w = self.walker
        self._grow_states()
        committed = int(self.info["n_carried"])
        arrays = w.vertex_arrays()
        state = np.asarray(self.vertex_state)
        todo = np.flatnonzero((arrays["kind"] != VERTEX_KINDS.index("ceiling"))
                              & ((np.arange(len(state)) >= committed) | (state == NOT_CARRIED)))
        jobs = _CarryJobs(todo, arrays)
        start_dead = int(self.info.get("n_carried_dead_ends", 0))
        for k in range(start_dead, len(w.dead_ends)):
            if w.dead_ends[k].status == "degenerate":
                positions = w.dead_ends[k].trace.positions
                jobs.extra.append((-1 - k, positions, None, None))  # the least-squares balance
                jobs.extra += [(-1 - k, positions, active, forces)
                               for active, forces in degenerate_bases(self.scene, positions)]
        # a dead end's state is the first MS state of its jobs; the committed record keeps the
        # states its other bases were the first to reach
        record = self.info.setdefault(FIRST_REACH["degenerate"], [])
        merged = 0
        for vid, converged, stable, positions, rattlers, eigenvalues, key in \
                self._map(carry_task, jobs, self.mirror, chunk=CARRY_CHUNK):
            state = CARRIED_NOT_MS
            if converged and stable:
                state, _ = self.catalog.add_explored(positions, rattlers, eigenvalues, key)
            if vid >= 0:
                self.vertex_state[vid] = state
                self.info["n_carried"] = vid + 1  # jobs merge in id order
            elif self.dead_end_state[-1 - vid] < 0:
                self.dead_end_state[-1 - vid] = state
            elif state >= 0 and state not in self._reached:
                record.append(state)
            if state >= 0:
                self._reached.add(state)
            merged += 1
            if merged % CARRY_CHUNK == 0:  # a task's results merged: a commit when due
                self._maybe_commit()
                if self.interrupted:
                    break
        else:
            self.info["n_carried"] = len(w.vertices)
            self.info["n_carried_dead_ends"] = len(w.dead_ends)
        self._report("carry")
        self.commit()

    def _closure(self, stage, counter, task, merge):
        """Run ``task`` from every state not yet done (``info[counter]``), in state order, and
        from the states it adds: the catalog closed under ``task``. ``merge(state, result)``
        takes each state's result; states are merged in order, so what a commit holds is a
        prefix of the search. Commits when due; stops on a signal."""
        while int(self.info.get(counter, 0)) < self.catalog.n_states and not self.interrupted:
            first = int(self.info.get(counter, 0))
            jobs = [(s, self.catalog.positions[s]) for s in range(first, self.catalog.n_states)]
            for state, result in self._map(task, jobs, self.mirror):
                merge(state, result)
                self.info[counter] = state + 1
                if self.interrupted:
                    break
                self._maybe_commit()
            self._report(stage)
            self.commit()

    def _reach(self, record, side) -> int:
        """The state of a classified packing ``side`` (added when new), CARRIED_NOT_MS when it
        is not MS; a state no stage reached before goes into ``record``, the committed record
        of what a stage reached first."""
        converged, stable, positions, rattlers, eigenvalues, key = side
        if not (converged and stable):
            return CARRIED_NOT_MS
        hit, _ = self.catalog.add_explored(positions, rattlers, eigenvalues, key)
        if hit not in self._reached:
            self._reached.add(hit)
            record.append(hit)
        return hit

    def _saddles(self):
        """The saddles next to every state (:func:`saddles_of`), one per transition stored with
        the states its sides reach: the catalog closed under saddle connections."""
        record = self.info.setdefault(FIRST_REACH["saddle"], [])

        def merge(state, saddles):
            self.info["saddles_found"] = int(self.info.get("saddles_found", 0)) + len(saddles)
            for energy, positions, sides in saddles:
                joined = [self._reach(record, side) for side in sides]
                self.saddle_rows.add(state, joined, energy, positions)
        self._closure("saddles", "saddle_searched", saddle_task, merge)

    def _escape(self):
        """Escape moves from every state, the catalog closed under them (a cross-check)."""
        record = self.info.setdefault(FIRST_REACH["escape"], [])

        def merge(state, moves):
            for move in moves:
                self._reach(record, move)
        self._closure("escape", "escaped", escape_task, merge)

    def _gamma_star(self):
        """gamma* of every state whose gamma* is not computed yet, in state order."""
        first = int(self.info.get("gamma_star_done", 0))
        jobs = [(s, self.catalog.positions[s]) for s in range(first, self.catalog.n_states)]
        for state, value in self._map(gamma_star_task, jobs):
            self.catalog.gamma_star[state] = value
        self.info["gamma_star_done"] = self.catalog.n_states
        self._report("gamma*")
        self.commit()


class _CarryJobs:
    """The carry's jobs ``(id, positions, active, forces)``: the vertices ``ids`` from the
    walker's arrays, each built when its task is submitted, then the ``extra`` jobs of the
    degenerate points."""

    def __init__(self, ids, arrays):
        self.ids, self.arrays, self.extra = ids, arrays, []

    def __len__(self):
        return len(self.ids) + len(self.extra)

    def __getitem__(self, window: slice):
        a = self.arrays
        out = [(int(v), a["positions"][v], tuple(int(k) for k in a["active"][v]),
                a["forces"][v]) for v in self.ids[window]]
        start, stop, _ = window.indices(len(self))
        lo, hi = max(0, start - len(self.ids)), max(0, stop - len(self.ids))
        return out + self.extra[lo:hi]
