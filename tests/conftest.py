"""Shared fixtures: the real app (TestClient with its lifespan) and uvicorn on a loopback port.
The helpers behind them live in tests/support (shared with the benchmarks)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.support.servers import WITH_VIEWER, LiveServer, live_server

# the hand-ins database of every test server (and of the servers they start as subprocesses)
# goes to a temporary directory, never the user's data directory
os.environ.setdefault("FLEXARM_DATA_DIR", tempfile.mkdtemp(prefix="flexarm-test-data-"))


@pytest.fixture(scope="session")
def client() -> Iterator[TestClient]:
    # a Host the allow-list knows (TestClient says "testserver" by default)
    with TestClient(create_app(Settings(), with_viewer=WITH_VIEWER), base_url="http://127.0.0.1") as c:
        yield c


@pytest.fixture(scope="session")
def server() -> Iterator[LiveServer]:
    with live_server() as srv:
        yield srv
