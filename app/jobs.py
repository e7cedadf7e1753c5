"""Batch sweep jobs: validated up front, run in small chunks off the event loop, scheduled round
robin across clients, cancellable mid-chunk, kept per client for their time to live.

Scheduling: a few worker threads take one chunk at a time from the next client in turn (round
robin over clients, then over that client's jobs), so one client's ten-thousand-run sweep and
another's ten-run sweep progress side by side, never one behind the other. A chunk is sized to
take ~0.25 s (measured as the job goes), so progress and cancel are fine-grained whatever a run
costs; a cancel also reaches into the running chunk through the core's cancel token.

Storage: results are kept as a compact array (one float row per run; parameters are rebuilt from
the sweep), a finished job for FLEXARM_JOB_TTL seconds. A client's own new jobs may push out its
own oldest finished ones (FLEXARM_MAX_STORED_JOBS_PER_CLIENT); nobody else's are ever evicted
early: when the whole store is full, a new job gets 429.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexarm_core import METRICS, Scenario, ScenarioError

from .cancel import CancelToken, run_metrics

CHUNK = 512  # most runs per compiled batch call
TARGET_CHUNK_SECONDS = 0.25  # what one chunk should cost: progress and cancel granularity
FIRST_CHUNK = 4
COLUMNS = (*METRICS, "stable", "spectral_radius", "diverged")  # CSV columns after the parameters

__all__ = ["CHUNK", "Job", "JobLimitError", "JobManager", "expand"]


class JobLimitError(Exception):
    """Too many jobs (of this client, or in the store): retry later (429)."""


@dataclass(eq=False)
class Job:
    id: str
    mode: str
    sweep: dict[str, list[Any]]
    scenarios: list[Scenario]
    client: str = ""
    status: str = "running"
    done: int = 0
    detail: str | None = None
    finished_at: float | None = None
    cancel: CancelToken = field(default_factory=CancelToken)
    total: int = 0
    # compact results: one float row per run (NaN for null); bool columns and text cells aside
    _cols: list[str] = field(default_factory=list)
    _bool: set[str] = field(default_factory=set)
    _met: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    _text: dict[tuple[int, str], str] = field(default_factory=dict)
    # scheduling state (JobManager's lock held)
    next: int = 0
    busy: bool = False
    chunk: int = FIRST_CHUNK

    def __post_init__(self) -> None:
        self.total = len(self.scenarios)
        self._shape = [len(v) for v in self.sweep.values()]

    # ------------------------------------------------------------------ results

    def add(self, start: int, mets: Sequence[dict[str, Any]]) -> None:
        """Store the metrics of runs ``start .. start + len(mets)``."""
        if not mets:
            return
        if not self._cols:
            self._cols = list(mets[0])
            self._met = np.full((self.total, len(self._cols)), np.nan)
        for i, m in enumerate(mets):
            row = self._met[start + i]
            for j, k in enumerate(self._cols):
                v = m.get(k)
                if isinstance(v, bool):
                    self._bool.add(k)
                    row[j] = float(v)
                elif isinstance(v, str):
                    self._text[(start + i, k)] = v
                elif v is not None:
                    row[j] = v
        self.done = max(self.done, start + len(mets))

    def params(self, i: int) -> dict[str, Any]:
        keys = list(self.sweep)
        if self.mode == "zip":
            return {k: self.sweep[k][i] for k in keys}
        idx = np.unravel_index(i, self._shape)
        return {k: self.sweep[k][int(j)] for k, j in zip(keys, idx, strict=True)}

    def metrics(self, i: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        row = self._met[i]
        for j, k in enumerate(self._cols):
            text = self._text.get((i, k))
            v = row[j]
            if text is not None:
                out[k] = text
            elif math.isnan(v):
                out[k] = None
            else:
                out[k] = bool(v) if k in self._bool else float(v)
        return out

    def row(self, i: int) -> dict[str, Any]:
        return {"params": self.params(i), "metrics": self.metrics(i)}

    @property
    def results(self) -> list[dict[str, Any]]:
        return [self.row(i) for i in range(self.done)]

    @property
    def stored_runs(self) -> int:
        return self.total

    def status_dict(self, with_results: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "status": self.status, "done": self.done,
                               "total": self.total, "mode": self.mode, "sweep": self.sweep,
                               "detail": self.detail}
        if with_results and self.status == "done":
            out["results"] = self.results
        return out

    def csv_header(self) -> str:
        return ",".join([*self.sweep, *COLUMNS]) + "\n"

    def csv_rows(self, start: int, stop: int) -> str:
        keys = list(self.sweep)
        lines = []
        for i in range(start, min(stop, self.done)):
            p, m = self.params(i), self.metrics(i)
            vals = [p[k] for k in keys] + [m.get(c) for c in COLUMNS]
            lines.append(",".join("" if v is None else str(v) for v in vals))
        return "".join(line + "\n" for line in lines)

    def csv(self) -> str:
        return self.csv_header() + self.csv_rows(0, self.done)

    def csv_pieces(self, rows: int = 2000) -> Iterator[Callable[[], str]]:
        """The CSV as pieces to encode one at a time (off the event loop)."""
        yield self.csv_header
        for start in range(0, self.done, rows):
            yield lambda start=start: self.csv_rows(start, start + rows)  # type: ignore[misc]


def expand(base: Scenario, sweep: dict[str, list[Any]], mode: str, max_runs: int,
           check: Callable[[dict[str, Any]], None] | None = None) -> list[Scenario]:
    """The validated scenarios of a sweep, in row order (grid: the last key varies fastest).

    ``check(params)`` may refuse a combination before it is built (the server's size limits).
    Raises ScenarioError naming ``sweep.<path>`` (or ``sweep``) for a bad path, value or size.
    """
    if not sweep:
        raise ScenarioError("sweep", "needs at least one field path with values")
    keys = list(sweep)
    lists = [sweep[k] for k in keys]
    for k, v in zip(keys, lists, strict=True):
        if not v:
            raise ScenarioError(f"sweep.{k}", "needs at least one value")
    if mode == "zip":
        if len({len(v) for v in lists}) != 1:
            raise ScenarioError("sweep", "zip mode needs lists of equal length, got "
                                + ", ".join(f"{k}: {len(v)}" for k, v in zip(keys, lists, strict=True)))
        total = len(lists[0])
    else:
        total = math.prod(len(v) for v in lists)
    if total > max_runs:
        raise ScenarioError("sweep", f"{total} runs; at most {max_runs} per job on this server")
    combos: Iterator[tuple[Any, ...]] = (iter(zip(*lists, strict=True)) if mode == "zip"
                                         else itertools.product(*lists))
    scenarios: list[Scenario] = []
    for combo in combos:
        p = dict(zip(keys, combo, strict=True))
        try:
            if check is not None:
                check(p)
            scenarios.append(base.replace(**p))
        except ScenarioError as e:
            raise ScenarioError(_sweep_field(e.field, e.message, sweep, p), e.message) from None
    return scenarios


def _sweep_field(f: str, message: str, sweep: dict[str, list[Any]], p: dict[str, Any]) -> str:
    """The path of a bad sweep entry as the user wrote it: ``sweep.<key>`` for a key that is
    no field, ``sweep.<key>.<index in its list>`` for a bad value."""
    if f.startswith("sweep"):
        return f
    key = next((k for k in sweep if k == f or k.startswith(f + ".")), None)
    if key is None:
        return f"sweep.{f}"
    if key != f or message.startswith("unknown field"):
        return f"sweep.{key}"
    values = sweep[key]
    i = next((j for j, v in enumerate(values) if v is p[key]), None)
    if i is None:
        i = next((j for j, v in enumerate(values) if v == p[key]), 0)
    return f"sweep.{key}.{i}"


class JobManager:
    """Holds jobs and runs their chunks on ``workers`` threads, round robin across clients."""

    def __init__(self, workers: int = 2, *, max_active: int = 64, per_client: int = 2,
                 max_stored: int = 1024, per_client_stored: int = 16,
                 max_stored_runs: int = 1_000_000, ttl: float = 900.0,
                 run: Callable[[list[Scenario], CancelToken], list[dict[str, Any]]] = run_metrics,
                 max_chunk: int = CHUNK, min_chunk: int = 1) -> None:
        self.max_active = max_active
        self.per_client = per_client
        self.max_stored = max_stored
        self.per_client_stored = per_client_stored
        self.max_stored_runs = max_stored_runs
        self.ttl = ttl
        self._run_chunk = run
        # on a cluster (app/cluster.py splits a chunk into tasks) chunks are larger, and never
        # sized below a task by the round trip's latency
        self.max_chunk = max_chunk
        self.min_chunk = min_chunk
        self._jobs: OrderedDict[str, Job] = OrderedDict()  # submission order
        self._turns: OrderedDict[str, None] = OrderedDict()  # clients in round-robin order
        self._cond = threading.Condition()
        self._stopping = False
        self._threads = [threading.Thread(target=self._worker, name=f"flexarm-batch-{i}",
                                          daemon=True) for i in range(workers)]
        for t in self._threads:
            t.start()

    # ------------------------------------------------------------------ bookkeeping (lock held)

    def _expire(self) -> None:
        now = time.monotonic()
        for jid, job in list(self._jobs.items()):
            if job.finished_at is not None and now - job.finished_at > self.ttl:
                del self._jobs[jid]

    def _of(self, client: str) -> list[Job]:
        return [j for j in self._jobs.values() if j.client == client]

    def _finish(self, job: Job, status: str, detail: str | None = None) -> None:
        if job.finished_at is not None:
            return
        job.status = status
        job.detail = detail
        job.finished_at = time.monotonic()
        job.scenarios = []  # free the inputs; the sweep and the results stay
        self._cond.notify_all()

    # ------------------------------------------------------------------ API (any thread)

    def submit(self, mode: str, sweep: dict[str, list[Any]], scenarios: list[Scenario],
               client: str = "") -> Job:
        with self._cond:
            if self._stopping:
                raise JobLimitError("the server is shutting down")
            self._expire()
            mine = self._of(client)
            active = [j for j in mine if j.finished_at is None]
            if len(active) >= self.per_client:
                raise JobLimitError(f"{len(active)} jobs of this client queued or running (the "
                                    f"server's FLEXARM_MAX_JOBS_PER_CLIENT); wait for one or "
                                    "cancel it")
            if sum(1 for j in self._jobs.values() if j.finished_at is None) >= self.max_active:
                raise JobLimitError(f"{self.max_active} jobs queued or running; try again later")
            # this client's own oldest finished results make room for its new job
            finished = sorted((j for j in mine if j.finished_at is not None),
                              key=lambda j: j.finished_at or 0.0)
            while finished and len(mine) >= self.per_client_stored:
                old = finished.pop(0)
                del self._jobs[old.id]
                mine.remove(old)
            if len(mine) >= self.per_client_stored:
                raise JobLimitError(f"{len(mine)} jobs of this client kept; wait for one")
            runs = sum(j.stored_runs for j in self._jobs.values()) + len(scenarios)
            if len(self._jobs) >= self.max_stored or runs > self.max_stored_runs:
                raise JobLimitError("the result store is full (results are kept for "
                                    f"{self.ttl:g} s); try again later")
            job = Job(id=uuid.uuid4().hex, mode=mode, sweep=sweep, scenarios=scenarios,
                      client=client)
            job.chunk = max(job.chunk, self.min_chunk)
            self._jobs[job.id] = job
            self._turns.setdefault(client, None)
            self._cond.notify_all()
            return job

    def get(self, jid: str) -> Job | None:
        with self._cond:
            self._expire()
            return self._jobs.get(jid)

    def cancel(self, jid: str) -> Job | None:
        """Stop a job: at once if it waits for its next chunk, else within its running chunk
        (the core checks the token every few hundred samples)."""
        with self._cond:
            job = self._jobs.get(jid)
            if job is None or job.finished_at is not None:
                return job
            job.cancel.set()
            if not job.busy:
                self._finish(job, "cancelled")
            return job

    def wait(self, job: Job, timeout: float) -> bool:
        """Block until the job is finished (True) or ``timeout`` passes."""
        with self._cond:
            return self._cond.wait_for(lambda: job.finished_at is not None, timeout)

    def running(self) -> int:
        with self._cond:
            return sum(1 for j in self._jobs.values() if j.finished_at is None)

    def shutdown(self, timeout: float = 2.0) -> None:
        """Cancel everything and let the workers go; never waits longer than ``timeout``."""
        with self._cond:
            self._stopping = True
            for j in self._jobs.values():
                if j.finished_at is None:
                    j.cancel.set()
                    if not j.busy:
                        self._finish(j, "cancelled")
            self._cond.notify_all()
        deadline = time.monotonic() + timeout
        for t in self._threads:
            t.join(max(0.0, deadline - time.monotonic()))

    # ------------------------------------------------------------------ workers

    def _next(self) -> tuple[Job, int, int] | None:
        """The next chunk (lock held): the first client in turn with a job that is not busy;
        that client moves to the back of the line, its job to the back of its own jobs."""
        for client in list(self._turns):
            jobs = [j for j in self._jobs.values()
                    if j.client == client and j.finished_at is None]
            if not jobs:
                del self._turns[client]
                continue
            for job in jobs:
                if job.busy:
                    continue
                start, stop = job.next, min(job.next + job.chunk, job.total)
                job.next, job.busy = stop, True
                self._turns.move_to_end(client)
                self._jobs.move_to_end(job.id)
                return job, start, stop
        return None

    def _worker(self) -> None:
        while True:
            with self._cond:
                while True:
                    if self._stopping:
                        return
                    work = self._next()
                    if work is not None:
                        break
                    self._cond.wait()
            job, start, stop = work
            t0 = time.perf_counter()
            status: str | None = None
            detail = None
            mets: list[dict[str, Any]] = []
            try:
                mets = self._run_chunk(job.scenarios[start:stop], job.cancel)
            except Exception as e:  # a job never takes the server down: it reports
                status, detail = "error", f"{type(e).__name__}: {e}"
            took = time.perf_counter() - t0
            with self._cond:
                job.busy = False
                if job.cancel.is_set():
                    status = "cancelled"
                elif status is None:
                    job.add(start, mets)
                    # size the next chunk to cost about TARGET_CHUNK_SECONDS
                    per_run = took / max(1, stop - start)
                    fit = TARGET_CHUNK_SECONDS / max(per_run, 1e-6)
                    job.chunk = int(min(self.max_chunk, max(self.min_chunk, fit)))
                    if job.done >= job.total:
                        status = "done"
                if status is not None:
                    self._finish(job, status, detail)
                self._cond.notify_all()

