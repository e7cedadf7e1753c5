"""Worker processes the event loop talks to directly, one socket each (issue 13).

concurrent.futures.ProcessPoolExecutor hands every call and result through two threads of
the server process (its manager thread and the call queue's feeder): under a class, each
run's result waited for those threads to get Python's GIL from the busy event loop, and the
two cost 0.47 ms of the server's CPU per run (of 1.7 ms; 30 clients at 10 runs/s each,
measured per thread). Here the event loop writes a call to a worker's socket and a reader
callback on that socket takes the answers: no thread, no lock handoff, no task per exchange.

Two things make a round trip cheap on a virtual machine, where waking a sleeping process
costs an interrupt to another virtual CPU (measured on the 2-core VM, 1.2 ms of work and a
146 KB answer, the server otherwise idle: 2.5-3.2 ms per call, the worker idle half of it):

- **Answers in shared memory.** A 146 KB answer written to a socket wakes the reader for each
  piece the kernel queues (the worker's ``sendall`` took 0.5-0.7 ms; 14 us with nobody
  waiting). A worker writes its answer into its own shared memory (``memfd``) and sends only
  a 8-byte header: one wake-up per answer. Answers larger than a slot, and every answer where
  there is no ``memfd`` (not Linux), travel inline on the socket.
- **One call queued in each busy worker** (``pipeline=2``): a worker finishing a call reads
  the next one at once instead of sleeping until the event loop gets round to sending it.
  Together: 1.4 ms per 1.2-ms call, and the parent's CPU per call 0.53 -> 0.18 ms.

Wire format. Calls: an 8-byte little-endian length, then a pickle (protocol 5) of
``(fn, args)``. Answers, in the order of the calls: an 8-byte header, the length of a pickle of
``(True, value)`` or ``(False, exception)``; with its top bit set the pickle is in slot
``k % pipeline`` of the worker's shared memory (k: the answer's number), else it follows
inline. A worker first receives its shared memory's fd (SCM_RIGHTS), warms up and sends its pid
(inline). Slot k % pipeline is free again when answer k + pipeline is written: the parent
sends call k + pipeline only after it has read answer k.

A worker that dies (killed, out of memory) is seen at once, idle or busy: its socket reads EOF.
The calls it held fail with BrokenProcessPool, and a fresh worker is started in its place.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import functools
import logging
import mmap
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

__all__ = ["Call", "Done", "ProcPool"]

log = logging.getLogger("flexarm.procpool")

_LEN = struct.Struct("<Q")
_SHARED = 1 << 63  # header bit: the answer is in the worker's shared memory
_SOCK_BUF = 4 << 20  # an inline answer in few reads
_MAX_MESSAGE = 1 << 31
SLOT_BYTES = 4 << 20  # one shared answer slot; a default stream run's answer is ~150 KB
_READ = 1 << 16


Done = Callable[[bool, Any], None]  # called on the loop with (True, value) or (False, exception)


@dataclass(eq=False)
class Call:
    """A call handed to `ProcPool.submit`. ``cancelled``: drop it if not sent yet (it then
    never runs), else drop its answer."""

    blob: bytes  # the pickled (fn, args)
    done: Done
    cancelled: bool = False


@dataclass(eq=False)
class _Worker:
    proc: Any  # multiprocessing.Process (spawn context)
    sock: socket.socket  # the parent's end, non-blocking once ready
    pid: int
    shm: mmap.mmap | None  # its answer slots, shared with the worker
    view: memoryview | None
    pending: collections.deque[Call] = field(default_factory=collections.deque)  # sent, unanswered
    rbuf: bytearray = field(default_factory=bytearray)  # read, not yet a whole answer
    wbuf: bytearray = field(default_factory=bytearray)  # calls the socket did not take yet
    answers: int = 0  # answers read: picks the slot, as the worker's own count does
    adopted: bool = False  # its socket is watched by the event loop
    dead: bool = False
    calls: int = 0


def _serve(sock: socket.socket, init: Callable[..., None], initargs: tuple[Any, ...],
           slots: int, slot_bytes: int) -> None:
    """A worker's main: map the answer slots, warm up, say ready, then answer calls until the
    parent goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server decides when its workers stop
    shm = None
    if slot_bytes:
        _, fds, _, _ = socket.recv_fds(sock, 1, 1)
        shm = mmap.mmap(fds[0], slots * slot_bytes)
        os.close(fds[0])
    init(*initargs)
    _send(sock, pickle.dumps((True, os.getpid()), protocol=5))
    # OSError: the server closed its end while this worker was busy; nobody is waiting
    with contextlib.suppress(OSError):
        _answer(sock, shm, slots, slot_bytes)
    os._exit(0)


def _answer(sock: socket.socket, shm: mmap.mmap | None, slots: int, slot_bytes: int) -> None:
    """Answer calls until the parent goes away."""
    k = 0
    while True:
        data = _recv(sock)
        if data is None:  # the server closed its end, or died
            return
        try:
            fn, args = pickle.loads(data)
            out: tuple[bool, Any] = (True, fn(*args))
        except BaseException as e:  # every failure goes back to the caller
            out = (False, e)
        try:
            blob = pickle.dumps(out, protocol=5)
        except Exception as e:  # an answer that cannot travel is the call's error
            blob = pickle.dumps((False, RuntimeError(f"unpicklable answer: {e!r}")), protocol=5)
        if shm is not None and len(blob) <= slot_bytes:
            at = (k % slots) * slot_bytes
            shm[at:at + len(blob)] = blob
            sock.sendall(_LEN.pack(len(blob) | _SHARED))
        else:
            _send(sock, blob)
        k += 1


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


class ProcPool:
    """``processes`` worker processes (spawned), each running ``init(*initargs)`` first.

    ``start()`` (blocking, any thread) spawns them and waits until every one is warm;
    ``submit(fn, args, done)`` (on the event loop) sends a call to a worker: an idle one if
    there is one, else queued behind the call of the least busy worker with fewer than
    ``pipeline`` calls; calls wait in order of arrival; ``done`` gets the answer on the loop, in
    the reader callback itself: no task, no extra turn of the loop. ``await run(fn, *args)`` is
    the same as a coroutine. ``shutdown()`` stops them. A call that was sent runs to its end even
    when its caller gives up (its answer is read and dropped); one cancelled before it was sent
    never runs.

    Every call must be short (the server sends only class-sized runs here, bounded by its work
    budget): a call queued in a busy worker waits for that worker's current one.
    """

    def __init__(self, processes: int, init: Callable[..., None], initargs: tuple[Any, ...],
                 pipeline: int = 2, slot_bytes: int = SLOT_BYTES) -> None:
        if pipeline < 1:
            raise ValueError("pipeline: must be >= 1")
        self.processes = int(processes)
        self.pipeline = int(pipeline)
        self.slot_bytes = int(slot_bytes) if _memfd_works() else 0
        self._init = init
        self._initargs = initargs
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()  # guards _all, _fresh, _loop, _closed, restarts
        self._all: list[_Worker] = []  # live workers
        self._fresh: list[_Worker] = []  # started before the event loop was known
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closed = False
        self._started = False
        self.restarts = 0
        # event-loop side only:
        self._ready: list[_Worker] = []  # adopted workers (sockets watched)
        self._waiting: collections.deque[Call] = collections.deque()
        self._scratch = bytearray(_READ)

    # ---------------------------------------------------------------- processes

    def _spawn(self, timeout: float) -> _Worker:
        parent, child = socket.socketpair()
        for s in (parent, child):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SOCK_BUF)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCK_BUF)
        proc = self._ctx.Process(target=_serve, daemon=True, name="flexarm-sim",
                                 args=(child, self._init, self._initargs, self.pipeline,
                                       self.slot_bytes))
        proc.start()
        child.close()
        shm = None
        parent.settimeout(timeout)
        try:
            if self.slot_bytes:
                fd = os.memfd_create("flexarm-answers", os.MFD_CLOEXEC)
                try:
                    os.ftruncate(fd, self.pipeline * self.slot_bytes)
                    shm = mmap.mmap(fd, self.pipeline * self.slot_bytes)
                    socket.send_fds(parent, [b"m"], [fd])
                finally:
                    os.close(fd)
            data = _recv(parent)
            why = "it exited" if data is None else ""
        except TimeoutError:
            data, why = None, f"not warm within {timeout:g} s"
        except OSError as e:
            data, why = None, str(e)
        if data is None:
            parent.close()
            if shm is not None:
                shm.close()
            proc.kill()
            proc.join(5)
            raise RuntimeError(f"a simulation worker did not start: {why}")
        _, pid = pickle.loads(data)
        parent.setblocking(False)
        return _Worker(proc, parent, int(pid), shm, None if shm is None else memoryview(shm))

    def start(self, timeout: float = 300.0) -> list[int]:
        """Spawn every worker and wait until each is warm; their pids. Idempotent."""
        with self._lock:
            if self._started:
                return self.pids()
            self._started = True
        deadline = time.monotonic() + timeout
        # spawned one after the other: each warms (numba cache) on its own core meanwhile
        for _ in range(self.processes):
            if self._closed:  # shut down while warming up (SIGTERM at start-up)
                break
            self._add(self._spawn(max(1.0, deadline - time.monotonic())))
        return self.pids()

    def pids(self) -> list[int]:
        with self._lock:
            return sorted(w.pid for w in self._all if not w.dead)

    def _add(self, w: _Worker) -> None:
        """A warm worker joins (any thread): the event loop adopts it, or will once known."""
        with self._lock:
            if self._closed:
                _close(w)
                return
            self._all.append(w)
            loop = self._loop
            if loop is None:
                self._fresh.append(w)
                return
        with contextlib.suppress(RuntimeError):  # a closed loop: nothing waits any more
            loop.call_soon_threadsafe(self._adopt, w)

    def _adopt(self, w: _Worker) -> None:
        """On the loop: watch ``w``'s socket (answers, or EOF when it dies) and give it work."""
        if w.dead or w.adopted or self._loop is None:
            return
        self._loop.add_reader(w.sock.fileno(), self._readable, w)
        w.adopted = True
        self._ready.append(w)
        self._place()

    def _bind(self, loop: asyncio.AbstractEventLoop) -> None:
        with self._lock:
            if self._loop is not None:
                return
            self._loop = loop
            fresh, self._fresh = self._fresh, []
        for w in fresh:
            self._adopt(w)

    def _died(self, w: _Worker, why: str) -> None:
        """On the loop: ``w`` is gone (EOF, a broken socket, a garbled answer). Its calls fail;
        another worker is started in its place (in a thread: warming takes seconds)."""
        if w.dead:
            return
        w.dead = True
        if w.adopted and self._loop is not None:
            with contextlib.suppress(Exception):
                self._loop.remove_reader(w.sock.fileno())
                self._loop.remove_writer(w.sock.fileno())
        with contextlib.suppress(ValueError):
            self._ready.remove(w)
        with self._lock:
            with contextlib.suppress(ValueError):
                self._all.remove(w)
            closed = self._closed
            if not closed:
                self.restarts += 1
        err = BrokenProcessPool(f"a simulation worker died under the call ({why})")
        _fail(self._loop, list(w.pending), err)
        w.pending.clear()
        with contextlib.suppress(Exception):
            w.proc.kill()  # a garbled answer: the worker may still be running
        _close(w)
        w.proc.join(0)
        if not closed:
            try:
                threading.Thread(target=self._respawn, name="flexarm-sim-respawn", daemon=True).start()
            except RuntimeError:  # no thread to be had: the next death or restart tries again
                log.exception("cannot start a thread to replace a simulation worker")
        self._place()

    def _respawn(self) -> None:
        try:
            nw = self._spawn(300.0)
        except Exception:  # the next death tries again; calls wait for the live workers
            return
        self._add(nw)

    # ---------------------------------------------------------------- the event loop's side

    def _place(self) -> None:
        """Send waiting calls, oldest first, to an idle worker, else behind the call of the
        least busy one with room."""
        while self._waiting:
            call = self._waiting[0]
            if call.cancelled:  # its caller gave up before it was sent: it never runs
                self._waiting.popleft()
                continue
            best: _Worker | None = None
            for w in self._ready:
                if len(w.pending) < self.pipeline and (best is None or len(w.pending) < len(best.pending)):
                    best = w
            if best is None:
                return
            self._waiting.popleft()
            self._write(best, call)

    def _write(self, w: _Worker, call: Call) -> None:
        w.pending.append(call)
        data = _LEN.pack(len(call.blob)) + call.blob
        if w.wbuf:  # earlier calls still waiting for room: keep the order
            w.wbuf += data
            return
        try:
            sent = w.sock.send(data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError as e:
            self._died(w, str(e))
            return
        if sent < len(data):
            w.wbuf += data[sent:]
            assert self._loop is not None
            self._loop.add_writer(w.sock.fileno(), self._writable, w)

    def _writable(self, w: _Worker) -> None:
        try:
            sent = w.sock.send(w.wbuf)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            self._died(w, str(e))
            return
        del w.wbuf[:sent]
        if not w.wbuf and self._loop is not None:
            self._loop.remove_writer(w.sock.fileno())

    def _readable(self, w: _Worker) -> None:
        """``w``'s socket has bytes (answers' headers, an inline answer) or EOF (it died)."""
        try:
            k = w.sock.recv_into(self._scratch)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            self._died(w, str(e))
            return
        if k == 0:
            self._died(w, "its socket closed")
            return
        w.rbuf += memoryview(self._scratch)[:k]
        while not w.dead and len(w.rbuf) >= _LEN.size:
            (head,) = _LEN.unpack_from(w.rbuf)
            n = head & ~_SHARED
            if not w.pending or n > (self.slot_bytes if head & _SHARED else _MAX_MESSAGE):
                self._died(w, f"an answer nobody asked for, or of {n} bytes")
                return
            if head & _SHARED:
                assert w.view is not None
                at = (w.answers % self.pipeline) * self.slot_bytes
                out = _unpickle(w.view[at:at + n])
                del w.rbuf[:_LEN.size]
            elif len(w.rbuf) < _LEN.size + n:
                return  # the rest of an inline answer is on its way
            else:
                out = _unpickle(memoryview(bytes(w.rbuf[_LEN.size:_LEN.size + n])))
                del w.rbuf[:_LEN.size + n]
            w.answers += 1
            w.calls += 1
            call = w.pending.popleft()
            if not call.cancelled:  # else its caller gave up; the answer is dropped
                try:
                    call.done(*out)
                except Exception:  # the caller's bug: never the reader's state
                    log.exception("a worker call's done callback failed")
            self._place()

    # ---------------------------------------------------------------- calls

    def submit(self, fn: Any, args: tuple[Any, ...], done: Done) -> Call:
        """Queue ``fn(*args)`` (call on the event loop); ``done(True, value)`` or
        ``done(False, exception)`` follows on the loop, BrokenProcessPool if the worker died
        under the call. Raises RuntimeError once shut down."""
        self._bind(asyncio.get_running_loop())
        if self._closed:
            raise RuntimeError("the simulation workers are shut down")
        call = Call(pickle.dumps((fn, args), protocol=5), done)
        self._waiting.append(call)
        self._place()
        return call

    async def run(self, fn: Any, *args: Any) -> Any:
        """``fn(*args)`` in a worker; its value, or its exception raised here. BrokenProcessPool
        if the worker died under the call."""
        fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        call = self.submit(fn, args, functools.partial(_resolve, fut))
        try:
            return await fut
        except asyncio.CancelledError:
            call.cancelled = True
            raise

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop every worker: its socket is closed (it exits on EOF); killed if it lingers.
        Calls still waiting or running fail."""
        with self._lock:
            self._closed = True
            workers, self._all, self._fresh = list(self._all), [], []
            loop = self._loop
        if loop is not None and loop.is_running() and not _in_loop(loop):
            # the loop owns the watched sockets: it closes them (the workers then exit)
            try:
                loop.call_soon_threadsafe(self._abandon, workers)
            except RuntimeError:  # closed meanwhile
                self._abandon(workers)
        else:
            self._abandon(workers)
        deadline = time.monotonic() + timeout
        for w in workers:
            w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(1.0)

    def _abandon(self, workers: list[_Worker]) -> None:
        """On the loop, at shutdown: fail every waiting and running call; close the sockets."""
        err = RuntimeError("the simulation workers are shut down")
        calls = list(self._waiting)
        self._waiting.clear()
        for w in {*workers, *self._ready}:
            calls.extend(w.pending)
            w.pending.clear()
            w.dead = True
            if w.adopted and self._loop is not None:
                with contextlib.suppress(Exception):
                    self._loop.remove_reader(w.sock.fileno())
                    self._loop.remove_writer(w.sock.fileno())
            _close(w)
        self._ready.clear()
        _fail(self._loop, calls, err)


def _memfd_works() -> bool:
    """Whether answers can go through a memfd here (Linux; not refused by a sandbox)."""
    if not (hasattr(os, "memfd_create") and hasattr(socket, "send_fds")):
        return False
    try:
        os.close(os.memfd_create("flexarm-probe", os.MFD_CLOEXEC))
    except OSError as e:
        log.warning("shared memory for worker answers unavailable (%s): answers go inline", e)
        return False
    return True


def _resolve(fut: asyncio.Future[Any], ok: bool, value: Any) -> None:
    if not fut.done():
        if ok:
            fut.set_result(value)
        else:
            fut.set_exception(value)


def _fail(loop: asyncio.AbstractEventLoop | None, calls: list[Call], err: BaseException) -> None:
    """Tell the callers of ``calls`` that they failed, each on its own turn of the loop (never
    from inside the pool's own bookkeeping, which a callback could re-enter)."""
    for c in calls:
        if c.cancelled:
            continue
        if loop is None or loop.is_closed():
            with contextlib.suppress(Exception):
                c.done(False, err)
        else:
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(c.done, False, err)


def _unpickle(view: memoryview) -> tuple[bool, Any]:
    """An answer's (ok, value); an answer that cannot be read is the call's error."""
    try:
        with view:
            out = pickle.loads(view)
    except Exception as e:
        return False, RuntimeError(f"unreadable answer: {e!r}")
    return out


def _close(w: _Worker) -> None:
    with contextlib.suppress(OSError):
        w.sock.close()
    if w.view is not None:
        w.view.release()
    if w.shm is not None:
        with contextlib.suppress(BufferError):
            w.shm.close()


def _in_loop(loop: asyncio.AbstractEventLoop) -> bool:
    try:
        return asyncio.get_running_loop() is loop
    except RuntimeError:
        return False
