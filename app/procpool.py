"""Worker processes the event loop talks to directly, one socket each (issue 13).

concurrent.futures.ProcessPoolExecutor hands every call and result through two threads of
the server process (its manager thread and the call queue's feeder): under a class, each
run's result waited for those threads to get Python's GIL from the busy event loop, and the
two cost 0.47 ms of the server's CPU per run (of 1.7 ms; 30 clients at 10 runs/s each,
measured per thread). Here the event loop writes a call to an idle worker's socket and reads
its answer itself (``loop.sock_sendall`` / ``sock_recv_into``): no thread, no lock handoff.

Wire format, both ways: an 8-byte little-endian length, then a pickle (protocol 5):
``(fn, args)`` to the worker, ``(True, value)`` or ``(False, exception)`` back. A worker first
sends ``(True, pid)`` once it has warmed up. A worker that dies (killed, out of memory) is
seen at once (its socket reads EOF, whether it was idle or busy): its call fails with
BrokenProcessPool, and a fresh worker is started in its place.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import multiprocessing
import os
import pickle
import signal
import socket
import struct
import threading
import time
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

__all__ = ["ProcPool"]

_LEN = struct.Struct("<Q")
_SOCK_BUF = 4 << 20  # a run's answer (~150-250 KB) in one or two reads
_MAX_MESSAGE = 1 << 31


@dataclass(eq=False)
class _Worker:
    proc: Any  # multiprocessing.Process (spawn context)
    sock: socket.socket  # the parent's end, non-blocking once ready
    pid: int = 0
    watched: bool = False  # an idle worker's socket is watched for EOF (death)
    dead: bool = False
    calls: int = field(default=0)


def _serve(sock: socket.socket, init: Callable[..., None], initargs: tuple[Any, ...]) -> None:
    """A worker's main: warm up, say ready, then answer calls until the parent goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server decides when its workers stop
    init(*initargs)
    _send(sock, pickle.dumps((True, os.getpid()), protocol=5))
    while True:
        data = _recv(sock)
        if data is None:  # the server closed its end, or died
            os._exit(0)
        try:
            fn, args = pickle.loads(data)
            out: tuple[bool, Any] = (True, fn(*args))
        except BaseException as e:  # every failure goes back to the caller
            out = (False, e)
        try:
            blob = pickle.dumps(out, protocol=5)
        except Exception as e:  # an answer that cannot travel is the call's error
            blob = pickle.dumps((False, RuntimeError(f"unpicklable answer: {e!r}")), protocol=5)
        _send(sock, blob)


def _send(sock: socket.socket, blob: bytes) -> None:
    sock.sendall(_LEN.pack(len(blob)))
    sock.sendall(blob)


def _recv(sock: socket.socket) -> bytes | None:
    head = _recv_exact(sock, _LEN.size)
    if head is None:
        return None
    (n,) = _LEN.unpack(head)
    return _recv_exact(sock, n)


def _recv_exact(sock: socket.socket, n: int) -> bytes | None:
    buf = bytearray(n)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = sock.recv_into(view[got:])
        if k == 0:
            return None
        got += k
    return bytes(buf)


async def _arecv_exact(loop: asyncio.AbstractEventLoop, sock: socket.socket, n: int) -> bytearray:
    buf = bytearray(n)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = await loop.sock_recv_into(sock, view[got:])
        if k == 0:
            raise BrokenProcessPool("a simulation worker died")
        got += k
    return buf


class ProcPool:
    """``processes`` worker processes (spawned), each running ``init(*initargs)`` first.

    ``start()`` (blocking, any thread) spawns them and waits until every one is warm;
    ``await run(fn, *args)`` runs a call in an idle worker (callers wait in order of arrival);
    ``shutdown()`` stops them. Calls run to their end even when the awaiting task is cancelled
    (a worker is never left mid-answer)."""

    def __init__(self, processes: int, init: Callable[..., None], initargs: tuple[Any, ...]) -> None:
        self.processes = int(processes)
        self._init = init
        self._initargs = initargs
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()  # guards the fields below (start/replace run in threads)
        self._idle: collections.deque[_Worker] = collections.deque()
        self._all: list[_Worker] = []
        self._waiters: collections.deque[asyncio.Future[_Worker]] = collections.deque()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closed = False
        self._started = False
        self.restarts = 0

    # ---------------------------------------------------------------- processes

    def _spawn(self, timeout: float) -> _Worker:
        parent, child = socket.socketpair()
        for s in (parent, child):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SOCK_BUF)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCK_BUF)
        proc = self._ctx.Process(target=_serve, args=(child, self._init, self._initargs),
                                 daemon=True, name="flexarm-sim")
        proc.start()
        child.close()
        parent.settimeout(timeout)
        try:
            data = _recv(parent)
        except (TimeoutError, OSError):
            data = None
        if data is None:
            parent.close()
            proc.kill()
            proc.join(5)
            raise RuntimeError(f"a simulation worker did not start within {timeout:g} s")
        _, pid = pickle.loads(data)
        parent.setblocking(False)
        return _Worker(proc, parent, int(pid))

    def start(self, timeout: float = 300.0) -> list[int]:
        """Spawn every worker and wait until each is warm; their pids. Idempotent."""
        with self._lock:
            if self._started:
                return self.pids()
            self._started = True
        deadline = time.monotonic() + timeout
        # spawned one after the other: each warms (numba cache) on its own core meanwhile
        for _ in range(self.processes):
            w = self._spawn(max(1.0, deadline - time.monotonic()))
            with self._lock:
                self._all.append(w)
            self._release(w)
        return self.pids()

    def pids(self) -> list[int]:
        with self._lock:
            return sorted(w.pid for w in self._all if not w.dead)

    def _replace(self, w: _Worker) -> None:
        """``w`` died: forget it and start another one (in a thread: warming takes seconds)."""
        with self._lock:
            if w.dead:
                return
            w.dead = True
            if w in self._all:
                self._all.remove(w)
            with contextlib.suppress(ValueError):
                self._idle.remove(w)
            closed = self._closed
            if not closed:
                self.restarts += 1
        self._unwatch(w)
        with contextlib.suppress(OSError):
            w.sock.close()
        w.proc.join(0)
        if closed:
            return

        def respawn() -> None:
            try:
                nw = self._spawn(300.0)
            except Exception:  # the next death or call tries again
                return
            with self._lock:
                if self._closed:
                    nw.sock.close()
                    return
                self._all.append(nw)
            self._release(nw)

        threading.Thread(target=respawn, name="flexarm-sim-respawn", daemon=True).start()

    # ---------------------------------------------------------------- idle workers

    def _release(self, w: _Worker) -> None:
        """``w`` is free: to the first waiter, else idle (watched for death). Any thread."""
        loop = self._loop
        if loop is not None and not _in_loop(loop):
            with contextlib.suppress(RuntimeError):  # a closed loop: nothing waits any more
                loop.call_soon_threadsafe(self._release, w)
            return
        with self._lock:
            if w.dead or self._closed:
                return
            while self._waiters:
                fut = self._waiters.popleft()
                if not fut.done():
                    fut.set_result(w)
                    return
            self._idle.append(w)
        self._watch(w)

    def _watch(self, w: _Worker) -> None:
        loop = self._loop
        if loop is not None and not w.watched and not w.dead:
            loop.add_reader(w.sock.fileno(), self._idle_readable, w)
            w.watched = True

    def _unwatch(self, w: _Worker) -> None:
        loop = self._loop
        if loop is not None and w.watched:
            with contextlib.suppress(Exception):
                loop.remove_reader(w.sock.fileno())
            w.watched = False

    def _idle_readable(self, w: _Worker) -> None:
        """An idle worker's socket is readable: it can only be EOF, the worker died."""
        self._replace(w)

    async def _acquire(self) -> _Worker:
        loop = asyncio.get_running_loop()
        if self._loop is None:
            self._loop = loop
            with self._lock:
                idle = list(self._idle)
            for iw in idle:  # started before the loop was known: watch them now
                self._watch(iw)
        with self._lock:
            if self._closed:
                raise RuntimeError("the simulation workers are shut down")
            w: _Worker | None = self._idle.popleft() if self._idle else None
            if w is None:
                fut: asyncio.Future[_Worker] = loop.create_future()
                self._waiters.append(fut)
        if w is None:
            try:
                w = await fut
            except asyncio.CancelledError:
                if fut.done() and not fut.cancelled():  # handed a worker as we were cancelled
                    self._release(fut.result())
                raise
        self._unwatch(w)
        return w

    # ---------------------------------------------------------------- calls

    async def run(self, fn: Any, *args: Any) -> Any:
        """``fn(*args)`` in a worker; its value, or its exception raised here. BrokenProcessPool
        if the worker died under the call."""
        blob = pickle.dumps((fn, args), protocol=5)
        w = await self._acquire()
        # the exchange is one task of its own: cancelling the caller never cuts it in half
        return await asyncio.shield(asyncio.ensure_future(self._exchange(w, blob)))

    async def _exchange(self, w: _Worker, blob: bytes) -> Any:
        loop = asyncio.get_running_loop()
        try:
            await loop.sock_sendall(w.sock, _LEN.pack(len(blob)) + blob)
            (n,) = _LEN.unpack(await _arecv_exact(loop, w.sock, _LEN.size))
            if n > _MAX_MESSAGE:
                raise BrokenProcessPool(f"a simulation worker sent a {n}-byte answer")
            data = await _arecv_exact(loop, w.sock, n)
        except (OSError, BrokenProcessPool) as e:
            self._replace(w)
            raise BrokenProcessPool(f"a simulation worker died under the call ({e})") from None
        w.calls += 1
        self._release(w)
        ok, value = pickle.loads(data)
        if ok:
            return value
        raise value

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop every worker: its socket is closed (it exits on EOF); killed if it lingers."""
        with self._lock:
            self._closed = True
            workers, self._all = list(self._all), []
            self._idle.clear()
            waiters, self._waiters = list(self._waiters), collections.deque()
        for fut in waiters:
            loop = self._loop
            if loop is not None and not fut.done():
                with contextlib.suppress(RuntimeError):
                    loop.call_soon_threadsafe(_cancel, fut)
        for w in workers:
            if self._loop is not None and _in_loop(self._loop):
                self._unwatch(w)
            with contextlib.suppress(OSError):
                w.sock.close()
        deadline = time.monotonic() + timeout
        for w in workers:
            w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(1.0)


def _cancel(fut: asyncio.Future[Any]) -> None:
    if not fut.done():
        fut.cancel()


def _in_loop(loop: asyncio.AbstractEventLoop) -> bool:
    try:
        return asyncio.get_running_loop() is loop
    except RuntimeError:
        return False
