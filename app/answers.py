"""Large answers, streamed: pieces encoded off the event loop, each write bounded in time, the
bytes a burst held handed back to the operating system afterwards.

A client that stops reading blocks uvicorn's flow control after ~64 KB; the next write then waits,
and after FLEXARM_HTTP_SEND_TIMEOUT seconds the answer is abandoned and the connection closed.
Whatever the answer held (its result arrays, counted in a ``ByteBudget``) is released at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import ctypes.util
import logging
from collections.abc import Callable, Iterator
from typing import Any

from starlette.responses import Response
from starlette.types import Receive, Scope, Send

log = logging.getLogger("flexarm.answers")

__all__ = ["AnswerBudget", "StreamedAnswer", "trim_soon"]

_END = object()
TRIM_AFTER_BYTES = 1 << 20  # answers above this schedule a malloc_trim


def _load_trim() -> Callable[[int], int] | None:
    """glibc's malloc_trim: freed heap (the many small pieces of a burst) goes back to the
    OS instead of staying in the process's arenas. None where there is no glibc."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        fn = libc.malloc_trim
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_size_t]
    fn.restype = ctypes.c_int
    return fn


_TRIM = _load_trim()
_trim_pending: dict[int, asyncio.TimerHandle] = {}


def trim_now() -> None:
    if _TRIM is not None:
        _TRIM(0)


def trim_soon(delay: float = 0.25) -> None:
    """malloc_trim(0) once a burst is over (debounced: one trim per quiet ``delay``), in a
    thread: it walks the heap and must not stall the loop."""
    if _TRIM is None:
        return
    loop = asyncio.get_running_loop()
    key = id(loop)
    handle = _trim_pending.pop(key, None)
    if handle is not None:
        handle.cancel()

    def fire() -> None:
        _trim_pending.pop(key, None)
        loop.run_in_executor(None, trim_now)

    _trim_pending[key] = loop.call_later(delay, fire)


class AnswerBudget:
    """Bytes held by answers in flight, all clients (the event loop's only)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0
        self._freed = asyncio.Event()

    async def take(self, n: int, wait: float) -> bool:
        """Reserve ``n`` bytes, waiting up to ``wait`` s for others to finish; one answer may
        always run alone, however big."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + wait
        while self.used and self.used + n > self.limit:
            left = deadline - loop.time()
            if left <= 0:
                return False
            self._freed.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(min(left, 0.5)):
                    await self._freed.wait()
        self.used += n
        return True

    def give(self, n: int) -> None:
        self.used = max(0, self.used - n)
        self._freed.set()


class StreamedAnswer(Response):
    """An answer sent as the pieces of ``pieces`` (a sync iterator, advanced in a worker
    thread), each write given ``send_timeout`` seconds; ``on_close`` runs however it ends."""

    def __init__(self, pieces: Iterator[bytes], *, media_type: str, send_timeout: float,
                 headers: dict[str, str] | None = None,
                 on_close: Callable[[], None] | None = None, size_hint: int = 0) -> None:
        super().__init__(content=None, media_type=media_type, headers=headers)
        # no content-length: the body is chunked (its size is known only once encoded)
        self.raw_headers = [(k, v) for k, v in self.raw_headers if k != b"content-length"]
        self.pieces = pieces
        self.send_timeout = send_timeout
        self.on_close = on_close
        self.size_hint = size_hint

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        loop = asyncio.get_running_loop()
        gone = asyncio.Event()

        async def watch() -> None:  # a client that hangs up ends the answer at once
            while True:
                msg = await receive()
                if msg["type"] == "http.disconnect":
                    gone.set()
                    return

        watcher = asyncio.ensure_future(watch())
        sent = 0
        try:
            await send({"type": "http.response.start", "status": self.status_code,
                        "headers": self.raw_headers})
            while not gone.is_set():
                piece: Any = await loop.run_in_executor(None, next, self.pieces, _END)
                if piece is _END:
                    break
                async with asyncio.timeout(self.send_timeout):
                    await send({"type": "http.response.body", "body": piece, "more_body": True})
                sent += len(piece)
            else:
                return
            async with asyncio.timeout(self.send_timeout):
                await send({"type": "http.response.body", "body": b"", "more_body": False})
        except TimeoutError:
            # the client does not read: give up on it (uvicorn closes the connection)
            log.info("answer abandoned after %d bytes: client not reading for %.0f s",
                     sent, self.send_timeout)
        finally:
            watcher.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await watcher
            close = getattr(self.pieces, "close", None)
            if close is not None:
                close()
            if self.on_close is not None:
                self.on_close()
            if sent + self.size_hint > TRIM_AFTER_BYTES:
                trim_soon()
