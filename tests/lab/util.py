"""Helpers of the lab tests: raw HTTP, server-side tasks (shared helpers: tests/support)."""

from __future__ import annotations

import asyncio
import socket
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


def raw_get(port: int, target: str, headers: dict[str, str] | None = None,
            timeout: float = 10.0, limit: int = 8 << 20) -> tuple[int, dict[str, str], bytes]:
    """One HTTP/1.1 GET with the request target sent byte for byte (httpx would normalise `..`
    and percent-escapes away). Returns (status, headers, body as received)."""
    lines = [f"GET {target} HTTP/1.1", f"Host: 127.0.0.1:{port}", "Connection: close"]
    lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
    data = bytearray()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"))
        deadline = time.monotonic() + timeout
        while len(data) < limit and time.monotonic() < deadline:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = bytes(data).partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    hdrs = {}
    for h in header_lines:
        k, _, v = h.partition(":")
        hdrs[k.strip().lower()] = v.strip()
    return int(status_line.split()[1]), hdrs, body


def _coro_name(t: asyncio.Task[Any]) -> str:
    c = t.get_coro()
    return getattr(c, "__qualname__", repr(c))


def server_tasks(srv: Any) -> list[str]:
    """Names (coroutine qualnames) of the tasks alive on a live server's event loop."""

    async def names() -> list[str]:
        me = asyncio.current_task()
        return sorted(_coro_name(t) for t in asyncio.all_tasks() if t is not me)

    return asyncio.run_coroutine_threadsafe(names(), srv.app.state.loop).result(5)


def stream_tasks(srv: Any) -> list[str]:
    """The tasks a websocket connection owns (its handler, its runs, the viser bridge)."""
    return [n for n in server_tasks(srv) if n.startswith(("Stream.", "WebSocket")) or "bridge" in n
            or "pump" in n or "viser_to_browser" in n or "browser_to_viser" in n]
