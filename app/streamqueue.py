"""Stream runs to the worker pool, fairly, for latest-wins clients (issue 13).

Handing every run straight to the pool's FIFO collapses under a class: each new run of a
socket withdrew the one it superseded and queued at the back, behind every other socket's run,
so once the pool fell a little behind, a run waited longer than the 100 ms until its successor
and was withdrawn before it ran (measured: 100 clients at 10 runs/s each, 1.8 % completed).

Here each socket (``key``) has at most one run waiting: a newer run replaces it *in its place
in the line*, and sockets are served round robin with at most ``depth`` runs in the pool at a
time (one per worker plus one, so no worker idles between runs; the pool's own queue stays
short, so nothing waits there unreplaceably). A socket is served at most once per turn of the
line whatever it sends, and the run served is always its latest; the one exception is a turn
refunded for a run that was superseded while it computed (see `StreamQueue.submit`).

Everything here runs on the event loop: no lock, no thread (app/procpool.py).
"""

from __future__ import annotations

import asyncio
import functools
from collections import OrderedDict
from collections.abc import Hashable
from dataclasses import dataclass, field
from typing import Any, Protocol

__all__ = ["Pool", "StreamQueue", "Ticket"]


class Pool(Protocol):
    async def run(self, fn: Any, *args: Any) -> Any: ...


@dataclass(eq=False)
class Ticket:
    """One run in the line. ``result`` is its answer (cancelled if superseded before it ran or
    if the caller gave up); ``settled`` completes once it no longer holds or waits for a worker
    (done, refused or dropped), whatever happened to ``result``."""

    fn: Any
    args: tuple[Any, ...]
    result: asyncio.Future[Any]
    settled: asyncio.Future[None]
    running: asyncio.Future[Any] | None = field(default=None)
    front: bool = False  # placed at the head of the line (see StreamQueue.submit)
    delivered: bool = False  # its caller sent the whole run (set by the caller)


class StreamQueue:
    """Round-robin line of sockets in front of a process pool; see the module docstring."""

    def __init__(self, pool: Pool, depth: int) -> None:
        if depth < 1:
            raise ValueError("depth: must be >= 1")
        self.pool = pool
        self.depth = int(depth)
        self._line: OrderedDict[Hashable, Ticket] = OrderedDict()  # oldest turn first
        self.in_pool = 0
        self.replaced = 0  # runs superseded while waiting (counted for /healthz and tests)
        self.served = 0
        self.refunded = 0  # runs put at the head of the line for a wasted turn (see submit)

    @property
    def waiting(self) -> int:
        return len(self._line)

    def submit(self, key: Hashable, fn: Any, *args: Any, after: Ticket | None = None) -> Ticket:
        """Queue ``fn(*args)`` for ``key``, replacing (and cancelling) the run ``key`` still has
        waiting, in the same place in the line.

        ``after``: the run this one supersedes. If that run was served (it got a worker) but
        never delivered, its turn was spent on a result nobody will see: this run takes the
        head of the line instead of the back. Without that refund an overloaded line feeds
        itself: a run that waited most of a client's interval is likely superseded while it
        computes, its successor waits a whole turn again, and so on (measured: 100 clients,
        17 % of the computed runs thrown away, 69-81 % completed). Never twice in a row, so a
        client sending faster than its runs finish gains at most one extra turn in two."""
        loop = asyncio.get_running_loop()
        front = (after is not None and after.running is not None and not after.delivered
                 and not after.front)
        t = Ticket(fn, args, loop.create_future(), loop.create_future(), front=front)
        old = self._line.get(key)
        if old is not None:
            self.replaced += 1
            _drop(old)
        self._line[key] = t  # an existing key keeps its position in an OrderedDict
        if front:
            self._line.move_to_end(key, last=False)
            self.refunded += 1
        self._pump()
        return t

    def withdraw(self, key: Hashable) -> None:
        """Drop ``key``'s waiting run (a socket that closed or cancelled)."""
        old = self._line.pop(key, None)
        if old is not None:
            _drop(old)

    def _pump(self) -> None:
        while self.in_pool < self.depth and self._line:
            _, t = self._line.popitem(last=False)
            if t.result.done():  # its caller gave up while it waited
                _settle(t)
                continue
            task = asyncio.ensure_future(self.pool.run(t.fn, *t.args))
            t.running = task
            self.in_pool += 1
            self.served += 1
            task.add_done_callback(functools.partial(self._finished, t))

    def _finished(self, t: Ticket, f: asyncio.Future[Any]) -> None:
        self.in_pool -= 1
        if f.cancelled():
            t.result.cancel()
        elif (e := f.exception()) is not None:
            if not t.result.done():
                t.result.set_exception(e)
        elif not t.result.done():
            t.result.set_result(f.result())
        _settle(t)
        self._pump()


def _drop(t: Ticket) -> None:
    t.result.cancel()
    _settle(t)


def _settle(t: Ticket) -> None:
    if not t.settled.done():
        t.settled.set_result(None)
