"""Batch sweep jobs: validated up front, run in bounded chunks off the event loop, cancellable,
kept for a limited time."""

from __future__ import annotations

import itertools
import threading
import time
import uuid
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from flexarm_core import METRICS, Scenario, ScenarioError, batch_metrics

CHUNK = 512  # runs per compiled batch call: progress granularity and cancel latency


class JobLimitError(Exception):
    """Too many jobs: the client should retry later (429)."""


@dataclass
class Job:
    id: str
    mode: str
    sweep: dict[str, list[Any]]
    params: list[dict[str, Any]]
    scenarios: list[Scenario]
    status: str = "running"
    done: int = 0
    detail: str | None = None
    results: list[dict[str, Any]] = field(default_factory=list)
    finished_at: float | None = None
    cancel: threading.Event = field(default_factory=threading.Event)

    total: int = 0

    def __post_init__(self) -> None:
        self.total = len(self.scenarios)

    def status_dict(self, with_results: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "status": self.status, "done": self.done,
                               "total": self.total, "mode": self.mode, "sweep": self.sweep,
                               "detail": self.detail}
        if with_results and self.status == "done":
            out["results"] = self.results
        return out

    def csv(self) -> str:
        keys = list(self.sweep)
        cols = [*keys, *METRICS, "stable", "spectral_radius", "diverged"]
        lines = [",".join(cols)]
        for row in self.results:
            vals = [row["params"][k] for k in keys] + [row["metrics"].get(m) for m in cols[len(keys):]]
            lines.append(",".join("" if v is None else str(v) for v in vals))
        return "\n".join(lines) + "\n"


def expand(base: Scenario, sweep: dict[str, list[Any]], mode: str,
           max_runs: int) -> tuple[list[dict[str, Any]], list[Scenario]]:
    """The parameter rows and validated scenarios of a sweep.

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
        total = 1
        for v in lists:
            total *= len(v)
    if total > max_runs:
        raise ScenarioError("sweep", f"{total} runs; at most {max_runs} per job")
    combos: Sequence[tuple[Any, ...]] = (list(zip(*lists, strict=True)) if mode == "zip"
                                         else list(itertools.product(*lists)))
    params: list[dict[str, Any]] = []
    scenarios: list[Scenario] = []
    for combo in combos:
        p = dict(zip(keys, combo, strict=True))
        try:
            scenarios.append(base.replace(**p))
        except ScenarioError as e:
            raise ScenarioError(f"sweep.{e.field}", e.message) from None
        params.append(p)
    return params, scenarios


class JobManager:
    """Holds jobs; runs at most `max_running` at once on its own threads."""

    def __init__(self, max_running: int, max_stored: int, ttl: float) -> None:
        self.max_running = max_running
        self.max_stored = max_stored
        self.ttl = ttl
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=max_running, thread_name_prefix="flexarm-batch")

    def _prune(self, make_room: bool = False) -> None:
        now = time.monotonic()
        for jid, job in list(self._jobs.items()):
            if job.finished_at is not None and now - job.finished_at > self.ttl:
                del self._jobs[jid]
        if not make_room:  # a poll never evicts a result before its time
            return
        # a new job and no room: forget the oldest finished jobs first
        finished = sorted((j for j in self._jobs.values() if j.finished_at is not None),
                          key=lambda j: j.finished_at or 0.0)
        while len(self._jobs) >= self.max_stored and finished:
            del self._jobs[finished.pop(0).id]

    def submit(self, mode: str, sweep: dict[str, list[Any]], params: list[dict[str, Any]],
               scenarios: list[Scenario]) -> Job:
        with self._lock:
            self._prune(make_room=True)
            running = sum(1 for j in self._jobs.values() if j.status == "running")
            if running >= self.max_running or len(self._jobs) >= self.max_stored:
                raise JobLimitError(f"{running} jobs running, {len(self._jobs)} kept; try again later")
            job = Job(id=uuid.uuid4().hex, mode=mode, sweep=sweep, params=params,
                      scenarios=scenarios)
            self._jobs[job.id] = job
        self._pool.submit(self._run, job)
        return job

    def get(self, jid: str) -> Job | None:
        with self._lock:
            self._prune()
            return self._jobs.get(jid)

    def cancel(self, jid: str) -> Job | None:
        job = self.get(jid)
        if job is not None and job.status == "running":
            job.cancel.set()
        return job

    def running(self) -> int:
        with self._lock:
            return sum(1 for j in self._jobs.values() if j.status == "running")

    def _run(self, job: Job) -> None:
        try:
            for start in range(0, job.total, CHUNK):
                if job.cancel.is_set():
                    job.status = "cancelled"
                    return
                part = job.scenarios[start : start + CHUNK]
                mets = batch_metrics(part)
                job.results.extend({"params": job.params[start + i], "metrics": m}
                                   for i, m in enumerate(mets))
                job.done = start + len(part)
            job.status = "done"
        except Exception as e:  # a job never takes the server down: it reports
            job.status = "error"
            job.detail = f"{type(e).__name__}: {e}"
        finally:
            job.finished_at = time.monotonic()
            job.scenarios = []  # free the inputs; params and results stay

    def shutdown(self) -> None:
        with self._lock:
            jobs = list(self._jobs.values())
        for j in jobs:
            j.cancel.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
