"""Everything that reaches into viser's private attributes, in one place (viser 1.1.1, pinned in
pyproject.toml). Each helper fails loudly or degrades safely if viser changes underneath."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np
import viser
from viser import _messages

__all__ = ["client_alive", "connection_headers", "connection_of", "connection_path", "one_wakeup",
           "set_position", "set_wxyz", "websock_server"]


def websock_server(server: viser.ViserServer) -> Any:
    """viser's infra-level websocket server: its connect hooks see the raw connection, and so
    the upstream request path that carries the tab id (see ArmViewer._on_ws_open)."""
    ws = server._websock_server
    if not hasattr(ws, "_live_connections"):
        raise RuntimeError("viser changed: cannot link clients to tabs (no _live_connections)")
    return ws


def connection_path(ws: Any, conn: Any) -> str:
    """Request path of the websocket connection ``conn`` (``""`` if unknown).
    ``_live_connections`` maps the client id to *this* connection (set just before the connect
    hooks run), so the path belongs to exactly this client."""
    raw = getattr(ws, "_live_connections", {}).get(conn.client_id)
    request = getattr(raw, "request", None)
    return getattr(request, "path", "") or ""


def client_alive(client: viser.ClientHandle) -> bool:
    """False once the client's message buffer is closed (read-only): a disconnected client's
    buffer is closed before viser runs the disconnect callbacks; skipping it avoids a "queued on
    a closed connection" warning."""
    buf = getattr(getattr(client, "_websock_connection", None), "get_message_buffer", None)
    try:
        return buf is None or not buf().done
    except Exception:
        return True


def connection_of(ws: Any, conn: Any) -> Any:
    """The raw websockets ServerConnection of ``conn`` (None if unknown)."""
    return getattr(ws, "_live_connections", {}).get(conn.client_id)


def connection_headers(ws: Any, conn: Any) -> Any:
    """The handshake request headers of ``conn`` (case-insensitive; None if unknown)."""
    request = getattr(connection_of(ws, conn), "request", None)
    return getattr(request, "headers", None)


def set_wxyz(node: Any, wxyz: tuple[float, float, float, float]) -> None:
    """``node.wxyz = wxyz``, sent even when within ``np.allclose`` of the last value: viser's
    setter drops such a change (rtol 1e-5), so a run's final hub angle (5e-6 rad from the sample
    before it) never reached the client and the arm ended one sample short. The caller skips
    values that are exactly unchanged."""
    _set_exact(node, "wxyz", wxyz, lambda impl, v: _messages.SetOrientationMessage(impl.name, v))


def set_position(node: Any, position: tuple[float, float, float]) -> None:
    """``node.position = position``, sent even when within ``np.allclose`` (see set_wxyz)."""
    _set_exact(node, "position", position,
               lambda impl, v: _messages.SetPositionMessage(impl.name, v))


def _set_exact(node: Any, attr: str, value: tuple[float, ...], message: Any) -> None:
    impl = getattr(node, "_impl", None)
    current = getattr(impl, attr, None)
    queue = getattr(getattr(impl, "api", None), "_queue_scene_message", None)
    if not isinstance(current, np.ndarray) or current.shape != (len(value),) or queue is None:
        raise RuntimeError(f"viser changed: cannot set a node's {attr} exactly")
    v = tuple(float(x) for x in value)
    current[:] = v  # what viser's own setter stores: its later compares start from here
    queue(message(impl, v))


@contextlib.contextmanager
def one_wakeup(clients: Iterable[viser.ClientHandle]) -> Iterator[None]:
    """One atomic window over every client in ``clients``, closed with a single wake-up of
    viser's event loop. Each ``client.atomic()`` ends with its own ``call_soon_threadsafe``
    (a write to the loop's self-pipe that wakes viser's thread, which then contends for the GIL
    with the thread still pushing): 30 tabs took 30 of them per playback tick, and the server's
    event loop waited behind both threads (issue 13). Windows nested inside this one (each
    scene's own ``atomic()``) do not flush. A client whose buffer does not look as expected (a
    viser that changed) is left out: its own window flushes it, as before."""
    buffers = []
    for c in clients:
        conn = getattr(c, "_websock_connection", None)
        try:
            buf = conn.get_message_buffer() if conn is not None else None
        except Exception:
            buf = None
        if buf is not None and all(hasattr(buf, a) for a in
                                   ("atomic_start", "buffer_lock", "atomic_counter", "event_loop",
                                    "message_event")):
            buffers.append(buf)
    started = []
    try:
        for b in buffers:
            b.atomic_start()
            started.append(b)
        yield
    finally:
        wake: dict[Any, list[Any]] = {}
        for b in started:
            with b.buffer_lock:
                b.atomic_counter -= 1
                flush = b.atomic_counter == 0
            if flush:
                wake.setdefault(b.event_loop, []).append(b.message_event)
        for loop, events in wake.items():
            with contextlib.suppress(RuntimeError):  # a closed loop: nothing to wake
                loop.call_soon_threadsafe(_set_all, events)


def _set_all(events: list[Any]) -> None:
    for e in events:
        e.set()
