"""Where a job's Dask tasks run: the embedded local cluster, or a scheduler's."""

from __future__ import annotations

import logging
import os

from ._validate import InvalidParameter

__all__ = ["LocalClient", "connect"]


class LocalClient:
    """A local Dask cluster of ``workers`` processes, one thread each (a context manager that
    yields its client); BLAS is limited to one thread by the command line's environment.

    The workers' statistical profiler is off: it feeds a dashboard this cluster does not serve,
    and it samples the deep Python stacks of a first run's compile every 10 ms (two workers
    each compiling the engine of an N = 4 scene reach a first batch of two trials in 28 s
    without it and 34 s with it: single runs on a 2-core AMD EPYC).
    """

    def __init__(self, workers: int):
        self.workers = workers

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster
        with dask.config.set({"distributed.worker.profile.enabled": False}):  # for the workers
            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None,
                                        silence_logs=logging.ERROR)
        self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc):
        self.client.close()
        self.cluster.close()


def connect(address: str, timeout: float):
    """A client of the scheduler at ``address`` (``tcp://HOST:PORT`` or a scheduler file).

    Raises
    ------
    InvalidParameter
        If no scheduler answers within ``timeout`` seconds (parameter ``scheduler``).
    """
    from distributed import Client
    try:
        if os.path.isfile(address):
            return Client(scheduler_file=address, timeout=timeout)
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise InvalidParameter("scheduler", f"scheduler {address}: no answer within "
                                            f"{timeout:g} s ({exc})") from None
