"""Saturation campaigns on Dask: blocks of trials, merged in strict order into a Zarr catalog.

The loop knows protocols only through their registry entry (:mod:`._protocols`): its plan runs
the blocks, its arrays are created with the store, and its commit rows are stored with each
commit; settings are resolved and checked once, by :func:`._validate.prepare`.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import threading
import time
from contextlib import ExitStack
from dataclasses import asdict, dataclass

from mspackings.enumerate import Scene

from ._catalog import Catalog
from ._cluster import LocalClient
from ._protocols import protocol_spec
from ._provenance import identity_settings, versions
from ._rate import RecentRate
from ._store import CatalogStore, check_new_store_path, store_lock
from ._validate import check_int, check_number, prepare

__all__ = ["run_campaign", "CampaignResult", "versions", "identity_settings", "CampaignInterrupted",
           "DEFAULT_BATCH", "DEFAULT_COMMIT_INTERVAL", "DEFAULT_MIN_TRIALS",
           "DEFAULT_MAX_TRIALS", "DEFAULT_SATURATION_FACTOR", "DEFAULT_WORKERS"]

#: Trials per Dask task: 128 N = 7 trials take about 70 ms, long against a task's overhead
#: (batches of 32 spent a sixth of a 2-worker run on that overhead).
DEFAULT_BATCH = 512
DEFAULT_COMMIT_INTERVAL = 5.0
DEFAULT_MIN_TRIALS = 100
DEFAULT_MAX_TRIALS = 10_000_000
#: The factor of the saturation rule (docs/model.md): trials done >= 10 x the newest state's trial.
DEFAULT_SATURATION_FACTOR = 10.0
DEFAULT_WORKERS = 2


class CampaignInterrupted(Exception):
    """Raised inside the loop by SIGINT/SIGTERM; the campaign commits and returns."""


@dataclass(frozen=True)
class CampaignResult:
    """How a campaign run ended."""

    store: str
    stopped: str  # "saturated", "max-trials" or "interrupted"
    saturated: bool
    trials_done: int
    n_states: int
    last_new_trial: int
    ms_trials: int
    wall_seconds: float
    run_seconds: float
    trials_this_run: int
    merge_seconds: float
    commit_seconds: float
    identity_disagreements: int
    spread_violations: int
    #: states this catalog's trials found that its exploration did not (0 without exploration)
    sampled_only: tuple = ()

    @property
    def trials_per_second(self) -> float:
        return self.trials_this_run / self.run_seconds if self.run_seconds > 0 else math.nan

    def to_dict(self) -> dict:
        return {**asdict(self), "sampled_only": list(self.sampled_only),
                "trials_per_second": self.trials_per_second}


@dataclass
class _Run:
    catalog: Catalog
    store: CatalogStore
    wall_before: float
    last_rows: dict  # the protocol's ``commits/`` rows of the last commit (a resume), or {}


def run_campaign(scene: Scene | dict | None, store, *, seed: int | None = None, client=None,
                 protocol=None, batch_size: int = DEFAULT_BATCH,
                 min_trials: int = DEFAULT_MIN_TRIALS, max_trials: int = DEFAULT_MAX_TRIALS,
                 saturation_factor: float = DEFAULT_SATURATION_FACTOR,
                 workers: int = DEFAULT_WORKERS,
                 commit_interval: float = DEFAULT_COMMIT_INTERVAL, mirror: bool | None = None,
                 progress=None, handle_signals: bool = True) -> CampaignResult:
    """Run or resume a saturation campaign into a Zarr catalog store.

    Trials are run in Dask batches and merged in strict trial order, so the catalog is the same
    for any number of workers, batch size or scheduler. The campaign stops at the smallest trial
    count that meets ``trials_done >= saturation_factor * (last_new_trial + 1)`` (and at least
    ``min_trials``), or at ``max_trials``.

    Parameters
    ----------
    scene : Scene, dict or None
        The system. On a resume ``None`` takes the store's scene and anything given must match
        it; for a new store a dict of Scene options completes the default scene
        (``_validate.DEFAULT_SCENE``: N = 4, width 2.65).
    store : str or path-like
        Store directory; created if missing, resumed if it holds a catalog.
    seed : int, optional
        Campaign seed (default 0 for a new store); must match a resumed store's.
    client : distributed.Client, optional
        The caller's Dask client; default a local cluster of ``workers`` processes with one
        thread each.
    protocol : settings of a registered protocol, dict or None
        Default ``Deposition()``; a dict holds settings and optionally ``name`` (see
        ``_protocols``); must match a resumed store's. With :class:`Vibrated`, trial
        ``t = j K + c`` is cycle ``j`` of chain ``c``; Dask tasks then run blocks of cycles of
        groups of chains, each depending on the previous block of its group.
    batch_size, min_trials, max_trials : int
        Trials per Dask task; the bounds on the trial count.
    saturation_factor : float
        The factor of the saturation rule (docs/model.md: 10).
    workers : int
        Worker processes of the local cluster (ignored with ``client``).
    commit_interval : float
        Seconds between two commits at least (one also comes at the end and on a signal).
    mirror : bool, optional
        Identify mirror images (default True); must match a resumed store's.
    progress : callable, optional
        Called with a dict after each merged batch (trials done, states, the newest state's
        trial, seconds, trials per second over the last 30 s, P(new)), and once before the
        first batch with ``starting`` True.
    handle_signals : bool
        Commit and return on SIGINT/SIGTERM (main thread only).

    Returns
    -------
    CampaignResult
    """
    check_int("batch_size", batch_size, 1)
    check_int("min_trials", min_trials, 0)
    check_int("max_trials", max_trials, 1)
    check_int("workers", workers, 1)
    check_number("saturation_factor", saturation_factor, 1.0)
    check_number("commit_interval", commit_interval, 0.0)
    scene, seed, protocol, mirror, attrs = prepare(store, scene, seed, protocol, mirror)
    spec = protocol_spec(protocol)
    path = check_new_store_path(store)
    with ExitStack() as stack:
        if attrs is not None:
            stack.enter_context(store_lock(path))
        if client is None:
            client = stack.enter_context(LocalClient(workers))
        if attrs is not None:
            writer = CatalogStore.open_for_resume(path, attrs)
            stored = writer.read()
            catalog = Catalog.from_stored(scene, stored, mirror)
            last_rows = ({name: stored.commits[name][-1] for name in
                          (where.split("/")[1] for where in spec.arrays(scene.n, protocol)
                           if where.startswith("commits/"))}
                         if attrs["n_commits"] else {})
            run = _Run(catalog, writer, float(attrs["wall_seconds"]), last_rows)
        else:
            writer = create_store(path, scene, seed, protocol, mirror, stack, {
                "saturation_factor": saturation_factor,
                "identity_disagreements": {"count": 0, "trials": []},
                "spread_violations": {"count": 0, "trials": []}})
            run = _Run(Catalog(scene, mirror=mirror), writer, 0.0, {})
        return _loop(run, client, scene, seed, protocol, mirror, batch_size, min_trials,
                     max_trials, saturation_factor, commit_interval, progress, handle_signals)


def create_store(path, scene, seed, protocol, mirror, stack, attrs: dict) -> CatalogStore:
    """A new store at ``path`` for a campaign or a walk, with the protocol's arrays.

    It is built beside its place (locked) and renamed in: a kill while creating leaves no
    half-made store at the path.
    """
    building = path.parent / f".{path.name}.creating-{os.getpid()}"
    shutil.rmtree(building, ignore_errors=True)
    building.mkdir(parents=True)
    stack.enter_context(store_lock(building))
    CatalogStore.create(building, scene.n, {
        "scene": scene.to_dict(), "protocol": protocol.to_dict(), "seed": seed,
        "identity": identity_settings(mirror), "versions": versions(), **attrs},
        protocol_spec(protocol).arrays(scene.n, protocol))
    if path.is_dir():
        path.rmdir()  # an empty directory given as the store (prepare checked it)
    os.rename(building, path)
    return CatalogStore.reopen(path)


def _attrs(catalog: Catalog, factor: float) -> dict:
    return {"last_new_trial": catalog.last_new_trial, "saturated": catalog.saturated(factor),
            "saturation_factor": factor,
            "identity_disagreements": {"count": len(catalog.disagreements), "trials": catalog.disagreements},
            "spread_violations": {"count": len(catalog.violations), "trials": catalog.violations}}


def _loop(run, client, scene, seed, protocol, mirror, batch_size, min_trials, max_trials, factor,
          commit_interval, progress, handle_signals):
    from distributed import as_completed

    catalog, writer = run.catalog, run.store
    start_time = time.perf_counter()
    first_trial = catalog.trials_done
    rate = RecentRate(first_trial, start_time)
    merge_seconds = commit_seconds = 0.0
    interrupted = threading.Event()
    busy = threading.Event()  # merging or committing: a signal then only marks the run

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    args = (client, scene, protocol, seed, mirror, batch_size, max_trials, workers)
    plan = protocol_spec(protocol).plan(*args, catalog.trials_done, run.last_rows)

    def done() -> bool:
        return catalog.trials_done >= max_trials or (
            catalog.trials_done >= min_trials and catalog.saturated(factor))

    def commit():
        nonlocal commit_seconds
        t = time.perf_counter()
        busy.set()
        try:
            writer.commit(catalog, _attrs(catalog, factor), run.wall_before + t - start_time,
                          plan.commit_rows(catalog.trials_done))
        finally:
            busy.clear()
        commit_seconds += time.perf_counter() - t
        if interrupted.is_set():
            raise CampaignInterrupted

    previous = {}
    if handle_signals and threading.current_thread() is threading.main_thread():
        def on_signal(signum, frame):
            first = not interrupted.is_set()
            interrupted.set()
            if first and not busy.is_set():
                raise CampaignInterrupted
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)

    if progress is not None:  # before the first batch: a new machine compiles the engine now
        progress({"trials_done": first_trial, "n_states": catalog.n_states, "starting": True,
                  "last_new_trial": catalog.last_new_trial, "seconds": run.wall_before,
                  "trials_per_second": math.nan, "p_new": math.nan})
    queue = as_completed()
    last_commit = time.perf_counter()

    def submit():
        for future in plan.submit():
            queue.add(future)

    def final_commit():
        plan.cancel()
        try:
            commit()
        except CampaignInterrupted:
            pass

    failure = None
    merging = False  # still True when a failure came out of a merge
    unsaved = False
    try:
        if not done():
            submit()
            for future in queue:
                plan.receive(future)
                t = time.perf_counter()
                merged_from = catalog.trials_done
                busy.set()  # a batch is merged whole (or up to the stop), never cut by a signal
                merging = True
                try:
                    while (batch := plan.ready.get(catalog.trials_done)) is not None \
                            and not done():
                        del plan.ready[catalog.trials_done]
                        merged = catalog.merge_batch(batch, stop=max_trials,
                                                     saturation=(factor, min_trials))
                        plan.merged(batch, merged)
                finally:
                    busy.clear()
                merging = False
                merge_seconds += time.perf_counter() - t
                if interrupted.is_set():
                    raise CampaignInterrupted
                if progress is not None:
                    progress(_snapshot(catalog, rate, start_time, run.wall_before))
                if done():
                    break
                unsaved = unsaved or catalog.trials_done > merged_from
                if unsaved and time.perf_counter() - last_commit >= commit_interval:
                    commit()
                    unsaved = False
                    last_commit = time.perf_counter()
                submit()
    except CampaignInterrupted:
        pass
    except BaseException as exc:  # a runtime failure keeps what was merged whole
        failure = exc
    try:
        if merging:  # a batch half-merged (an error, or KeyboardInterrupt without the
            plan.cancel()  # handlers) is not committed: the store keeps its last commit
        else:
            final_commit()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if failure is not None:
        raise failure
    elapsed = time.perf_counter() - start_time
    stopped = ("interrupted" if interrupted.is_set() and not done() else
               "saturated" if catalog.saturated(factor) and catalog.trials_done >= min_trials
               else "max-trials")
    return CampaignResult(
        str(writer.path), stopped, catalog.saturated(factor), catalog.trials_done,
        catalog.n_states, catalog.last_new_trial, catalog.ms_trials, run.wall_before + elapsed,
        elapsed, catalog.trials_done - first_trial, merge_seconds, commit_seconds,
        len(catalog.disagreements), len(catalog.violations),
        tuple(catalog.sampled_only()) if any(catalog.explored) else ())


def _snapshot(catalog, rate, start_time, wall_before) -> dict:
    now = time.perf_counter()
    done = catalog.trials_done
    return {"trials_done": done, "n_states": catalog.n_states,
            "last_new_trial": catalog.last_new_trial, "seconds": wall_before + now - start_time,
            "trials_per_second": rate.update(done, now),
            "p_new": catalog.singletons() / done if done else math.nan}

