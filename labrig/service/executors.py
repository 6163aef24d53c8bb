"""Where the lab worker's tasks run: a Dask cluster (the service) or this process (tests, no Dask).

``DaskExecutor``: a LocalCluster of ``n_workers`` processes by default, or the
cluster whose scheduler is at ``scheduler`` (``tcp://host:8786``). The Dask
workers must see the store at the same path and run the same labrig version.
"""
from __future__ import annotations

import logging
import os
import time
from concurrent.futures import Future

from labrig.errors import ConfigError

logger = logging.getLogger(__name__)


class DaskExecutor:
    def __init__(self, scheduler: str | None = None, n_workers: int | None = None, timeout: float = 30.0):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise ConfigError("the lab worker runs on Dask: pip install 'labrig[dask]'") from exc
        self.cluster = None
        try:
            if scheduler and scheduler != "local":
                self.client = Client(scheduler, timeout=f"{timeout:.0f}s")
            else:
                n = max(1, int(n_workers or os.cpu_count() or 1))
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=":0")
                self.client = Client(self.cluster)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from exc
        self._slots, self._slots_at = 1, -1e9
        logger.info("lab worker: Dask scheduler %s", self.client.scheduler.address)

    def submit(self, fn, *args, key: str):
        return self.client.submit(fn, *args, key=key, pure=False)

    def slots(self) -> int:
        """Worker threads of the cluster now (refreshed every 5 s; workers come and go)."""
        now = time.monotonic()
        if now - self._slots_at > 5.0:
            try:
                workers = self.client.scheduler_info().get("workers", {})
                self._slots = sum(int(w.get("nthreads", 1)) for w in workers.values())
            except (OSError, TimeoutError) as exc:
                logger.warning("cannot ask the Dask scheduler for its workers: %s", exc)
            self._slots_at = now
        return self._slots

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


class InlineExecutor:
    """Runs each task at once in this process (one at a time); for tests and machines without Dask."""

    def submit(self, fn, *args, key: str = ""):
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - the worker loop stores it as a failed attempt
            fut.set_exception(exc)
        return fut

    def slots(self) -> int:
        return 1

    def close(self) -> None:
        pass
