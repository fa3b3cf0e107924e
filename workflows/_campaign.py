"""Saturation campaigns on Dask: batches of trials, merged in strict order into a Zarr catalog."""

from __future__ import annotations

import importlib.metadata
import logging
import math
import os
import shutil
import signal
import threading
import time
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path

from mspackings.enumerate import Deposition, Scene, acceptance_rate
from mspackings.graphs import SAME_MICROSTATE, key_algorithm
from mspackings.stability import SPECTRUM_TOLERANCE

from ._batch import run_batch
from ._catalog import Catalog
from ._store import CatalogStore, StoreError, _check_path, _read_attrs, store_lock

__all__ = ["run_campaign", "CampaignResult", "versions", "identity_settings", "CampaignInterrupted"]

DEFAULT_BATCH = 32
DEFAULT_COMMIT_INTERVAL = 5.0


class CampaignInterrupted(Exception):
    """Raised inside the loop by SIGINT/SIGTERM; the campaign commits and returns."""


def versions() -> dict:
    """Versions of the package and of the libraries whose behaviour a store depends on."""
    out = {}
    for name, dist in (("mspackings", "mspackings"), ("numpy", "numpy"), ("numba", "numba"),
                       ("dask", "dask"), ("distributed", "distributed"), ("zarr", "zarr"),
                       ("networkx", "networkx"), ("pynauty", "pynauty")):
        try:
            out[name] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def identity_settings(mirror: bool = True) -> dict:
    """The identity conventions a store records."""
    v = versions()
    return {"spectral_tolerance": SPECTRUM_TOLERANCE, "mirror": bool(mirror),
            "same_microstate": SAME_MICROSTATE, "graph_key_algorithm": key_algorithm(),
            "pynauty": v["pynauty"], "networkx": v["networkx"]}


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

    @property
    def trials_per_second(self) -> float:
        return self.trials_this_run / self.run_seconds if self.run_seconds > 0 else math.nan

    def to_dict(self) -> dict:
        return {**asdict(self), "trials_per_second": self.trials_per_second}


def _check_int(name, value, low):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return value


@dataclass
class _Run:
    catalog: Catalog
    store: CatalogStore
    wall_before: float


def _prepare(path: Path, scene, seed, protocol, mirror):
    """Validate against an existing store or the new settings; nothing is written here."""
    if path.is_dir() and not any(path.iterdir()):
        pass  # an empty directory: a new store
    elif path.exists():
        attrs = _read_attrs(path)
        stored_scene = Scene.from_dict(attrs["scene"])
        if scene is not None and scene.to_dict() != stored_scene.to_dict():
            diff = sorted(k for k, v in scene.to_dict().items() if attrs["scene"].get(k) != v)
            raise StoreError(f"scene differs from the store's in {', '.join(diff)}; a resumed "
                             f"campaign keeps its scene")
        if seed is not None and seed != attrs["seed"]:
            raise StoreError(f"seed {seed} differs from the store's seed {attrs['seed']}")
        stored_protocol = Deposition.from_dict(attrs["protocol"])
        if protocol is not None and protocol.to_dict() != stored_protocol.to_dict():
            raise StoreError("protocol differs from the store's; a resumed campaign keeps its protocol")
        if mirror is not None and bool(mirror) != attrs["identity"]["mirror"]:
            raise StoreError("mirror convention differs from the store's")
        return stored_scene, attrs["seed"], stored_protocol, attrs["identity"]["mirror"], True
    if scene is None:
        raise ValueError("scene is required for a new store")
    acceptance_rate(scene)  # a scene whose start cannot be drawn is refused before any write
    seed = 0 if seed is None else seed
    _check_int("seed", seed, 0)
    return scene, seed, protocol or Deposition(), True if mirror is None else bool(mirror), False


def run_campaign(scene: Scene | None, store, *, seed: int | None = None, client=None,
                 protocol: Deposition | None = None, batch_size: int = DEFAULT_BATCH,
                 min_trials: int = 100, max_trials: int = 10_000_000,
                 saturation_factor: float = 10.0, workers: int = 2,
                 commit_interval: float = DEFAULT_COMMIT_INTERVAL, mirror: bool | None = None,
                 progress=None, handle_signals: bool = True) -> CampaignResult:
    """Run or resume a saturation campaign into a Zarr catalog store.

    Trials are run in Dask batches and merged in strict trial order, so the catalog is the same
    for any number of workers, batch size or scheduler. The campaign stops at the smallest trial
    count that meets ``trials_done >= saturation_factor * (last_new_trial + 1)`` (and at least
    ``min_trials``), or at ``max_trials``.

    Parameters
    ----------
    scene : Scene or None
        The system; ``None`` resumes an existing store with its own scene.
    store : str or path-like
        Store directory; created if missing, resumed if it holds a catalog.
    seed : int, optional
        Campaign seed (default 0 for a new store); must match a resumed store's.
    client : distributed.Client, optional
        The caller's Dask client; default a local cluster of ``workers`` processes with one
        thread each.
    protocol : Deposition, optional
        Must match a resumed store's.
    batch_size, min_trials, max_trials : int
        Trials per Dask task; the bounds on the trial count.
    saturation_factor : float
        The factor of the saturation rule (MODEL.md: 10).
    workers : int
        Worker processes of the local cluster (ignored with ``client``).
    commit_interval : float
        Seconds between two commits at least (one also comes at the end and on a signal).
    mirror : bool, optional
        Identify mirror images (default True); must match a resumed store's.
    progress : callable, optional
        Called with a dict after each merged batch.
    handle_signals : bool
        Commit and return on SIGINT/SIGTERM (main thread only).

    Returns
    -------
    CampaignResult
    """
    _check_int("batch_size", batch_size, 1)
    _check_int("min_trials", min_trials, 0)
    _check_int("max_trials", max_trials, 1)
    _check_int("workers", workers, 1)
    if not (isinstance(saturation_factor, (int, float)) and 1.0 <= saturation_factor < math.inf):
        raise ValueError(f"saturation_factor must be a finite number >= 1, got {saturation_factor!r}")
    if not (isinstance(commit_interval, (int, float)) and commit_interval >= 0):
        raise ValueError(f"commit_interval must be a number >= 0, got {commit_interval!r}")
    path = _check_path(store)
    scene, seed, protocol, mirror, exists = _prepare(path, scene, seed, protocol, mirror)
    with ExitStack() as stack:
        if exists:
            stack.enter_context(store_lock(path))
        if client is None:
            client = stack.enter_context(_LocalClient(workers))
        if exists:
            writer = CatalogStore.open_for_resume(path)
            stored = writer.read()
            attrs = stored.attrs
            catalog = Catalog.from_arrays(
                scene, positions=stored.states["positions"], rattlers=stored.states["rattlers"],
                eigenvalues=stored.states["eigenvalues"], first_trial=stored.states["first_trial"],
                graph_key=stored.states["graph_key"], trial_state=stored.trials["state"],
                trial_distance=stored.trials["distance"],
                disagreements=attrs["identity_disagreements"]["trials"],
                violations=attrs["spread_violations"]["trials"], mirror=mirror)
            wall_before = float(attrs["wall_seconds"])
        else:
            # build the new store beside its place and rename it in: a kill while creating
            # leaves no half-made store at the path
            building = path.parent / f".{path.name}.creating-{os.getpid()}"
            shutil.rmtree(building, ignore_errors=True)
            building.mkdir(parents=True)
            stack.enter_context(store_lock(building))
            writer = CatalogStore.create(building, scene.n, {
                "scene": scene.to_dict(), "protocol": protocol.to_dict(), "seed": seed,
                "identity": identity_settings(mirror), "versions": versions(),
                "saturation_factor": saturation_factor,
                "identity_disagreements": {"count": 0, "trials": []},
                "spread_violations": {"count": 0, "trials": []}})
            if path.is_dir():
                path.rmdir()  # an empty directory given as the store (_prepare checked it)
            os.rename(building, path)
            writer = CatalogStore.reopen(path)
            catalog = Catalog(scene, mirror=mirror)
            wall_before = 0.0
        run = _Run(catalog, writer, wall_before)
        return _loop(run, client, scene, seed, protocol, mirror, batch_size, min_trials,
                     max_trials, saturation_factor, commit_interval, progress, handle_signals)


class _LocalClient:
    """A local cluster of worker processes, one thread each, BLAS limited to one thread."""

    def __init__(self, workers):
        self.workers = workers

    def __enter__(self):
        from distributed import Client, LocalCluster
        self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                    dashboard_address=None, silence_logs=logging.ERROR)
        self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc):
        self.client.close()
        self.cluster.close()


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
    merge_seconds = commit_seconds = 0.0
    interrupted = threading.Event()
    committing = threading.Event()

    def done() -> bool:
        return catalog.trials_done >= max_trials or (
            catalog.trials_done >= min_trials and catalog.saturated(factor))

    def commit():
        nonlocal commit_seconds
        t = time.perf_counter()
        committing.set()  # a signal now only marks the run as interrupted
        try:
            writer.commit(catalog, _attrs(catalog, factor), run.wall_before + t - start_time)
        finally:
            committing.clear()
        commit_seconds += time.perf_counter() - t
        if interrupted.is_set():
            raise CampaignInterrupted

    previous = {}
    if handle_signals and threading.current_thread() is threading.main_thread():
        def on_signal(signum, frame):
            first = not interrupted.is_set()
            interrupted.set()
            if first and not committing.is_set():
                raise CampaignInterrupted
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)

    scene_d, protocol_d = scene.to_dict(), protocol.to_dict()
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    max_in_flight = 4 * workers
    pending: dict = {}
    ready: dict = {}
    next_start = catalog.trials_done
    queue = as_completed()
    last_commit = time.perf_counter()
    def submit():
        nonlocal next_start
        while len(pending) + len(ready) < max_in_flight and next_start < max_trials:
            stop = min(next_start + batch_size, max_trials)
            future = client.submit(run_batch, scene_d, protocol_d, seed, next_start, stop, mirror,
                                   pure=False)
            pending[future.key] = future
            queue.add(future)
            next_start = stop

    def final_commit():
        for future in pending.values():
            future.cancel()
        try:
            commit()
        except CampaignInterrupted:
            pass

    failure = None
    unsaved = False
    try:
        if not done():
            submit()
            for future in queue:
                batch = future.result()
                pending.pop(future.key, None)
                ready[batch.start] = batch
                t = time.perf_counter()
                merged_from = catalog.trials_done
                while catalog.trials_done in ready and not done():
                    catalog.merge_batch(ready.pop(catalog.trials_done), stop=max_trials,
                                        should_stop=done)
                merge_seconds += time.perf_counter() - t
                if progress is not None:
                    progress(_snapshot(catalog, first_trial, start_time, run.wall_before))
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
    except BaseException as exc:  # a runtime failure keeps what was merged
        failure = exc
    try:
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
        len(catalog.disagreements), len(catalog.violations))


def _snapshot(catalog, first_trial, start_time, wall_before) -> dict:
    elapsed = time.perf_counter() - start_time
    done = catalog.trials_done
    return {"trials_done": done, "n_states": catalog.n_states,
            "last_new_trial": catalog.last_new_trial, "seconds": wall_before + elapsed,
            "trials_per_second": (done - first_trial) / elapsed if elapsed > 0 else math.nan,
            "p_new": catalog.singletons() / done if done else math.nan}

