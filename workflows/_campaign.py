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

import numpy as np

from mspackings.enumerate import Deposition, Scene, Vibrated, acceptance_rate
from mspackings.graphs import SAME_MICROSTATE, key_algorithm
from mspackings.stability import SPECTRUM_TOLERANCE

from ._batch import join_parts, run_batch, run_chain_part
from ._catalog import Catalog
from ._store import RULES_REVISION, CatalogStore, StoreError, _check_path, _read_attrs, store_lock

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
    #: states this catalog's trials found that its exploration did not (0 without exploration)
    sampled_only: tuple = ()

    @property
    def trials_per_second(self) -> float:
        return self.trials_this_run / self.run_seconds if self.run_seconds > 0 else math.nan

    def to_dict(self) -> dict:
        return {**asdict(self), "sampled_only": list(self.sampled_only),
                "trials_per_second": self.trials_per_second}


def _check_int(name, value, low):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return value


#: The campaign protocols by their stored name.
PROTOCOLS = {Deposition.name: Deposition, Vibrated.name: Vibrated}


def protocol_from_dict(data: dict):
    """The protocol object a store's ``protocol`` attribute describes."""
    name = data.get("name")
    if name not in PROTOCOLS:
        raise StoreError(f"protocol {name!r} cannot run a campaign; campaign protocols are "
                         f"{', '.join(sorted(PROTOCOLS))}")
    return PROTOCOLS[name].from_dict(data)


@dataclass
class _Run:
    catalog: Catalog
    store: CatalogStore
    wall_before: float
    chain_starts: object = None  # (K, n, 2) at a vibrated resume: the stored commit's row


def _prepare(path: Path, scene, seed, protocol, mirror):
    """Validate against an existing store or the new settings; nothing is written here."""
    if path.is_dir() and not any(path.iterdir()):
        pass  # an empty directory: a new store
    elif path.exists():
        attrs = _read_attrs(path)
        revision = attrs.get("rules_revision", 1)
        if revision != RULES_REVISION:
            raise StoreError(f"store {str(path)!r} was made under rules revision {revision}, this "
                             f"version runs revision {RULES_REVISION}; resuming would mix two "
                             f"rules in one trial log: start a new store")
        stored_scene = Scene.from_dict(attrs["scene"])
        if scene is not None and scene.to_dict() != stored_scene.to_dict():
            diff = sorted(k for k, v in scene.to_dict().items() if attrs["scene"].get(k) != v)
            raise StoreError(f"scene differs from the store's in {', '.join(diff)}; a resumed "
                             f"campaign keeps its scene")
        if seed is not None and seed != attrs["seed"]:
            raise StoreError(f"seed {seed} differs from the store's seed {attrs['seed']}")
        stored_protocol = protocol_from_dict(attrs["protocol"])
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
    protocol = protocol or Deposition()
    if not isinstance(protocol, tuple(PROTOCOLS.values())):
        raise ValueError(f"protocol must be a Deposition or a Vibrated protocol, got "
                         f"{type(protocol).__name__}")
    if isinstance(protocol, Vibrated):
        protocol.stages(scene)  # refuses a scene the protocol cannot run
    return scene, seed, protocol, True if mirror is None else bool(mirror), False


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
    protocol : Deposition or Vibrated, optional
        Default ``Deposition()``; must match a resumed store's. With :class:`Vibrated`, trial
        ``t = j K + c`` is cycle ``j`` of chain ``c``; Dask tasks then run blocks of cycles of
        groups of chains, each depending on the previous block of its group.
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
                violations=attrs["spread_violations"]["trials"], mirror=mirror,
                explored=stored.states["explored"], gamma_star=stored.states["gamma_star"],
                explored_disagreements=attrs.get("explore", {}).get("disagreements", []))
            wall_before = float(attrs["wall_seconds"])
            chain_starts = (stored.commits["chain_positions"][-1]
                            if "chain_positions" in stored.commits and attrs["n_commits"] else None)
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
                "spread_violations": {"count": 0, "trials": []}},
                chains=protocol.chains if isinstance(protocol, Vibrated) else 0)
            if path.is_dir():
                path.rmdir()  # an empty directory given as the store (_prepare checked it)
            os.rename(building, path)
            writer = CatalogStore.reopen(path)
            catalog = Catalog(scene, mirror=mirror)
            wall_before = 0.0
            chain_starts = None
        run = _Run(catalog, writer, wall_before, chain_starts)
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

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    args = (client, scene, protocol, seed, mirror, batch_size, max_trials, workers)
    plan = (_ChainPlan(*args, catalog.trials_done, run.chain_starts)
            if isinstance(protocol, Vibrated) else _BatchPlan(*args, catalog.trials_done))

    def done() -> bool:
        return catalog.trials_done >= max_trials or (
            catalog.trials_done >= min_trials and catalog.saturated(factor))

    def commit():
        nonlocal commit_seconds
        t = time.perf_counter()
        committing.set()  # a signal now only marks the run as interrupted
        try:
            writer.commit(catalog, _attrs(catalog, factor), run.wall_before + t - start_time,
                          plan.chain_starts(catalog.trials_done))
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
    unsaved = False
    try:
        if not done():
            submit()
            for future in queue:
                plan.receive(future)
                t = time.perf_counter()
                merged_from = catalog.trials_done
                while (batch := plan.ready.get(catalog.trials_done)) is not None and not done():
                    del plan.ready[catalog.trials_done]
                    merged = catalog.merge_batch(batch, stop=max_trials, should_stop=done)
                    plan.merged(batch, merged)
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
        len(catalog.disagreements), len(catalog.violations),
        tuple(catalog.sampled_only()) if any(catalog.explored) else ())


class _BatchPlan:
    """Deposition: independent batches of consecutive trials, at most 4 per worker in flight."""

    def __init__(self, client, scene, protocol, seed, mirror, batch_size, max_trials, workers,
                 next_start):
        self.client = client
        self.task = (scene.to_dict(), protocol.to_dict(), seed)
        self.mirror, self.batch_size, self.max_trials = mirror, batch_size, max_trials
        self.max_in_flight = 4 * workers
        self.next_start = next_start
        self.pending: dict = {}
        self.ready: dict = {}  # start trial -> BatchResult, waiting for the merge

    def submit(self) -> list:
        new = []
        while len(self.pending) + len(self.ready) < self.max_in_flight \
                and self.next_start < self.max_trials:
            stop = min(self.next_start + self.batch_size, self.max_trials)
            future = self.client.submit(run_batch, *self.task, self.next_start, stop, self.mirror,
                                        pure=False)
            self.pending[future.key] = future
            new.append(future)
            self.next_start = stop
        return new

    def receive(self, future):
        batch = future.result()
        self.pending.pop(future.key, None)
        self.ready[batch.start] = batch

    def merged(self, batch, count):
        pass

    def chain_starts(self, trials_done):
        return None

    def cancel(self):
        for future in self.pending.values():
            future.cancel()


class _ChainPlan(_BatchPlan):
    """Vibrated chains: a block of cycles is one task per group of chains, each task depending
    on its group's task of the previous block; a block is merged once all its groups are in."""

    def __init__(self, client, scene, protocol, seed, mirror, batch_size, max_trials, workers,
                 next_start, chain_starts):
        super().__init__(client, scene, protocol, seed, mirror, batch_size, max_trials, workers,
                         next_start)
        k = protocol.chains
        self.k, self.n = k, scene.n
        groups = min(k, workers)
        bounds = [round(g * k / groups) for g in range(groups + 1)]
        self.groups = [tuple(range(bounds[g], bounds[g + 1])) for g in range(groups)]
        self.cycles = max(1, math.ceil(batch_size / max(len(g) for g in self.groups)))
        self.first = next_start  # trials below it are merged already (a resume)
        self.next_cycle = next_start // k
        self.blocks: dict = {}  # first cycle -> {group: ChainPart}
        self.group_of: dict = {}  # future key -> group
        self.max_blocks = 4
        self.outputs: dict = {}  # trial -> positions of merged trials of the last two cycles
        if self.next_cycle == 0:
            self.previous = [None] * groups
        else:
            starts = np.asarray(chain_starts, dtype=np.float64)
            self.previous = [starts[list(g)] for g in self.groups]
            for c in range(k):
                self.outputs[(self.next_cycle - 1) * k + c] = starts[c]

    def submit(self) -> list:
        new = []
        while len(self.blocks) < self.max_blocks and self.next_cycle * self.k < self.max_trials:
            j0 = self.next_cycle
            j1 = min(j0 + self.cycles, math.ceil(self.max_trials / self.k))
            self.blocks[j0] = {}
            for g, chains in enumerate(self.groups):
                future = self.client.submit(run_chain_part, *self.task, chains, j0, j1,
                                            self.previous[g], self.mirror, pure=False)
                self.group_of[future.key] = g
                self.pending[future.key] = future
                self.previous[g] = future
                new.append(future)
            self.next_cycle = j1
        return new

    def receive(self, future):
        part = future.result()
        self.pending.pop(future.key, None)
        parts = self.blocks[part.j0]
        parts[self.group_of.pop(future.key)] = part
        if len(parts) == len(self.groups):
            del self.blocks[part.j0]
            start = max(self.first, part.j0 * self.k)
            self.ready[start] = join_parts(list(parts.values()), start)

    def merged(self, batch, count):
        for row in range(count):
            self.outputs[batch.start + row] = batch.positions[row]
        done = batch.start + count
        low = (done // self.k - 1) * self.k
        for t in [t for t in self.outputs if t < low]:
            del self.outputs[t]

    def chain_starts(self, trials_done):
        """(K, n, 2): the packing each chain's cycle ``trials_done // K`` starts from (NaN at 0)."""
        j = trials_done // self.k
        out = np.full((self.k, self.n, 2), np.nan)
        if j > 0:
            for c in range(self.k):
                out[c] = self.outputs[(j - 1) * self.k + c]
        return out

    def cancel(self):
        super().cancel()
        self.blocks.clear()


def _snapshot(catalog, first_trial, start_time, wall_before) -> dict:
    elapsed = time.perf_counter() - start_time
    done = catalog.trials_done
    return {"trials_done": done, "n_states": catalog.n_states,
            "last_new_trial": catalog.last_new_trial, "seconds": wall_before + elapsed,
            "trials_per_second": (done - first_trial) / elapsed if elapsed > 0 else math.nan,
            "p_new": catalog.singletons() / done if done else math.nan}

