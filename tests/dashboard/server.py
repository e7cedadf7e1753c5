"""Start the real flexarm server and a Debian chromium for the dashboard's browser tests and
benchmark (shared by tests/dashboard/conftest.py and benchmarks/bench_dashboard.py)."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STATIC_INDEX = ROOT / "app" / "static" / "index.html"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
]


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


def chromium_path() -> str | None:
    """Debian's chromium (never a browser downloaded by playwright)."""
    env = os.environ.get("FLEXARM_CHROMIUM")
    if env and Path(env).exists():
        return env
    for cand in ("/usr/bin/chromium", shutil.which("chromium") or "", shutil.which("chromium-browser") or ""):
        if cand and Path(cand).exists():
            return cand
    return None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(f"{url}/healthz", timeout=1.0) as r:
            return r.status == 200
    except OSError:
        return False


@contextlib.contextmanager
def running_server(timeout: float = 60.0, log_path: Path | None = None) -> Iterator[str]:
    """`python -m app serve` on a free loopback port; yields its base URL, stops it afterwards."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    log = open(log_path, "wb") if log_path else subprocess.DEVNULL  # noqa: SIM115
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port),
         "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + timeout
        while not _healthy(url):
            if proc.poll() is not None:
                raise RuntimeError(f"flexarm serve exited with {proc.returncode} before /healthz answered")
            if time.monotonic() > deadline:
                raise RuntimeError(f"flexarm serve did not answer /healthz within {timeout:.0f} s")
            time.sleep(0.1)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
        if log_path:
            log.close()  # type: ignore[union-attr]


def launch_chromium(playwright):  # type: ignore[no-untyped-def]
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium not found (apt-get install chromium)")
    return playwright.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True)


def viser_frame(page, timeout: float = 30.0):  # type: ignore[no-untyped-def]
    """The dashboard's 3D iframe once it navigated to the viser client (or TimeoutError)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for f in page.frames:
            if "/viser/" in f.url:
                return f
        page.wait_for_timeout(100)
    raise TimeoutError("the 3D iframe never loaded /viser/")
