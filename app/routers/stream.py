"""WS /api/v1/stream: runs streamed in chunks; the latest run wins."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import uuid
from typing import TYPE_CHECKING, Any

import orjson
from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from ..deps import SettingsDep, ViewerDep
from ..limits import ClientLimitError, json_depth_exceeds
from ..origin import origin_allowed
from ..payloads import dumps
from ..settings import Settings
from ..streamqueue import Ticket
from ..tabs import TAB_RE, TAB_RULE
from ..workers import SimPool, StreamError, stream_task
from .common import client_of

if TYPE_CHECKING:
    from ..viewer import ArmViewer

router = APIRouter(tags=["stream"])
log = logging.getLogger("flexarm.stream")
MAX_ID = 128
# samples per chunk frame a run may ask for ("chunk"): a whole default run (1,501 samples) fits
# one frame; the bound keeps a frame under ~1.6 MB binary (12 signals x 8 B) / ~2.5 MB of JSON
MIN_CHUNK, MAX_CHUNK = 10, 16384


class Stream:
    """One websocket: receives commands, runs at most one simulation stream at a time."""

    def __init__(self, ws: WebSocket, tab: str, settings: Settings, procs: SimPool,
                 viewer: ArmViewer | None) -> None:
        self.ws = ws
        self.tab = tab
        self.settings = settings
        self.procs = procs  # the worker processes (app/workers.py)
        self.viewer = viewer
        self.task: asyncio.Task[None] | None = None
        self.send_lock = asyncio.Lock()
        self.closed = False
        self.last_id: str | int | None = None
        self.inflight: Ticket | None = None  # this socket's run in the line or in a worker
        self.receiver: asyncio.Task[Any] | None = None  # the connection's receive loop
        self.dropped = False

    async def send(self, data: bytes, binary: bool = False) -> None:
        if self.closed:
            return
        async with self.send_lock:
            try:
                # asyncio.timeout, not wait_for: wait_for (3.11) wraps the send in a new task
                # that runs one loop iteration later, for each of a run's ~18 frames; under a
                # class of 30 that doubled request-to-done (p95 190 -> 90 ms, load_class.py)
                async with asyncio.timeout(self.settings.ws_send_timeout):
                    if binary:
                        await self.ws.send_bytes(data)
                    else:
                        await self.ws.send_text(data.decode())
            except (TimeoutError, RuntimeError, WebSocketDisconnect, OSError):
                # a client that does not read (or is gone) is dropped, not buffered for
                self.closed = True
                with contextlib.suppress(Exception):
                    # bounded: with the write buffer full the close frame cannot get out either
                    # (uvicorn's send waits for the buffer to drain, which it never does)
                    async with asyncio.timeout(1.0):
                        await self.ws.close(code=1008)
                self.drop()

    def drop(self) -> None:
        """End the receive loop, which would otherwise wait for a frame from the dropped client
        forever (holding the run's frames and the stream slot): the handler returns and uvicorn
        closes the transport."""
        r = self.receiver
        if r is not None and r is not asyncio.current_task() and not r.done():
            self.dropped = True
            r.cancel()

    async def error(self, run_id: Any, detail: str, field: str | None = None) -> None:
        await self.send(dumps({"type": "error", "id": run_id, "detail": detail, "field": field}))

    async def cancel(self) -> None:
        if self.task is not None and not self.task.done():
            self.task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self.task
        self.task = None
        # a run still waiting in the line was cancelled with its task (it never runs); one
        # already in a worker finishes (a stream run takes a ms; the core's budget bounds it)

    async def handle(self, text: str) -> None:
        if len(text) > self.settings.ws_max_message:
            await self.error(None, f"frame: larger than {self.settings.ws_max_message} bytes", "frame")
            return
        if json_depth_exceeds(text, 32):
            await self.error(None, "frame: JSON nested too deeply", "frame")
            return
        try:
            msg = orjson.loads(text)
        except orjson.JSONDecodeError as e:
            await self.error(None, f"frame: malformed JSON ({e})", "frame")
            return
        if not isinstance(msg, dict):
            await self.error(None, "frame: must be a JSON object with a type", "frame")
            return
        kind = msg.get("type")
        run_id = msg.get("id")
        if run_id is not None and (not isinstance(run_id, str | int) or len(str(run_id)) > MAX_ID):
            await self.error(None, f"id: must be a string of at most {MAX_ID} characters", "id")
            return
        if kind == "run":
            await self.cancel()  # latest wins: nothing queues behind a drag
            pace = msg.get("pace", "fast")
            if pace not in ("fast", "realtime"):
                await self.error(run_id, f"pace: must be 'fast' or 'realtime', got {pace!r}", "pace")
                return
            fmt = msg.get("format", "json")
            if fmt not in ("json", "binary"):
                await self.error(run_id, f"format: must be 'json' or 'binary', got {fmt!r}", "format")
                return
            chunk = msg.get("chunk", self.settings.stream_chunk)
            if (not isinstance(chunk, int) or isinstance(chunk, bool)
                    or not MIN_CHUNK <= chunk <= MAX_CHUNK):
                await self.error(run_id, f"chunk: must be an integer number of samples in "
                                         f"[{MIN_CHUNK}, {MAX_CHUNK}], got {chunk!r}", "chunk")
                return
            self.last_id = run_id
            self.task = asyncio.create_task(self.run(run_id, msg.get("scenario"), pace, fmt, chunk))
        elif kind == "cancel":
            await self.cancel()
            await self.send(dumps({"type": "cancelled", "id": self.last_id}))
        elif kind == "replay":
            ok = self.viewer is not None and self.viewer.replay(self.tab)
            if ok:
                await self.send(dumps({"type": "replay", "id": self.last_id}))
            else:
                await self.error(self.last_id, "replay: no run to replay on this tab yet", "type")
        elif kind in ("seek", "view"):  # the 3D arm follows the plots' cursor
            from ..viewer.commands import view_command  # lazy: viser loads only with the viewer

            err = view_command(self.viewer, self.tab, msg)
            if err is not None:
                await self.error(run_id, err.detail, err.field)
        elif kind == "ping":
            await self.send(dumps({"type": "pong", "id": run_id}))
        else:
            await self.error(run_id, f"type: must be run, cancel, replay, seek, view or ping, got {kind!r}",
                             "type")

    async def run(self, run_id: Any, scenario: Any, pace: str, fmt: str = "json",
                  chunk: int | None = None) -> None:
        chunk = chunk or self.settings.stream_chunk
        try:
            # a cancelled run's simulation keeps its worker until it returns: wait for it, so
            # one socket never holds more than one worker of the shared pool
            # (a superseded run still waiting in the line is replaced there)
            t = prev = self.inflight
            if t is not None and t.served and not t.settled.done():
                await asyncio.shield(t.settled)
            # validation, simulation and encoding all happen in a worker process
            # (app/workers.py), reached through the fair line of app/streamqueue.py; a worker
            # that dies under the run is replaced and the run retried by SimPool.submit
            ticket = self.procs.streams.submit(self, stream_task, scenario, run_id, chunk, fmt,
                                               self.viewer is not None, after=prev)
            self.inflight = ticket
            out = await ticket.result
            if isinstance(out, StreamError):
                await self.error(run_id, out.detail, out.field)
                ticket.delivered = True  # its answer reached the client (see StreamQueue.submit)
                return
            frames = out.frames
            loop = asyncio.get_running_loop()
            await self.send(frames[0])
            if self.viewer is not None:
                # the 3D view is a side show: whatever it refuses, the frames and done go out
                if out.arm is not None:
                    self.viewer.play_run(self.tab, out.arm)
                elif out.arm_error is not None:
                    log.warning("3D view: run not played: %s", out.arm_error)
            t0 = loop.time()
            ts = out.times() if pace == "realtime" else None
            for i, frame in enumerate(frames[1:-1]):
                if ts is not None:
                    # send a chunk once the wall clock has reached its last sample
                    last = min((i + 1) * chunk, len(ts)) - 1
                    delay = t0 + float(ts[last]) - loop.time()
                    if delay > 0:
                        await asyncio.sleep(delay)
                else:
                    await asyncio.sleep(0)  # let a newer run or a cancel in
                await self.send(frame, out.binary)
                if self.closed:
                    return
            await self.send(frames[-1])
            ticket.delivered = True
        except asyncio.CancelledError:
            raise
        except Exception as e:  # never a dropped socket for one bad run
            log.exception("stream run failed")
            await self.error(run_id, f"internal: {type(e).__name__}: {e}")


@router.websocket("/api/v1/stream")
async def stream(ws: WebSocket, settings: SettingsDep, viewer: ViewerDep) -> None:
    st = ws.app.state  # the open-streams count, this router's own bookkeeping
    tab = ws.query_params.get("tab") or uuid.uuid4().hex
    if not origin_allowed(ws.headers, settings.cors_origins):
        await ws.close(code=1008, reason="origin: cross-site pages may not open streams")
        return
    if not TAB_RE.match(tab):
        await ws.close(code=1008, reason=f"tab: {TAB_RULE}")
        return
    client = client_of(ws)
    try:
        st.stream_slots.acquire(client)
    except ClientLimitError as e:
        # accepted, then closed with 1013 "try again later" (as the README says): a browser
        # sees the code and the reason; a refused handshake would only show a failed connect
        await ws.accept()
        await ws.close(code=1013, reason=e.detail[:120])
        return
    try:
        await ws.accept()
    except BaseException:
        st.stream_slots.release(client)
        raise
    st.streams += 1
    s = Stream(ws, tab, settings, st.procs, viewer)
    s.receiver = asyncio.current_task()
    try:
        while not s.closed:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                break
            text = msg.get("text")
            if text is None:
                raw = msg.get("bytes") or b""
                try:
                    text = raw.decode("utf-8")
                except UnicodeDecodeError:
                    await s.error(None, "frame: binary frames must be UTF-8 JSON", "frame")
                    continue
            await s.handle(text)
    except WebSocketDisconnect:
        pass
    except asyncio.CancelledError:
        me = asyncio.current_task()
        # our own cancel from drop() ends the connection quietly; any other one propagates
        if not s.dropped or me is None or me.uncancel() > 0:
            raise
    finally:
        s.closed = True
        await s.cancel()
        st.procs.streams.withdraw(s)
        st.streams -= 1
        st.stream_slots.release(client)
