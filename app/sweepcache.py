"""Identical batch requests share one job: a class opening the Analysis view at once.

Thirty tabs of one lab open the robustness sweep of the same scenario within a second (the
page runs it on first view). Without sharing that is thirty jobs: beyond the per-client and
global job limits, 429s (a class behind one NAT address is one "client"). With it, the first
request starts the job and every identical one gets the same id while the job runs or its
results are kept: one computation, thirty readers, no 429.

"Identical" is the canonical JSON of the validated base scenario (every default filled in, so
``{}`` and the explicit paper values match), the sweep and the mode. A reader's DELETE cancels
the job only when no other reader holds it: one student's Cancel must not stop the sweep
thirty others are waiting for.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import threading
from collections import OrderedDict
from collections.abc import AsyncIterator
from typing import Any

import orjson

from flexarm_core import Scenario

__all__ = ["SharedSweeps", "sweep_key"]


def sweep_key(base: Scenario, sweep: dict[str, list[Any]], mode: str) -> str:
    """The identity of a sweep request (sha256 of its canonical JSON)."""
    doc = {"base": base.to_dict(), "sweep": sweep, "mode": mode}
    try:
        text = orjson.dumps(doc, option=orjson.OPT_SORT_KEYS)
    except orjson.JSONEncodeError:
        # values orjson cannot encode (an integer past 64 bits): the stdlib can, and the
        # sweep's own validation then names the field
        text = json.dumps(doc, sort_keys=True, default=repr).encode()
    return hashlib.sha256(text).hexdigest()


class SharedSweeps:
    """Sweep key -> job id, and how many requests hold each job (bounded: ``max_keys``)."""

    def __init__(self, max_keys: int = 1024) -> None:
        self.max_keys = max_keys
        self._ids: OrderedDict[str, str] = OrderedDict()
        self._holders: dict[str, int] = {}
        self._lock = threading.Lock()
        self._flights: dict[str, tuple[asyncio.Lock, list[int]]] = {}  # event loop only

    @contextlib.asynccontextmanager
    async def single(self, key: str) -> AsyncIterator[None]:
        """One request per key at a time through lookup-or-submit: thirty identical requests
        arriving together start one job, not thirty (their validation is awaited off the loop,
        which would otherwise let every one of them miss the cache)."""
        lock, users = self._flights.setdefault(key, (asyncio.Lock(), [0]))
        users[0] += 1
        try:
            async with lock:
                yield
        finally:
            users[0] -= 1
            if users[0] == 0:
                del self._flights[key]

    def lookup(self, key: str) -> str | None:
        """The job id last started for ``key``, or None."""
        with self._lock:
            return self._ids.get(key)

    def hold(self, key: str, job_id: str) -> int:
        """One more request holds ``job_id`` (started for ``key``); the holder count."""
        with self._lock:
            if self._ids.get(key) != job_id:
                self._ids[key] = job_id
                self._holders[job_id] = 0
            self._ids.move_to_end(key)
            self._holders[job_id] = self._holders.get(job_id, 0) + 1
            while len(self._ids) > self.max_keys:
                _, old = self._ids.popitem(last=False)
                self._holders.pop(old, None)
            return self._holders[job_id]

    def release(self, job_id: str) -> int:
        """A holder lets go (its DELETE); how many still hold the job. 0: cancel it."""
        with self._lock:
            n = self._holders.get(job_id)
            if n is None:  # not shared (or forgotten): the caller alone decides
                return 0
            n = max(0, n - 1)
            self._holders[job_id] = n
            if n == 0:
                for k, v in list(self._ids.items()):
                    if v == job_id:
                        del self._ids[k]
                del self._holders[job_id]
            return n

    def forget(self, key: str) -> None:
        with self._lock:
            jid = self._ids.pop(key, None)
            if jid is not None:
                self._holders.pop(jid, None)
