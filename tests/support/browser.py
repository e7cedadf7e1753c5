"""Debian's chromium for the browser tests and the dashboard benchmark (driven by playwright)."""

from __future__ import annotations

import contextlib
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NoReturn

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


def launch_chromium(playwright: Any, args: list[str] | None = None) -> Any:
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium not found (apt-get install chromium)")
    return playwright.chromium.launch(executable_path=exe, args=[*CHROMIUM_ARGS, *(args or [])],
                                      headless=True)


def viser_frame(page: Any, timeout: float = 30.0) -> Any:
    """The dashboard's 3D iframe once it navigated to the viser client (or TimeoutError)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for f in page.frames:
            if "/viser/" in f.url:
                return f
        page.wait_for_timeout(100)
    raise TimeoutError("the 3D iframe never loaded /viser/")


def unavailable(reason: str) -> NoReturn:
    """A browser test's missing part: a skip on a developer's machine, a failure under CI=true."""
    import pytest

    if in_ci():
        pytest.fail(f"{reason} (CI=true: browser tests must run)", pytrace=False)
    pytest.skip(reason)


@contextlib.contextmanager
def chromium_browser() -> Iterator[Any]:
    """Playwright driving Debian's chromium, for a fixture; `unavailable` when either is missing."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        unavailable("the playwright package is not installed")
    if chromium_path() is None:
        unavailable("chromium is not installed (apt-get install chromium)")
    with sync_playwright() as p:
        b = launch_chromium(p)
        try:
            yield b
        finally:
            b.close()
