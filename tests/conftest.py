"""Shared fixtures: the real app (TestClient with its lifespan) and uvicorn on a loopback port."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

WITH_VIEWER = True  # every test app carries the 3D viewer, as the real one does


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="session")
def client() -> Iterator[TestClient]:
    # a Host the allow-list knows (TestClient says "testserver" by default)
    with TestClient(create_app(Settings(), with_viewer=WITH_VIEWER), base_url="http://127.0.0.1") as c:
        yield c


class LiveServer:
    def __init__(self, settings: Settings) -> None:
        self.port = free_port()
        self.app = create_app(settings, with_viewer=WITH_VIEWER)
        config = uvicorn.Config(self.app, host="127.0.0.1", port=self.port, log_level="warning",
                                ws_max_size=settings.ws_max_message)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def start(self) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + 240  # the app spawns and warms its workers first
        while time.monotonic() < deadline:
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{self.url}/healthz", timeout=1).status_code == 200:
                    return self
            time.sleep(0.05)
        raise RuntimeError("server did not start")

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=20)
        assert not self.thread.is_alive(), "uvicorn did not shut down"


@contextlib.contextmanager
def live_server(**overrides: Any) -> Iterator[LiveServer]:
    srv = LiveServer(Settings(**overrides)).start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="session")
def server() -> Iterator[LiveServer]:
    with live_server() as srv:
        yield srv
