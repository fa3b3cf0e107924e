"""Exhaustive enumeration on Dask: the hard-disk vertex walk, carried to the soft catalog.

Stages, each resumable and each merged on the client in a fixed order, so the store (vertex
and state numbering included) is the same for any number of workers, chunk size or scheduler:

1. *walk*: a breadth-first walk over the vertices of the hard-disk constraint polytope
   (:class:`mspackings.enumerate.hard.Walker`). Vertices are processed strictly in id order; Dask
   tasks trace the edges of vertices ahead of the one being merged (a trace is a pure function
   of the vertex and the dropped constraint), so parallelism changes only the speed.
2. *carry*: every vertex (but those on the walk's ceiling), in id order, is relaxed at the
   scene's gamma (:func:`mspackings.stability.soften`), classified as a trial is, and joined
   to the catalog by the catalog's identity rule (:meth:`Catalog.add_explored`); then every
   degenerate point.
3. *saddles*: from every state, in state order, eigenvector following finds the index-1
   saddles of the soft energy next to it and descends on their far sides
   (:func:`mspackings.stability.saddles_of`); an MS result outside the catalog is a new state
   and is searched from in its turn, until the catalog is closed under saddle connections.
4. *escape*: every state, in state order, is displaced along its softest modes and relaxed
   (:func:`mspackings.stability.escape_moves`); an MS result outside the catalog is a new state
   (one that may exist only for soft disks) and is escaped from in its turn.
5. *gamma**: the stiffness threshold of every state (:func:`stiffness_threshold`).

States that trials found and exploration did not are seeds of a further walk
(:func:`mspackings.enumerate.hard.seed_from_packing`): running ``explore`` again after a campaign
continues the walk from them.

Here: the entry point and its checks; the stages are :mod:`._explore_stages`, the tasks the
workers run :mod:`._explore_tasks`, the walk's rows in the store :mod:`._walk_store`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from mspackings.enumerate import Deposition, Scene
from mspackings.enumerate.hard import default_ceiling

from ._explore_stages import Exploration
from ._explore_tasks import DEFAULT_SEEDS, default_seeds
from ._reader import StoreError
from ._runner import (DEFAULT_COMMIT_INTERVAL, DEFAULT_CONNECT_TIMEOUT, DEFAULT_WORKERS,
                      RunSettings, Target, check_settings, prepare_job, running)
from ._schema import FORMAT
from ._validate import DEFAULT_SATURATION_FACTOR, check_int, check_number

__all__ = ["ExploreResult", "run_exploration", "default_seeds", "DEFAULT_SEEDS", "TRACE_CHUNK"]

#: Edge traces per Dask task of the walk.
TRACE_CHUNK = 2048
#: The walk stops, not closed, beyond this many vertices.
DEFAULT_MAX_VERTICES = 10_000_000
#: What a new store's attributes hold beside the scene, protocol, seed, identity and versions
#: (the saturation factor a later campaign on it samples with).
_NEW_STORE = {"saturation_factor": DEFAULT_SATURATION_FACTOR, "explore_settings": {},
              "identity_disagreements": {"count": 0, "trials": []},
              "spread_violations": {"count": 0, "trials": []}}


@dataclass(frozen=True)
class ExploreResult:
    """How an exploration run ended."""

    store: str
    stopped: str  # "done", "max-vertices" or "interrupted"
    closed: bool
    n_vertices: int
    vertices_done: int  # processed: every edge traced; the rest is the frontier
    run_vertices_done: int  # of those, processed by this run (in walk_seconds)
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
    #: CPU seconds of the client's process during the walk, every thread (the merge, the
    #: Dask client and, on the embedded local cluster, its scheduler); the workers' are not
    walk_client_cpu_seconds: float
    #: of those, the main thread's: the merge, the jobs and the calls into Dask
    walk_main_cpu_seconds: float

    @property
    def traces_per_second(self) -> float:
        return self.traces / self.walk_seconds if self.walk_seconds > 0 else math.nan

    @property
    def frontier(self) -> int:
        """Vertices found and not yet processed."""
        return self.n_vertices - self.vertices_done

    @property
    def frontier_seconds(self) -> float:
        """Walk time the known frontier alone would take at this run's mean time a processed
        vertex (NaN when this run processed none): an estimate of the known part of what is
        left, while the frontier of an open walk keeps growing."""
        if self.run_vertices_done == 0 or not self.walk_seconds > 0:
            return math.nan
        return self.frontier * self.walk_seconds / self.run_vertices_done

    def to_dict(self) -> dict:
        out = asdict(self)
        out["sampled_only"] = list(self.sampled_only)
        estimate = self.frontier_seconds
        return {**out, "traces_per_second": self.traces_per_second, "frontier": self.frontier,
                "frontier_seconds": None if math.isnan(estimate) else estimate}


def run_exploration(scene: Scene | dict | None, store, *, client=None,
                    workers: int = DEFAULT_WORKERS,
                    mirror: bool | None = None, seed: int | None = None,
                    ceiling: float | None = None, seeds: int = DEFAULT_SEEDS,
                    max_vertices: int = DEFAULT_MAX_VERTICES, saddles: bool = True,
                    escape: bool = True,
                    gamma_star: bool = True, chunk: int = TRACE_CHUNK,
                    commit_interval: float = DEFAULT_COMMIT_INTERVAL, progress=None,
                    handle_signals: bool = True, scheduler: str | None = None,
                    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT) -> ExploreResult:
    """Enumerate a scene's MS states into a catalog store (format /4), or resume that.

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
    saddles, escape, gamma_star : bool
        Run the saddle, escape and gamma* stages.
    chunk : int
        Edge traces per Dask task.
    commit_interval : float
        Seconds between commits during the walk and the saddle and escape stages, at least.
    progress : callable, optional
        Called with a dict after merges: stage, vertices done, frontier, MS vertices, states,
        traces per second; once first with stage ``"start"`` and ``starting`` True.
    handle_signals : bool
        Commit and return on SIGINT/SIGTERM (main thread only).
    scheduler : str, optional
        ``tcp://HOST:PORT`` or a scheduler file to connect to instead (not with ``client``).
    connect_timeout : float
        Seconds to wait for ``scheduler``.

    Returns
    -------
    ExploreResult
    """
    seeds = check_int("seeds", seeds, 1)
    max_vertices = check_int("max_vertices", max_vertices, 1)
    settings = RunSettings(chunk, workers, commit_interval, progress, client, scheduler,
                           connect_timeout, handle_signals)
    check_settings(settings, batch_name="chunk")
    if ceiling is not None:
        check_number("ceiling", ceiling, 0.0, low_open=True)
    target = prepare_job(store, scene, seed, None, mirror, command="exploration")
    walk_ceiling = _walk_ceiling(target, ceiling)
    with running(settings, target, raise_when_idle=False) as job:
        writer = job.open_store(_NEW_STORE)
        run = Exploration(job, writer, None if target.attrs is None else writer.read(),
                          walk_ceiling)
        with job.signals:
            stopped = run.run(seeds, max_vertices, saddles, escape, gamma_star)
        w, catalog = run.walker, run.catalog
        return ExploreResult(
            str(writer.path), stopped, w.closed, len(w.vertices), w.next_vertex,
            w.next_vertex - run.resumed_at_vertex, len(w.edges),
            len(w.degenerate), len(w.failed), run.info["ms_vertices"],
            run.info["marginal_vertices"], catalog.n_states, sum(catalog.explored),
            tuple(catalog.sampled_only()), w.n_traces, run.wall_before + job.seconds(),
            job.seconds(), run.walk_seconds, run.client_seconds, run.walk_client_cpu,
            run.walk_main_cpu)


def _walk_ceiling(target: Target, ceiling: float | None) -> float:
    """The walk's ceiling: a resumed walk's own, else ``ceiling`` or the default; a
    StoreError for a store the walk cannot add to, a ValueError for a ceiling too low."""
    path, attrs = target.path, target.attrs
    settings = {}
    if attrs is not None:
        if attrs["format"] != FORMAT:
            raise StoreError(f"store {str(path)!r} has format {attrs['format']!r}; "
                             f"exploration needs {FORMAT!r}: start a new store")
        if attrs["protocol"].get("name") != Deposition.name:
            raise StoreError(f"store {str(path)!r} holds a {attrs['protocol'].get('name')!r} "
                             f"catalog; exploration adds to deposition stores only")
        settings = attrs.get("explore_settings") or {}
        if settings and ceiling is not None and float(ceiling) != settings["ceiling"]:
            raise StoreError(f"ceiling {ceiling:g} differs from the store's walk "
                             f"({settings['ceiling']:g}); a resumed walk keeps its ceiling")
    scene = target.scene
    walk_ceiling = settings.get("ceiling", default_ceiling(scene) if ceiling is None
                                else float(ceiling))
    if not walk_ceiling > float(np.max(scene.diameters)):
        raise ValueError(f"ceiling must exceed the largest diameter "
                         f"({float(np.max(scene.diameters)):g}), got {walk_ceiling:g}")
    return walk_ceiling
