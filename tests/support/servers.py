"""Servers for tests and benchmarks, each waiting for /healthz to say "ok" (a condition, with a
generous timeout): the app in-process on uvicorn, `flexarm serve` as a subprocess, and an app
that holds only the 3D viewer."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import uvicorn
from fastapi import FastAPI

from app.main import create_app
from app.settings import Settings
from app.viewer import ArmViewer

from .ports import free_port
from .waiting import healthz, is_ready

ROOT = Path(__file__).resolve().parents[2]
STATIC_INDEX = ROOT / "app" / "static" / "index.html"  # the built dashboard
WITH_VIEWER = True  # every test app carries the 3D viewer, as the real one does


class LiveServer:
    """The app (create_app) served by uvicorn in a thread of this process, on a free port."""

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

    def start(self, timeout: float = 180.0) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if is_ready(healthz(self.url, timeout=1)):
                return self
            assert self.thread.is_alive(), "uvicorn exited during start-up"
            time.sleep(0.05)
        raise RuntimeError(f"server not ready after {timeout:.0f} s")

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)
        assert not self.thread.is_alive(), "uvicorn did not shut down"


@contextlib.contextmanager
def live_server(**overrides: Any) -> Iterator[LiveServer]:
    """A LiveServer with these Settings overrides, stopped afterwards."""
    srv = LiveServer(Settings(**overrides)).start()
    try:
        yield srv
    finally:
        srv.stop()


class ServerProcess:
    """`python -m app serve` on a free loopback port, stopped with SIGINT (uvicorn's graceful
    shutdown), killed if it does not exit in time. Its stderr goes to a temporary file (``stderr``
    after stop(), ``output()`` meanwhile), or stdout and stderr to ``log_path``."""

    def __init__(self, env: dict[str, str] | None = None, port: int | None = None,
                 log_path: Path | None = None) -> None:
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        # to a file, never a pipe: a chatty server must not block on a full pipe
        self._log = open(log_path, "w+b") if log_path else tempfile.TemporaryFile()  # noqa: SIM115
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(self.port),
             "--log-level", "warning"],
            cwd=ROOT, env=full_env, stdout=self._log if log_path else subprocess.DEVNULL,
            stderr=self._log)
        self.exit_seconds: float | None = None
        self.stderr = ""

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_healthy(self, timeout: float = 180.0,
                     ready: Callable[[dict[str, Any] | None], bool] = is_ready) -> dict[str, Any]:
        """Poll /healthz until ``ready(body)`` (default: status "ok"); the body. Generous: a
        first start compiles the simulation kernels (~30 s, longer on a loaded machine)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self._drain()}")
            body = healthz(self.url)
            if ready(body):
                return body or {}
            time.sleep(0.1)
        raise RuntimeError(f"server not healthy after {timeout:.0f} s: {self._drain()}")

    def output(self) -> str:
        """What the server wrote so far (its stderr, or the log)."""
        return self._drain()

    def _drain(self) -> str:
        with contextlib.suppress(ValueError, OSError):
            self._log.seek(0)
            self.stderr = self._log.read().decode(errors="replace")
        return self.stderr[-4000:]

    def stop(self, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            t0 = time.monotonic()
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
                self.exit_seconds = round(time.monotonic() - t0, 2)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self._drain()
        self._log.close()
        return int(self.proc.returncode)

    def __enter__(self) -> ServerProcess:
        try:
            self.wait_healthy()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


@contextlib.contextmanager
def running_server(timeout: float = 180.0, log_path: Path | None = None) -> Iterator[str]:
    """`python -m app serve` on a free loopback port until it is ready; yields its base URL."""
    srv = ServerProcess(log_path=log_path)
    try:
        srv.wait_healthy(timeout)
        yield srv.url
    finally:
        srv.stop()


@contextlib.contextmanager
def viewer_app(**kwargs: Any) -> Iterator[tuple[ArmViewer, str, int]]:
    """A FastAPI app that only includes the viewer (its lifespan starting/stopping it), served by
    uvicorn on a free loopback port in a thread: (viewer, base URL, port)."""
    viewer = ArmViewer(host="127.0.0.1", port=0, **kwargs)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        viewer.start()
        yield
        viewer.stop()

    app = FastAPI(lifespan=lifespan)
    app.include_router(viewer.router)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, name="test-uvicorn")
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.01)
    try:
        yield viewer, f"http://127.0.0.1:{port}", port
    finally:
        server.should_exit = True
        thread.join(30)
        sock.close()
        assert not thread.is_alive(), "uvicorn did not stop"
