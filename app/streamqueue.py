"""Stream runs to the worker pool, fairly, for latest-wins clients (issue 13).

Handing every run straight to the pool's FIFO collapses under a class: each new run of a
socket withdrew the one it superseded and queued at the back, behind every other socket's run,
so once the pool fell a little behind, a run waited longer than the 100 ms until its successor
and was withdrawn before it ran (measured: 100 clients at 10 runs/s each, 1.8 % completed).

Here each socket (``key``) has at most one run waiting: a newer run replaces it, and at most
``depth`` runs are in the pool at a time (as many as its workers take: one computing and one
queued in each, so no worker idles between runs; nothing waits in the pool unreplaceably
for longer than one run). The run served
is always a socket's latest, and the line serves:

1. a refunded turn first: the successor of a run that was superseded while it computed (see
   `StreamQueue.submit`);
2. then any run that has waited ``stale_after`` (0.15 s) or more, oldest first: a client that
   stopped sending (the end of a drag) never waits behind fresher runs for longer than that;
3. otherwise the freshest run. A run that has waited most of its client's interval is likely
   superseded while it computes, and its result thrown away; a fresh one has the whole
   interval left. Served oldest-first (round robin), an overloaded line threw away 17 % of what
   it computed and settled at 69-81 % of runs completed for 100 clients; freshest-first it
   completes 95-98 % (benchmarks/load_class.py, 2-core machine).

Everything here runs on the event loop: no lock, no thread, no task per run (the pool calls
back with each answer; app/procpool.py).
"""

from __future__ import annotations

import asyncio
import functools
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["Pool", "StreamQueue", "Ticket"]


class Pool(Protocol):
    def submit(self, fn: Any, args: tuple[Any, ...], done: Callable[[bool, Any], None]) -> Any:
        """Start ``fn(*args)``; ``done(True, value)`` or ``done(False, exception)`` follows on
        the event loop, never from inside ``submit``."""


@dataclass(eq=False)
class Ticket:
    """One run in the line. ``result`` is its answer (cancelled if superseded before it ran or
    if the caller gave up); ``settled`` completes once it no longer holds or waits for a worker
    (done, refused or dropped), whatever happened to ``result``; ``served``: it got a worker."""

    fn: Any
    args: tuple[Any, ...]
    result: asyncio.Future[Any]
    settled: asyncio.Future[None]
    served: bool = False
    front: bool = False  # placed at the head of the line (see StreamQueue.submit)
    delivered: bool = False  # its caller sent the whole run (set by the caller)
    born: float = 0.0  # when it was submitted (the line's clock) [s]


class StreamQueue:
    """The line of sockets in front of a process pool; see the module docstring.

    Parameters
    ----------
    pool : Pool
        Runs the calls (app/workers.SimPool).
    depth : int
        Runs in the pool at most.
    stale_after : float
        Wait [s] after which a run is served before fresher ones, oldest first.
    clock : callable, optional
        Monotonic time [s]; the running loop's by default (tests pass their own).
    """

    def __init__(self, pool: Pool, depth: int, stale_after: float = 0.15,
                 clock: Callable[[], float] | None = None) -> None:
        if depth < 1:
            raise ValueError("depth: must be >= 1")
        if not stale_after > 0:
            raise ValueError("stale_after: must be > 0 s")
        self.pool = pool
        self.depth = int(depth)
        self.stale_after = float(stale_after)
        self._clock = clock
        # oldest submission first; a refunded turn at the head
        self._line: OrderedDict[Hashable, Ticket] = OrderedDict()
        self.in_pool = 0
        self.replaced = 0  # runs superseded while waiting (counted for /healthz and tests)
        self.served = 0
        self.refunded = 0  # runs put at the head of the line for a wasted turn (see submit)

    @property
    def waiting(self) -> int:
        return len(self._line)

    def submit(self, key: Hashable, fn: Any, *args: Any, after: Ticket | None = None) -> Ticket:
        """Queue ``fn(*args)`` for ``key``, replacing (and cancelling) the run ``key`` still has
        waiting.

        ``after``: the run this one supersedes. If that run was served (it got a worker) but
        never delivered, its turn was spent on a result nobody will see: this run takes the
        head of the line (served round robin, that refund alone took a class of 100 from
        69-81 % to 79-95 % completed). Never twice in a row, so a client sending faster than
        its runs finish gains at most one extra turn in two."""
        loop = asyncio.get_running_loop()
        front = (after is not None and after.served and not after.delivered
                 and not after.front)
        t = Ticket(fn, args, loop.create_future(), loop.create_future(), front=front,
                   born=self._now())
        old = self._line.pop(key, None)
        if old is not None:
            self.replaced += 1
            _drop(old)
        self._line[key] = t  # the newest submission last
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

    def _now(self) -> float:
        return self._clock() if self._clock is not None else asyncio.get_running_loop().time()

    def _next(self) -> Ticket:
        """The run to serve: a refund or a stale run at the head, else the freshest."""
        head = next(iter(self._line.values()))
        first = head.front or self._now() - head.born >= self.stale_after
        return self._line.popitem(last=not first)[1]

    def _pump(self) -> None:
        while self.in_pool < self.depth and self._line:
            t = self._next()
            if t.result.done():  # its caller gave up while it waited
                _settle(t)
                continue
            # straight to the pool, its answer straight back (no task in between): under a
            # class every extra turn of the event loop is a millisecond of a run's latency
            try:
                self.pool.submit(t.fn, t.args, functools.partial(self._finished, t))
            except Exception as e:  # the pool is shut down
                if not t.result.done():
                    t.result.set_exception(e)
                _settle(t)
                continue
            t.served = True
            self.in_pool += 1
            self.served += 1

    def _finished(self, t: Ticket, ok: bool, value: Any) -> None:
        self.in_pool -= 1
        if not t.result.done():
            if ok:
                t.result.set_result(value)
            else:
                t.result.set_exception(value)
        _settle(t)
        self._pump()


def _drop(t: Ticket) -> None:
    t.result.cancel()
    _settle(t)


def _settle(t: Ticket) -> None:
    if not t.settled.done():
        t.settled.set_result(None)
