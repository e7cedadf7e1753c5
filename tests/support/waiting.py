"""Waiting on conditions: every wait in the tests is a predicate polled until a generous timeout."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

import httpx


def wait_until(pred: Callable[[], Any], timeout: float, what: str, step: float = 0.02) -> None:
    """Poll ``pred`` until it is truthy; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out after {timeout:g} s waiting for {what}"
        time.sleep(step)


async def wait_until_async(pred: Callable[[], Any], timeout: float, what: str, step: float = 0.01) -> None:
    """``wait_until`` on an event loop: polls without blocking it."""
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out after {timeout:g} s waiting for {what}"
        await asyncio.sleep(step)


def healthz(url: str, timeout: float = 2.0) -> dict[str, Any] | None:
    """The server's /healthz body (``{"status": "starting" | "ok", ...}``), or None if it does not
    answer (not listening yet, or not JSON)."""
    try:
        r = httpx.get(f"{url}/healthz", timeout=timeout)
        body = r.json()
    except (httpx.HTTPError, ValueError):
        return None
    return body if isinstance(body, dict) else None


def is_ready(body: dict[str, Any] | None) -> bool:
    """The default condition: /healthz says the server is ready."""
    return body is not None and body.get("status") == "ok"
