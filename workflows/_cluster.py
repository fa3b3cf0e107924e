"""The embedded default cluster: local worker processes, one thread each."""

from __future__ import annotations

import logging

__all__ = ["LocalClient"]


class LocalClient:
    """A local Dask cluster of ``workers`` processes, one thread each (a context manager that
    yields its client); BLAS is limited to one thread by the command line's environment."""

    def __init__(self, workers: int):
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
