"""One runner for the Dask jobs (a campaign, an exploration): checks, store, client, signals,
commit cadence and progress.

A job first checks every option and its store's path (:func:`check_settings`,
:func:`prepare_job`), before any cluster starts or anything is written. :func:`running` then
holds the store's lock on a resume, takes the caller's client, connects to a scheduler or
starts a local cluster, and yields a :class:`Job`: it opens or makes the store, turns
SIGINT/SIGTERM into a flag (:class:`Signals`), says when a commit is due and passes progress
on.
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

from ._cluster import LocalClient, connect
from ._provenance import identity_settings, versions
from ._reader import check_new_store_path, store_lock
from ._protocols import protocol_spec
from ._store import CatalogStore
from ._validate import InvalidParameter, check_int, check_number, prepare

__all__ = ["RunSettings", "Target", "Job", "Signals", "Interrupted", "check_settings",
           "prepare_job", "running", "DEFAULT_WORKERS", "DEFAULT_COMMIT_INTERVAL",
           "DEFAULT_CONNECT_TIMEOUT"]

DEFAULT_WORKERS = 2
DEFAULT_COMMIT_INTERVAL = 5.0
DEFAULT_CONNECT_TIMEOUT = 10.0


class Interrupted(Exception):
    """Raised out of a wait by SIGINT/SIGTERM (:class:`Signals` with ``raise_when_idle``)."""


@dataclass(frozen=True)
class RunSettings:
    """How a job runs, apart from what it computes (checked by :func:`check_settings`).

    Attributes
    ----------
    batch_size : int
        Work per Dask task: trials of a campaign, edge traces of a walk.
    workers : int
        Worker processes of the local cluster (used without ``client`` and ``scheduler``).
    commit_interval : float
        Seconds between two commits, at least.
    progress : callable or None
        Called with a dict of the job's progress.
    client : distributed.Client or None
        The caller's client, left open.
    scheduler : str or None
        ``tcp://HOST:PORT`` or a scheduler file to connect to; closed at the end.
    connect_timeout : float
        Seconds to wait for ``scheduler``.
    handle_signals : bool
        Commit and return on SIGINT/SIGTERM (main thread only).
    """

    batch_size: int
    workers: int = DEFAULT_WORKERS
    commit_interval: float = DEFAULT_COMMIT_INTERVAL
    progress: object = None
    client: object = None
    scheduler: str | None = None
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT
    handle_signals: bool = True


def check_settings(settings: RunSettings, batch_name: str = "batch_size") -> None:
    """InvalidParameter for the first bad setting (``batch_name``: the job's name for it)."""
    check_int(batch_name, settings.batch_size, 1)
    check_int("workers", settings.workers, 1)
    check_number("commit_interval", settings.commit_interval, 0.0)
    check_number("connect_timeout", settings.connect_timeout, 0.0, low_open=True)
    if settings.client is not None and settings.scheduler is not None:
        raise InvalidParameter("scheduler", "scheduler must be None with a client, got "
                                            f"{settings.scheduler!r}")


@dataclass(frozen=True)
class Target:
    """A job's store and its settings, checked (:func:`prepare_job`); ``attrs`` are the
    store's attributes on a resume, None for a new store."""

    path: Path
    scene: object
    seed: int
    protocol: object
    mirror: bool
    attrs: dict | None


def prepare_job(store, scene, seed, protocol, mirror, *, command: str) -> Target:
    """A job's settings resolved against its store; writes nothing.

    Parameters
    ----------
    store : str or path-like
        The store directory.
    scene, seed, protocol, mirror
        As for :func:`._validate.prepare` (which checks them).
    command : str
        What runs, for the messages.

    Returns
    -------
    Target

    Raises
    ------
    StoreError
        If the store cannot be read or resumed, or a new store cannot be made at its path.
    InvalidParameter
        For a bad or, on a resume, a differing setting.
    """
    scene, seed, protocol, mirror, attrs = prepare(store, scene, seed, protocol, mirror,
                                                   command=command)
    return Target(check_new_store_path(store), scene, seed, protocol, mirror, attrs)


class Signals:
    """SIGINT/SIGTERM as a flag the job tests between its steps (true once one came).

    A context manager: the handlers are installed on entry (main thread only, and only if
    ``enabled``) and restored on exit. With ``raise_when_idle`` the first signal also raises
    :class:`Interrupted`, unless it comes inside :meth:`shielded` (a merge or a commit, which
    is never cut), so that a job waiting on its workers stops at once.
    """

    def __init__(self, enabled: bool, raise_when_idle: bool):
        self.enabled = enabled
        self.raise_when_idle = raise_when_idle
        self._event = threading.Event()
        self._shielded = threading.Event()
        self._previous: dict = {}

    def __bool__(self) -> bool:
        return self._event.is_set()

    def _handle(self, signum, frame):
        first = not self._event.is_set()
        self._event.set()
        if self.raise_when_idle and first and not self._shielded.is_set():
            raise Interrupted

    def __enter__(self):
        if self.enabled and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    @contextmanager
    def shielded(self):
        """A step a signal does not cut (it is only marked)."""
        self._shielded.set()
        try:
            yield
        finally:
            self._shielded.clear()


class Job:
    """A running job (from :func:`running`): its client and worker count, its store, signals,
    commit clock and progress."""

    def __init__(self, settings: RunSettings, target: Target, client, stack: ExitStack,
                 raise_when_idle: bool):
        self.settings, self.target, self.client = settings, target, client
        self._stack = stack
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))
        #: whether the workers are the embedded local cluster's (they share this machine's
        #: compile cache)
        self.local = settings.client is None and settings.scheduler is None
        self.signals = Signals(settings.handle_signals, raise_when_idle)
        self.start = self.last_commit = time.perf_counter()

    def open_store(self, attrs: dict) -> CatalogStore:
        """The target's store opened to resume (cut to its commit), or a new one whose
        attributes add ``attrs`` to the scene, protocol, seed, identity option and versions."""
        t = self.target
        if t.attrs is not None:
            return CatalogStore.open_for_resume(t.path, t.attrs)
        return CatalogStore.create_in_place(t.path, t.scene.n, {
            "scene": t.scene.to_dict(), "protocol": t.protocol.to_dict(), "seed": t.seed,
            "identity": identity_settings(t.mirror), "versions": versions(), **attrs},
            protocol_spec(t.protocol).arrays(t.scene.n, t.protocol), self._stack)

    def seconds(self) -> float:
        """Seconds since the job started (its cluster up)."""
        return time.perf_counter() - self.start

    def commit_due(self) -> bool:
        """Whether ``commit_interval`` has passed since the last commit."""
        return time.perf_counter() - self.last_commit >= self.settings.commit_interval

    def commit(self, write) -> float:
        """Run ``write`` (a store commit) shielded from signals and restart the commit clock;
        returns its seconds."""
        t = time.perf_counter()
        with self.signals.shielded():
            write()
        self.last_commit = time.perf_counter()
        return self.last_commit - t

    def on_workers(self, tasks) -> list:
        """Run ``tasks`` (``(function, *args)`` tuples) at once, each on a worker of its own,
        and return their results (more tasks than workers: the first ``workers`` only). A task
        whose worker is lost runs on another."""
        from distributed import wait

        workers = sorted(self.client.scheduler_info()["workers"])
        futures = [self.client.submit(task[0], *task[1:], workers=[address], pure=False,
                                      allow_other_workers=True)
                   for task, address in zip(tasks, workers)]
        wait(futures)
        return [future.result() for future in futures]  # a task's error is raised here

    def report(self, snapshot: dict) -> None:
        """Pass a progress snapshot to the settings' callback, if any."""
        if self.settings.progress is not None:
            self.settings.progress(snapshot)


@contextmanager
def running(settings: RunSettings, target: Target, *, raise_when_idle: bool):
    """A :class:`Job` on the target's store (a context manager).

    Parameters
    ----------
    settings : RunSettings
        Checked already (:func:`check_settings`).
    target : Target
        From :func:`prepare_job`; its store is locked for the job on a resume.
    raise_when_idle : bool
        Whether a signal outside a merge or commit raises :class:`Interrupted` (see
        :class:`Signals`).

    Yields
    ------
    Job
        On the caller's client, or on a scheduler connected to or a local cluster started for
        the job (closed or stopped on exit).
    """
    with ExitStack() as stack:
        if target.attrs is not None:
            stack.enter_context(store_lock(target.path))
        client = settings.client
        if client is None and settings.scheduler is not None:
            client = connect(settings.scheduler, settings.connect_timeout)
            stack.callback(client.close)
        elif client is None:
            client = stack.enter_context(LocalClient(settings.workers))
        yield Job(settings, target, client, stack, raise_when_idle)
