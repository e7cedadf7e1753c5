"""A real Dask cluster on loopback: `dask scheduler` and two `dask worker` processes (one
thread each, no dashboard, no nanny, so that killing a worker really loses it)."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask_cli() -> str:
    exe = Path(sys.executable).with_name("dask")
    if exe.exists():
        return str(exe)
    found = shutil.which("dask")
    if found is None:
        raise FileNotFoundError("dask")
    return found


class LoopbackCluster:
    def __init__(self, workers: int = 2) -> None:
        try:
            import distributed  # noqa: F401

            self.cli = _dask_cli()
        except (ImportError, FileNotFoundError):
            if os.environ.get("CI") == "true":
                pytest.fail("dask[distributed] is missing under CI=true")
            pytest.skip("dask[distributed] not installed")
        self.dir = tempfile.mkdtemp(prefix="flexarm-dask-")
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.logs: list[Path] = []
        self.scheduler = self._spawn("scheduler", ["scheduler", "--host", "127.0.0.1", "--port",
                                                   str(self.port), "--no-dashboard"])
        self.workers: list[subprocess.Popen[bytes]] = []
        self._wait(lambda c: True, "the scheduler")
        for i in range(workers):
            self.workers.append(self._spawn(f"worker{i}", [
                "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                "--no-dashboard", "--name", f"w{i}", "--memory-limit", "0",
                "--local-directory", self.dir]))
        self._wait(lambda c: len(c.scheduler_info()["workers"]) == workers, f"{workers} workers")

    def _spawn(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        log = Path(self.dir) / f"{name}.log"
        self.logs.append(log)
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        with log.open("wb") as f:
            return subprocess.Popen([self.cli, *args], stdout=f, stderr=subprocess.STDOUT,
                                    env=env, cwd=self.dir)

    def _wait(self, ok, what: str, timeout: float = 180.0) -> None:
        from distributed import Client

        deadline = time.monotonic() + timeout
        last: Exception | None = None
        while time.monotonic() < deadline:
            try:
                with Client(self.address, timeout=5, set_as_default=False) as c:
                    if ok(c):
                        return
            except (OSError, TimeoutError) as e:
                last = e
            time.sleep(0.2)
        raise RuntimeError(f"{what} not up after {timeout:.0f} s ({last!r}): {self.tail()}")

    def tail(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}" for p in self.logs
                         if p.exists())

    def worker_pid_of(self, address: str, client) -> int:
        pids = client.run(os.getpid, workers=[address])
        return int(pids[address])

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(10)
        with contextlib.suppress(OSError):
            shutil.rmtree(self.dir)


@pytest.fixture()
def dask_cluster() -> Iterator[LoopbackCluster]:
    c = LoopbackCluster(2)
    try:
        yield c
    finally:
        c.stop()
