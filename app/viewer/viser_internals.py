"""Everything that reaches into viser's private attributes, in one place (viser 1.1.1, pinned in
pyproject.toml). Each helper fails loudly or degrades safely if viser changes underneath."""

from __future__ import annotations

from typing import Any

import viser

__all__ = ["client_alive", "connection_headers", "connection_of", "connection_path", "websock_server"]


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
