"""Helpers shared by the lab tests: the load script as a module, raw HTTP, server-side tasks."""

from __future__ import annotations

import asyncio
import importlib.util
import socket
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


def load_class() -> ModuleType:
    """benchmarks/load_class.py (not a package) imported by path, once."""
    name = "flexarm_bench_load_class"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "load_class.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod  # dataclasses look their module up while the class is built
        spec.loader.exec_module(mod)
    return sys.modules[name]


def wait_until(pred: Any, timeout: float, what: str, step: float = 0.02) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out after {timeout:g} s waiting for {what}"
        time.sleep(step)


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
