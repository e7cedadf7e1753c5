"""The fair latest-wins line of stream runs (app/streamqueue.py) and the worker processes
behind it (app/procpool.py): order of service, replacement in place, the pool's depth, a
worker's death seen while it is idle. Real processes, no timing thresholds."""

from __future__ import annotations

import asyncio
import os
import pathlib
import signal
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import pytest

from app.procpool import ProcPool
from app.streamqueue import StreamQueue


def _no_init() -> None:
    pass


def _pid_and(x: Any) -> tuple[int, Any]:
    return os.getpid(), x


class Gate:
    """A pool whose calls finish only when the test says so (the order of service is then
    exactly observable); it records what was started. Answers come on a later turn of the
    loop, as the real pool's do."""

    def __init__(self) -> None:
        self.started: list[Any] = []
        self.calls: dict[Any, tuple[Any, tuple[Any, ...], Any]] = {}
        self.finished: set[Any] = set()

    def submit(self, fn: Any, args: tuple[Any, ...], done: Any) -> None:
        self.started.append(args[0])
        self.calls[args[0]] = (fn, args, done)
        if args[0] in self.finished:
            self._answer(args[0])

    def finish(self, key: Any) -> None:
        self.finished.add(key)
        if key in self.calls:
            self._answer(key)

    def _answer(self, key: Any) -> None:
        fn, args, done = self.calls.pop(key)
        asyncio.get_running_loop().call_soon(done, True, fn(*args))


def _ident(x: Any) -> Any:
    return x


class Clock:
    """The line's clock, moved by the test (no wall-clock time in the order of service)."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_newer_run_replaces_the_waiting_one_and_the_freshest_is_served_first() -> None:
    async def go() -> tuple[list[Any], list[bool], int, int]:
        pool = Gate()
        clock = Clock()
        q = StreamQueue(pool, depth=1, stale_after=0.15, clock=clock)
        busy = q.submit("A", _ident, "a0")  # runs at once: depth 1
        a1 = q.submit("A", _ident, "a1")
        clock.t = 0.01
        b1 = q.submit("B", _ident, "b1")
        clock.t = 0.02
        c1 = q.submit("C", _ident, "c1")
        clock.t = 0.03
        a2 = q.submit("A", _ident, "a2")  # replaces a1: A's is now the freshest run
        clock.t = 0.05  # nothing has waited 0.15 s: freshest first
        await asyncio.sleep(0)
        for key in ("a0", "a2", "c1", "b1"):
            pool.finish(key)
            await asyncio.sleep(0)
            await asyncio.sleep(0)
        got = [await t.result for t in (busy, a2, b1, c1)]
        assert got == ["a0", "a2", "b1", "c1"]
        return pool.started, [a1.result.cancelled(), a1.settled.done()], q.replaced, q.served

    started, a1_state, replaced, served = asyncio.run(go())
    assert started == ["a0", "a2", "c1", "b1"]  # a1 never ran
    assert a1_state == [True, True]
    assert replaced == 1 and served == 4


def test_a_run_that_waited_stale_after_is_served_before_fresher_ones_oldest_first() -> None:
    async def go() -> list[Any]:
        pool = Gate()
        clock = Clock()
        q = StreamQueue(pool, depth=1, stale_after=0.15, clock=clock)
        q.submit("A", _ident, "a0")  # runs at once
        q.submit("B", _ident, "b0")  # t = 0: B stopped sending after this (the end of a drag)
        clock.t = 0.05
        q.submit("C", _ident, "c0")
        clock.t = 0.10
        q.submit("D", _ident, "d0")
        clock.t = 0.16  # b0 has waited 0.16 s, c0 0.11 s: b0 first, then the freshest (d0)
        for key in ("a0", "b0", "d0", "c0"):
            pool.finish(key)
            for _ in range(3):
                await asyncio.sleep(0)
        return pool.started

    assert asyncio.run(go()) == ["a0", "b0", "d0", "c0"]


def test_the_line_refuses_a_stale_after_of_zero() -> None:
    with pytest.raises(ValueError, match="stale_after"):
        StreamQueue(Gate(), depth=1, stale_after=0.0)


def test_the_line_keeps_at_most_depth_runs_in_the_pool() -> None:
    async def go() -> list[int]:
        pool = Gate()
        q = StreamQueue(pool, depth=3)
        tickets = [q.submit(k, _ident, k) for k in range(8)]
        await asyncio.sleep(0)
        seen = [len(pool.started)]
        for i in range(8):  # finish the runs in the order they were served
            k = pool.started[i]
            pool.finish(k)
            await tickets[k].result
            seen.append(q.in_pool)
        assert sorted(pool.started) == list(range(8))
        return seen

    seen = asyncio.run(go())
    assert seen[0] == 3
    assert max(seen[1:]) <= 3 and seen[-1] == 0


def test_a_caller_that_gives_up_leaves_no_run_behind() -> None:
    async def go() -> tuple[list[Any], int]:
        pool = Gate()
        q = StreamQueue(pool, depth=1)
        q.submit("A", _ident, "a0")
        waiting = q.submit("B", _ident, "b0")
        task = asyncio.ensure_future(waiting.result)
        await asyncio.sleep(0)
        task.cancel()  # a socket that closed while its run waited
        q.withdraw("B")
        pool.finish("a0")
        for _ in range(3):
            await asyncio.sleep(0)
        return pool.started, q.waiting

    started, waiting = asyncio.run(go())
    assert started == ["a0"] and waiting == 0


def test_a_run_superseded_while_it_computed_refunds_its_turn_but_never_twice_in_a_row() -> None:
    async def go() -> tuple[list[Any], list[bool], int]:
        pool = Gate()
        clock = Clock()
        q = StreamQueue(pool, depth=1, stale_after=0.15, clock=clock)
        a0 = q.submit("A", _ident, "a0")  # served at once
        b0 = q.submit("B", _ident, "b0")
        clock.t = 0.01
        q.submit("C", _ident, "c0")
        await asyncio.sleep(0)
        pool.finish("a0")
        await a0.settled  # c0, the freshest, takes the worker
        # a0 was superseded while it computed (never delivered): its turn was wasted, so A's
        # next run goes to the head of the line, before B, which has been waiting
        clock.t = 0.02
        a1 = q.submit("A", _ident, "a1", after=a0)
        pool.finish("c0")
        await asyncio.sleep(0)
        await asyncio.sleep(0)  # a1 takes the worker
        clock.t = 0.03
        q.submit("D", _ident, "d0")
        pool.finish("a1")
        await a1.settled  # d0, the freshest, takes the worker
        # a1 was wasted too, but it was itself a refund: a2 is an ordinary run (the freshest)
        clock.t = 0.04
        a2 = q.submit("A", _ident, "a2", after=a1)
        for k in ("d0", "a2", "b0"):
            pool.finish(k)
        await a2.settled
        await b0.settled
        a2.delivered = True  # a run its client got refunds nothing
        a3 = q.submit("A", _ident, "a3", after=a2)
        pool.finish("a3")
        await a3.settled
        return pool.started, [a1.front, a2.front, a3.front], q.refunded

    started, fronts, refunded = asyncio.run(go())
    assert started == ["a0", "c0", "a1", "d0", "a2", "b0", "a3"]
    assert fronts == [True, False, False] and refunded == 1


@pytest.mark.timeout(300)
def test_worker_processes_answer_and_a_dead_idle_worker_is_replaced() -> None:
    pool = ProcPool(2, _no_init, ())
    pids = pool.start(timeout=240)
    try:
        assert len(pids) == 2 and os.getpid() not in pids

        async def go() -> tuple[list[tuple[int, Any]], list[int], Any]:
            outs = await asyncio.gather(*(pool.run(_pid_and, i) for i in range(6)))
            victim = pids[0]
            os.kill(victim, signal.SIGKILL)  # idle: its socket reads EOF, it is replaced
            for _ in range(2400):
                if victim not in pool.pids() and len(pool.pids()) == 2:
                    break
                await asyncio.sleep(0.1)
            after = [await pool.run(_pid_and, "x") for _ in range(4)]
            with pytest.raises(ZeroDivisionError):  # a call's own error comes back as itself
                await pool.run(divmod, 1, 0)
            return list(outs), pool.pids(), after

        outs, now, after = asyncio.run(go())
        assert [x for _, x in outs] == list(range(6))  # answers in the callers' order
        assert {p for p, _ in outs} <= set(pids)
        assert pids[0] not in now and len(now) == 2 and pool.restarts == 1
        assert all(p in now for p, _ in after)
    finally:
        procs = [w.proc for w in pool._all]
        pool.shutdown()
    assert procs and all(not p.is_alive() for p in procs)  # stopped by closing their sockets


def _wait_for(path: str, x: Any) -> tuple[int, Any]:
    """A call that holds its worker until the test creates ``path`` (no clock involved)."""
    import time

    while not pathlib.Path(path).exists():
        time.sleep(0.005)
    return os.getpid(), x


def _touch(path: str) -> str:
    pathlib.Path(path).write_text("ran")
    return path


def _blob(n: int) -> bytes:
    return bytes(range(256)) * (n // 256) + bytes(n % 256)


async def _until(cond: Any) -> None:
    for _ in range(60_000):  # bounded: the test's own timeout fires long before
        if cond():
            return
        await asyncio.sleep(0.001)
    raise AssertionError("condition never held")


@pytest.mark.timeout(300)
def test_a_busy_worker_holds_one_more_call_and_a_call_cancelled_before_it_was_sent_never_runs(
        tmp_path: Any) -> None:
    pool = ProcPool(1, _no_init, (), pipeline=2)
    pool.start(timeout=240)
    gate, side = str(tmp_path / "go"), str(tmp_path / "side-effect")
    try:
        async def go() -> tuple[list[int], list[Any], bool]:
            a = asyncio.ensure_future(pool.run(_wait_for, gate, "a"))
            b = asyncio.ensure_future(pool.run(_pid_and, "b"))
            c = asyncio.ensure_future(pool.run(_touch, side))
            await asyncio.sleep(0)  # the three calls are submitted
            w = pool._ready[0]
            # a computes, b is queued in the worker's socket, c waits in the parent
            shape = [len(w.pending), len(pool._waiting)]
            c.cancel()
            with pytest.raises(asyncio.CancelledError):
                await c
            pathlib.Path(gate).touch()
            outs = [await a, await b, await pool.run(_pid_and, "d")]
            return shape, [x for _, x in outs], pathlib.Path(side).exists()

        shape, outs, ran = asyncio.run(go())
        assert shape == [2, 1]
        assert outs == ["a", "b", "d"]  # in order; d took the place c never used
        assert not ran  # c was cancelled before it reached the worker: it never ran
    finally:
        pool.shutdown()


@pytest.mark.timeout(300)
def test_answers_in_shared_memory_and_those_larger_than_a_slot_inline_come_back_whole() -> None:
    pool = ProcPool(1, _no_init, (), pipeline=2, slot_bytes=64 << 10)
    pool.start(timeout=240)
    sizes = [10, 70_000, 65_000, 3 << 20, 1, 64 << 10]  # around and far past the 64 KiB slot
    try:
        async def go() -> list[bytes]:
            return list(await asyncio.gather(*(pool.run(_blob, n) for n in sizes)))

        outs = asyncio.run(go())
        assert [len(o) for o in outs] == sizes
        assert all(o == _blob(n) for o, n in zip(outs, sizes, strict=True))
        if hasattr(os, "memfd_create"):  # Linux: the slots are in use
            assert pool.slot_bytes == 64 << 10
    finally:
        pool.shutdown()


@pytest.mark.timeout(300)
def test_a_worker_killed_under_two_calls_fails_both_and_is_replaced(tmp_path: Any) -> None:
    pool = ProcPool(1, _no_init, (), pipeline=2)
    pids = pool.start(timeout=240)
    try:
        async def go() -> tuple[list[str], Any]:
            a = asyncio.ensure_future(pool.run(_wait_for, str(tmp_path / "never"), "a"))
            b = asyncio.ensure_future(pool.run(_pid_and, "b"))
            await _until(lambda: bool(pool._ready) and len(pool._ready[0].pending) == 2)
            os.kill(pids[0], signal.SIGKILL)
            errs = []
            for t in (a, b):
                with pytest.raises(BrokenProcessPool) as e:
                    await t
                errs.append(str(e.value))
            await _until(lambda: len(pool.pids()) == 1 and pool.pids() != pids and bool(pool._ready))
            return errs, await pool.run(_pid_and, "after")

        errs, (pid, x) = asyncio.run(go())
        assert len(errs) == 2 and all("died" in e for e in errs)
        assert x == "after" and pid != pids[0] and pool.restarts == 1
    finally:
        pool.shutdown()


@pytest.mark.timeout(300)
def test_without_shared_memory_answers_travel_inline(monkeypatch: pytest.MonkeyPatch) -> None:
    """A sandbox that refuses memfd_create (seccomp, ENOSYS) costs speed, not the pool."""
    import app.procpool as pp

    def refused(*_: Any) -> int:
        raise OSError(38, "Function not implemented")

    monkeypatch.setattr(pp.os, "memfd_create", refused, raising=False)
    pool = ProcPool(1, _no_init, (), pipeline=2)
    assert pool.slot_bytes == 0
    pool.start(timeout=240)
    try:
        async def go() -> list[bytes]:
            return list(await asyncio.gather(*(pool.run(_blob, n) for n in (5, 300_000))))

        assert asyncio.run(go()) == [_blob(5), _blob(300_000)]
    finally:
        pool.shutdown()


def test_a_pool_shut_down_before_it_started_starts_no_worker(monkeypatch: pytest.MonkeyPatch) -> None:
    pool = ProcPool(2, _no_init, ())
    spawned: list[float] = []
    real = pool._spawn
    monkeypatch.setattr(pool, "_spawn", lambda timeout: spawned.append(timeout) or real(timeout))
    pool.shutdown()  # SIGTERM while the server was still warming up
    assert pool.start(timeout=60) == [] and spawned == []
