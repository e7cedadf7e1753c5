"""Fixtures of the lab's browser tests: a lab server (token set, its own database) on a
loopback port and Debian's chromium, as tests/dashboard does. Under CI=true a missing browser
or an unbuilt frontend fails."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.settings import Settings
from tests.support.browser import chromium_browser, unavailable
from tests.support.servers import ROOT, LiveServer

TOKEN = "instructor-secret-browser"
INSTRUCTOR_HTML = ROOT / "app" / "static" / "instructor.html"
MARKUP_TITLE = "<b>Bold</b> title"
MARKUP_GOAL = '<img src=x onerror="window.__pwned=1"> reach the <i>target</i>'


@pytest.fixture(scope="module")
def lab_server(tmp_path_factory: Any) -> Iterator[LiveServer]:
    if not INSTRUCTOR_HTML.exists():
        unavailable("the frontend is not built (cd frontend && npm run build)")
    db = tmp_path_factory.mktemp("labdb") / "lab.sqlite3"
    exercises = tmp_path_factory.mktemp("exercises")
    # an instructor's file whose free text carries markup: it must show as text
    (exercises / "markup.toml").write_text(
        f'id = "markup"\ntitle = {MARKUP_TITLE!r}\ngoal = {MARKUP_GOAL!r}\n'
        'free = ["controller.outer_pole"]\n[base]\n[[criteria]]\nmetric = "overshoot"\n'
        'op = "<="\nvalue = 1.0\n')
    srv = LiveServer(Settings(database_url=f"sqlite:///{db}", instructor_token=TOKEN,
                              submission_rate=1000, exercises_dir=exercises)).start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    with chromium_browser() as b:
        yield b


@pytest.fixture
def page_factory(chromium: Any, lab_server: LiveServer) -> Iterator[Any]:
    contexts: list[Any] = []
    errors: list[str] = []

    def make(viewport: dict[str, int] | None = None, stub_viewer: bool = True) -> Any:
        ctx = chromium.new_context(viewport=viewport or {"width": 1500, "height": 1000},
                                   accept_downloads=True)
        ctx.set_default_timeout(30_000)
        if stub_viewer:  # WebGL under swiftshader costs a core; these tests are about the lab
            ctx.route("**/viser/**", lambda route: route.fulfill(
                status=200, content_type="text/html", body="<!doctype html><title>3D stub</title>"))
        contexts.append(ctx)
        page = ctx.new_page()
        page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
        page.on("console", lambda m: errors.append(f"console: {m.text}") if m.type == "error" else None)
        page.errors = errors
        return page

    yield make
    for ctx in contexts:
        ctx.close()


def shot(page: Any, name: str) -> Path:
    out = ROOT / "artifacts" / "screenshots"
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


