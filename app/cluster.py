"""Batch jobs on an existing Dask distributed cluster (``FLEXARM_DASK_SCHEDULER=tcp://host:port``,
``flexarm batch --scheduler``).

A job's runs are split into chunks of ``dask_chunk`` runs; each chunk is one Dask task
(its scenarios, ~300 bytes each pickled) returning their metrics. Results are put back in the
job's order, so they equal the in-process ones exactly: the same scenarios through the same
compiled loop. Progress counts finished chunks; cancel withdraws every unfinished task from the
scheduler. A worker that dies takes its running chunks with it and the scheduler runs them again
on another worker (Dask's ``distributed.scheduler.allowed-failures``, 3 by default); a chunk
that raises is retried ``retries`` times before the job reports the error.

The workers need the same flexarm installed (``pip install flexarm``, same version as the
server): the task function is ``app.cluster.chunk_metrics``, sent by reference.
"""

from __future__ import annotations

import threading
import uuid
from collections.abc import Callable, Sequence
from typing import Any

from flexarm_core import Scenario, batch_metrics

__all__ = ["ClusterError", "DaskBatch", "chunk_metrics"]


class ClusterError(RuntimeError):
    """The cluster could not be reached or a chunk failed for good."""


def chunk_metrics(scenarios: list[Scenario]) -> list[dict[str, Any]]:
    """Metrics of a chunk of runs (runs on a Dask worker)."""
    return batch_metrics(scenarios)


class DaskBatch:
    """A connection to a Dask scheduler that runs batch jobs' chunks on its workers.

    Parameters
    ----------
    address : str
        The scheduler, ``tcp://host:port``.
    chunk : int
        Runs per task: larger chunks cost less scheduling, smaller ones give finer progress,
        quicker cancel and less work redone when a worker dies.
    retries : int
        Times a chunk that raised is run again before the job fails.
    connect_timeout : float
        Seconds to wait for the scheduler [s].
    """

    def __init__(self, address: str, chunk: int = 2048, retries: int = 2,
                 connect_timeout: float = 20.0) -> None:
        self.address = address
        self.chunk = chunk
        self.retries = retries
        self.connect_timeout = connect_timeout
        self._client: Any = None
        self._lock = threading.Lock()

    def client(self) -> Any:
        """The Dask client, connected on first use (the scheduler may start after the server)."""
        from distributed import Client

        with self._lock:
            if self._client is None:
                try:
                    self._client = Client(self.address, timeout=self.connect_timeout,
                                          set_as_default=False)
                except (OSError, TimeoutError) as e:
                    raise ClusterError(f"dask scheduler {self.address} unreachable: {e}") from None
            return self._client

    def run(self, scenarios: Sequence[Scenario], *, cancel: Any = None,
            progress: Callable[[int], None] | None = None,
            poll: float = 0.05) -> list[dict[str, Any]] | None:
        """The metrics of every run, in order; None if ``cancel`` (anything with ``is_set()``)
        was set first. ``progress(n)`` is called with the run count of each finished chunk."""
        client = self.client()
        tag = uuid.uuid4().hex[:12]
        bounds = [(i, min(i + self.chunk, len(scenarios))) for i in range(0, len(scenarios), self.chunk)]
        futs = [client.submit(chunk_metrics, list(scenarios[a:b]), key=f"flexarm-{tag}-{k}",
                              retries=self.retries, pure=False)
                for k, (a, b) in enumerate(bounds)]
        results: list[list[dict[str, Any]] | None] = [None] * len(futs)
        pending = set(range(len(futs)))
        wait = threading.Event()
        try:
            while pending:
                if cancel is not None and cancel.is_set():
                    return None
                finished = [k for k in pending if futs[k].done()]
                for k in finished:
                    f = futs[k]
                    if f.status == "error":
                        raise ClusterError(f"chunk {k} failed on the cluster: {f.exception()!r}")
                    results[k] = f.result()
                    pending.discard(k)
                    if progress is not None:
                        progress(bounds[k][1] - bounds[k][0])
                if not finished:
                    wait.wait(poll)
        finally:
            client.cancel(futs)  # withdraws what is left, releases what is done
        out: list[dict[str, Any]] = []
        for part in results:
            assert part is not None
            out.extend(part)
        return out

    def chunk_runner(self) -> Callable[[list[Scenario], Any], list[dict[str, Any]]]:
        """A JobManager ``run``: one manager chunk, split into cluster tasks; [] if cancelled
        (the manager then sees its token set and marks the job cancelled)."""
        def run(scenarios: list[Scenario], cancel: Any) -> list[dict[str, Any]]:
            return self.run(scenarios, cancel=cancel) or []
        return run

    def close(self) -> None:
        with self._lock:
            if self._client is not None:
                self._client.close()
                self._client = None
