"""Fixtures for the dashboard's browser tests: the real server (package), Debian's chromium
(package), and a fresh page per test that records console errors.

In CI (CI=true) a missing browser or an unbuilt frontend fails the tests; locally they skip."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.support.browser import chromium_browser, unavailable
from tests.support.servers import ROOT, running_server

STATIC_INDEX = ROOT / "app" / "static" / "index.html"

SCREENSHOTS = ROOT / "artifacts" / "screenshots"
# every wait in a page is on a condition; this bounds it, generously: two cores shared with other
# work and a software-rendered 3D view make a page slow, never wrong
WAIT_MS = 120_000
VIEWPORT = {"width": 1500, "height": 1000}


@pytest.fixture(scope="package")
def server_url() -> Iterator[str]:
    if not STATIC_INDEX.exists():
        unavailable("the dashboard is not built (make frontend / cd frontend && npm run build)")
    log = ROOT / "artifacts" / "dashboard_server.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    with running_server(log_path=log) as url:
        yield url


@pytest.fixture(scope="package")
def browser() -> Iterator[Any]:
    with chromium_browser() as b:
        yield b


class Page:
    """A playwright page plus what it logged."""

    def __init__(self, page: Any, base: str) -> None:
        self.page = page
        self.base = base
        self.errors: list[str] = []
        self.bad_responses: list[str] = []
        page.on("console", self._console)
        page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        page.on("response", self._response)

    def _console(self, msg: Any) -> None:
        if msg.type == "error":
            self.errors.append(f"console.error: {msg.text} @ {msg.location.get('url', '')}")

    def _response(self, resp: Any) -> None:
        if resp.status >= 400:
            self.bad_responses.append(f"{resp.status} {resp.url}")

    def goto(self, path: str = "/") -> None:
        self.page.goto(self.base + path, wait_until="load", timeout=WAIT_MS)

    def wait_run(self, previous: str | None = None, timeout: float = WAIT_MS) -> dict[str, Any]:
        """Wait until the page rendered the `done` frame of a run newer than `previous`."""
        try:
            self.page.wait_for_function(
                "prev => window.__lastUpdate && window.__lastSent && window.__lastUpdate.id !== prev"
                " && window.__lastUpdate.id === window.__lastSent.id",
                arg=previous, timeout=timeout,
            )
        except Exception as e:
            state = self.page.evaluate(
                "() => JSON.stringify({sent: window.__lastSent, started: window.__lastStarted,"
                " update: window.__lastUpdate && {id: window.__lastUpdate.id,"
                " error: window.__lastUpdate.error},"
                " conn: window.__flexarm && window.__flexarm.conn, vis: document.visibilityState,"
                " status: document.querySelector('[data-status-text]')?.textContent})"
            )
            raise AssertionError(f"no run rendered: {state}; console errors: {self.errors}") from e
        return self.page.evaluate("window.__lastUpdate")

    def last_id(self) -> str | None:
        return self.page.evaluate("window.__lastUpdate ? window.__lastUpdate.id : null")

    def set_slider(self, path: str, value: float) -> None:
        """Move a slider as a user does: set its value and fire `input`."""
        self.page.evaluate(
            """([path, value]) => {
                const r = document.querySelector(`input[type=range][name="${path}"]`);
                if (!r) throw new Error('no slider ' + path);
                r.value = String(value);
                r.dispatchEvent(new Event('input', {bubbles: true}));
            }""",
            [path, value],
        )

    def scenario(self) -> dict[str, Any]:
        return self.page.evaluate("window.__flexarm.run.current.scenario")

    def shot(self, name: str) -> Path:
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path


@pytest.fixture
def new_page(browser: Any, server_url: str) -> Iterator[Any]:
    """A factory of fresh pages, each in its own context (own sessionStorage: own tab id)."""
    contexts: list[Any] = []

    def make(viewer: bool = True) -> Page:
        ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        ctx.set_default_timeout(WAIT_MS)
        if not viewer:
            # the WebGL viewer costs a core under swiftshader: tests about the plots stub it out
            ctx.route("**/viser/**", lambda route: route.fulfill(
                status=200, content_type="text/html", body="<!doctype html><title>3D view stub</title>"))
        contexts.append(ctx)
        return Page(ctx.new_page(), server_url)

    yield make
    for ctx in contexts:
        ctx.close()


@pytest.fixture
def dash(new_page: Any) -> Page:
    """The dashboard, loaded, with its first run rendered (3D viewer stubbed out)."""
    p = new_page(viewer=False)
    p.goto("/")
    p.wait_run()
    return p


def pytest_collection_modifyitems(items: list[Any]) -> None:
    here = Path(__file__).parent
    for item in items:
        if Path(str(item.fspath)).is_relative_to(here):
            item.add_marker(pytest.mark.browser)
            item.add_marker(pytest.mark.timeout(600))
