"""Saturation campaigns on Dask: blocks of trials, merged in strict order into a Zarr catalog.

The loop knows protocols only through their registry entry (:mod:`._registry`): its plan runs
the blocks, its arrays are created with the store, and its commit rows are stored with each
commit. Options, store and client, signals, commit cadence and progress are the runner's
(:mod:`._runner`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from mspackings.enumerate import Scene, cache_enabled, compiled_before

from ._catalog import Catalog
from ._plans import PlanArgs
from ._rate import RecentRate
from ._protocols import protocol_spec
from ._runner import (DEFAULT_COMMIT_INTERVAL, DEFAULT_CONNECT_TIMEOUT, DEFAULT_WORKERS,
                      Interrupted, Job, RunSettings, check_settings, prepare_job, running)
from ._store import CatalogStore
from ._validate import DEFAULT_SATURATION_FACTOR, check_int, check_number

__all__ = ["run_campaign", "CampaignResult",
           "DEFAULT_BATCH", "DEFAULT_COMMIT_INTERVAL", "DEFAULT_MIN_TRIALS",
           "DEFAULT_MAX_TRIALS", "DEFAULT_SATURATION_FACTOR", "DEFAULT_WORKERS"]

#: Trials per Dask task: long against a task's overhead (batches of 32 spent a sixth of a
#: 2-worker N = 7 run on that overhead), short enough to keep every worker busy.
DEFAULT_BATCH = 512
DEFAULT_MIN_TRIALS = 100
DEFAULT_MAX_TRIALS = 10_000_000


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


@dataclass(frozen=True)
class _Run:
    """One campaign run: its job, the catalog and its writer, what the store held before
    (seconds, the protocol's ``commits/`` rows of its last commit) and the stopping rule."""

    job: Job
    catalog: Catalog
    writer: CatalogStore
    wall_before: float
    last_rows: dict
    min_trials: int
    max_trials: int
    factor: float

    def done(self) -> bool:
        c = self.catalog
        return c.trials_done >= self.max_trials or (
            c.trials_done >= self.min_trials and c.saturated(self.factor))


def run_campaign(scene: Scene | dict | None, store, *, seed: int | None = None, client=None,
                 protocol=None, batch_size: int = DEFAULT_BATCH,
                 min_trials: int = DEFAULT_MIN_TRIALS, max_trials: int = DEFAULT_MAX_TRIALS,
                 saturation_factor: float = DEFAULT_SATURATION_FACTOR,
                 workers: int = DEFAULT_WORKERS,
                 commit_interval: float = DEFAULT_COMMIT_INTERVAL, mirror: bool | None = None,
                 progress=None, handle_signals: bool = True, scheduler: str | None = None,
                 connect_timeout: float = DEFAULT_CONNECT_TIMEOUT) -> CampaignResult:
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
        Worker processes of the local cluster (ignored with ``client`` or ``scheduler``).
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
    scheduler : str, optional
        ``tcp://HOST:PORT`` or a scheduler file to connect to instead (not with ``client``).
    connect_timeout : float
        Seconds to wait for ``scheduler``.

    Returns
    -------
    CampaignResult
    """
    settings = RunSettings(batch_size, workers, commit_interval, progress, client, scheduler,
                           connect_timeout, handle_signals)
    check_settings(settings)
    check_int("min_trials", min_trials, 0)
    check_int("max_trials", max_trials, 1)
    check_number("saturation_factor", saturation_factor, 1.0)
    target = prepare_job(store, scene, seed, protocol, mirror, command="campaign")
    with running(settings, target, raise_when_idle=True) as job:
        writer = job.open_store({
            "saturation_factor": saturation_factor,
            "identity_disagreements": {"count": 0, "trials": []},
            "spread_violations": {"count": 0, "trials": []}})
        catalog, wall_before, last_rows = Catalog(target.scene, mirror=target.mirror), 0.0, {}
        if target.attrs is not None:
            stored = writer.read()
            catalog = Catalog.from_stored(target.scene, stored, target.mirror)
            wall_before = float(target.attrs["wall_seconds"])
            arrays = protocol_spec(target.protocol).arrays(target.scene.n, target.protocol)
            if target.attrs["n_commits"]:
                last_rows = {where.split("/")[1]: stored.commits[where.split("/")[1]][-1]
                             for where in arrays if where.startswith("commits/")}
        return _loop(_Run(job, catalog, writer, wall_before, last_rows, min_trials,
                          max_trials, saturation_factor))


def _attrs(catalog: Catalog, factor: float) -> dict:
    return {"last_new_trial": catalog.last_new_trial, "saturated": catalog.saturated(factor),
            "saturation_factor": factor,
            "identity_disagreements": {"count": len(catalog.disagreements), "trials": catalog.disagreements},
            "spread_violations": {"count": len(catalog.violations), "trials": catalog.violations}}


def _loop(run: _Run) -> CampaignResult:
    """Submit, merge in trial order and commit until the run is done, interrupted or fails."""
    from distributed import as_completed

    job, catalog, writer, t = run.job, run.catalog, run.writer, run.job.target
    first_trial = catalog.trials_done
    rate = RecentRate(first_trial, job.start)
    merge_seconds = commit_seconds = 0.0
    signals = job.signals
    plan = protocol_spec(t.protocol).plan(PlanArgs(
        job.client, t.scene, t.protocol, t.seed, t.mirror, job.settings.batch_size,
        run.max_trials, job.workers, catalog.trials_done, run.last_rows))

    def commit():
        nonlocal commit_seconds
        commit_seconds += job.commit(lambda: writer.commit(
            catalog, _attrs(catalog, run.factor), run.wall_before + job.seconds(),
            plan.commit_rows(catalog.trials_done)))
        if signals:
            raise Interrupted

    def final_commit():
        plan.cancel()
        try:
            commit()
        except Interrupted:
            pass

    failure = None
    merging = False  # still True when a failure came out of a merge
    with signals:
        # before the first batch: a new machine compiles the engine now
        job.report({"trials_done": first_trial, "n_states": catalog.n_states, "starting": True,
                    "last_new_trial": catalog.last_new_trial, "seconds": run.wall_before,
                    "trials_per_second": math.nan, "p_new": math.nan})
        queue = as_completed()
        unsaved = False
        try:
            if not run.done():
                _compile_first(job)
                if signals:
                    raise Interrupted
                queue.update(plan.submit())
                for future in queue:
                    plan.receive(future)
                    started = job.seconds()
                    merged_from = catalog.trials_done
                    merging = True  # a batch is merged whole (or up to the stop), never cut
                    with signals.shielded():
                        while (batch := plan.ready.get(catalog.trials_done)) is not None \
                                and not run.done():
                            del plan.ready[catalog.trials_done]
                            merged = catalog.merge_batch(batch, stop=run.max_trials,
                                                         saturation=(run.factor, run.min_trials))
                            plan.merged(batch, merged)
                    merging = False
                    merge_seconds += job.seconds() - started
                    if signals:
                        raise Interrupted
                    job.report(_snapshot(catalog, rate, job, run.wall_before))
                    if run.done():
                        break
                    unsaved = unsaved or catalog.trials_done > merged_from
                    if unsaved and job.commit_due():
                        commit()
                        unsaved = False
                    queue.update(plan.submit())
        except Interrupted:
            pass
        except BaseException as exc:  # a runtime failure keeps what was merged whole
            failure = exc
        if merging:  # a batch half-merged (an error, or KeyboardInterrupt without the
            plan.cancel()  # handlers) is not committed: the store keeps its last commit
        else:
            final_commit()
    if failure is not None:
        raise failure
    elapsed = job.seconds()
    saturated = catalog.saturated(run.factor)
    stopped = ("interrupted" if signals and not run.done() else
               "saturated" if saturated and catalog.trials_done >= run.min_trials else
               "max-trials")
    return CampaignResult(
        str(writer.path), stopped, saturated, catalog.trials_done,
        catalog.n_states, catalog.last_new_trial, catalog.ms_trials, run.wall_before + elapsed,
        elapsed, catalog.trials_done - first_trial, merge_seconds, commit_seconds,
        len(catalog.disagreements), len(catalog.violations),
        tuple(catalog.sampled_only()) if any(catalog.explored) else ())


def _compile_first(job) -> None:
    """On a machine's first campaign on the local cluster, the protocol's compile split over the
    workers (its registry entry's ``compile_shares``) before any trial: the workers share the
    machine's compile cache, so each share is compiled once and read by the others.

    Only a speed-up: a share that fails leaves its part to the first batches (which raise any
    error that is real), and a worker lost in a share hands it to the other.
    """
    shares = protocol_spec(job.target.protocol).compile_shares
    if not (shares and job.local and job.workers >= 2 and cache_enabled()
            and not compiled_before()):
        return
    scene = job.target.scene.to_dict()
    try:
        job.on_workers([(share, scene) for share in shares])
    except Interrupted:
        raise
    except Exception:  # the batches compile what a failed share left
        pass


def _snapshot(catalog, rate, job, wall_before) -> dict:
    now = time.perf_counter()
    done = catalog.trials_done
    return {"trials_done": done, "n_states": catalog.n_states,
            "last_new_trial": catalog.last_new_trial, "seconds": wall_before + now - job.start,
            "trials_per_second": rate.update(done, now),
            "p_new": catalog.singletons() / done if done else math.nan}
