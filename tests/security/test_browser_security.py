"""In real Chromium against the real app on loopback: the script-injection link of issue 15
(a second `websocket` parameter naming a foreign viser server whose GUI carries an onerror
script) loads and runs nothing of that server, and the dashboard, the 3D view and /docs work
under their Content-Security-Policy with no violation reported.

Under CI=true a missing browser or an unbuilt dashboard fails these tests; locally they skip."""

from __future__ import annotations

import contextlib
import io
import threading
import urllib.parse
from collections.abc import Iterator
from typing import Any

import pytest

from tests.support.browser import chromium_path, in_ci, launch_chromium
from tests.support.servers import STATIC_INDEX, LiveServer, live_server
from tests.support.waiting import wait_until

pytestmark = [pytest.mark.timeout(400), pytest.mark.browser]

# every frame records what its CSP blocked and whether a foreign script ever ran
RECORD = """
window.__csp = [];
document.addEventListener('securitypolicyviolation', e => window.__csp.push(
  {directive: e.violatedDirective, blocked: e.blockedURI, sample: e.sample}), true);
"""
PWN = ("<img src=x onerror=\"window.__pwned = 'foreign script ran'; "
       "(window.top || window).__pwned = 'foreign script ran'; fetch('/api/v1/presets')\">")


def _need(ok: bool, reason: str) -> None:
    if not ok:
        if in_ci():
            pytest.fail(f"{reason} (CI=true: browser tests must run)", pytrace=False)
        pytest.skip(reason)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need(False, "the playwright package is not installed")
    _need(chromium_path() is not None, "chromium is not installed")
    with sync_playwright() as p:
        b = launch_chromium(p)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def srv() -> Iterator[LiveServer]:
    with live_server() as s:
        yield s


class Foreign:
    """An attacker's viser server on loopback, counting every connection that reaches it."""

    def __init__(self) -> None:
        import viser

        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.server.gui.add_html(PWN)
        self.port = self.server.get_port()
        self.handshakes = 0
        self.clients = 0
        self._lock = threading.Lock()
        # infra-level: right after a websocket handshake, before any message
        self.server._websock_server.on_client_connect(lambda _c: self._count("handshakes"))
        self.server.on_client_connect(lambda _c: self._count("clients"))

    def _count(self, what: str) -> None:
        with self._lock:
            setattr(self, what, getattr(self, what) + 1)

    def stop(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


@pytest.fixture
def foreign() -> Iterator[Foreign]:
    f = Foreign()
    try:
        yield f
    finally:
        f.stop()


def _context(browser: Any) -> Any:
    ctx = browser.new_context(viewport={"width": 900, "height": 650})
    ctx.add_init_script(RECORD)
    return ctx


def _frames_state(page: Any) -> list[dict[str, Any]]:
    out = []
    for f in page.frames:
        with contextlib.suppress(Exception):
            out.append({"url": f.url, **f.evaluate("({csp: window.__csp || [], pwned: window.__pwned})")})
    return out


def test_the_injection_link_loads_and_runs_nothing_foreign(browser: Any, srv: LiveServer,
                                                           foreign: Foreign) -> None:
    viewer = srv.app.state.viewer
    ours = f"ws://127.0.0.1:{srv.port}/viser/ws/t"
    link = (f"{srv.url}/viser/?tab=t&websocket=ws://127.0.0.1:{foreign.port}"
            f"&websocket={ours}")
    ctx = _context(browser)
    try:
        page = ctx.new_page()
        requests: list[str] = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(link, wait_until="load")
        # the page was sent to the server's one address, and connected there
        assert page.url == f"{srv.url}/viser/?tab=t&hideViserLogo=&websocket=" + \
            ours.replace(":", "%3A").replace("/", "%2F")
        wait_until(lambda: viewer.stats()["clients"] >= 1, 60, "the 3D page connected to our bridge")
        page.wait_for_function("() => window.__viserMutable !== undefined", timeout=60_000)
        # defence in depth: even a script of the page itself cannot reach the foreign server
        page.evaluate(f"() => {{ try {{ new WebSocket('ws://127.0.0.1:{foreign.port}/'); }} "
                      "catch (e) { window.__wsError = String(e); } }")
        page.wait_for_function(
            f"() => window.__wsError || window.__csp.some(v => v.blocked.includes(':{foreign.port}'))",
            timeout=30_000)
        # and an injected onerror handler (what the foreign GUI would have sent) does not run
        page.evaluate("() => document.body.insertAdjacentHTML('beforeend', "
                      "'<img src=x onerror=\"window.__pwned = 1\">')")
        page.wait_for_function("() => window.__csp.some(v => v.directive.startsWith('script-src'))",
                               timeout=30_000)
        state = _frames_state(page)
    finally:
        ctx.close()
    assert foreign.handshakes == 0 and foreign.clients == 0, "the foreign viser server was reached"
    assert all(s.get("pwned") is None for s in state), state
    # nothing was requested from the foreign server (the link itself only names it)
    assert not [u for u in requests if urllib.parse.urlsplit(u).port == foreign.port], requests
    assert all(u.startswith((srv.url, "data:", "blob:")) for u in requests), requests


@pytest.mark.parametrize("where", ["dashboard", "3d", "docs"])
def test_pages_work_with_no_csp_violation(browser: Any, srv: LiveServer, where: str) -> None:
    if where == "dashboard":
        _need(STATIC_INDEX.exists(), "the dashboard is not built (cd frontend && npm run build)")
    viewer = srv.app.state.viewer
    ctx = _context(browser)
    errors: list[str] = []
    try:
        page = ctx.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        if where == "dashboard":
            before = viewer.stats()["clients"]
            page.goto(f"{srv.url}/", wait_until="load")
            page.wait_for_function("() => window.__lastUpdate && window.__lastUpdate.id", timeout=60_000)
            # its 3D view connected through the bridge, inside the dashboard's frame
            wait_until(lambda: viewer.stats()["clients"] > before, 60, "the dashboard's 3D view")
            assert any("/viser/" in f.url for f in page.frames)
        elif where == "3d":
            page.goto(f"{srv.url}/viser/?tab=cspTab", wait_until="load")
            page.wait_for_function("() => window.__viserMutable !== undefined", timeout=60_000)
            wait_until(lambda: any(k == "cspTab" for k in viewer._tabs), 60, "the 3D page's client")
        else:
            page.goto(f"{srv.url}/docs", wait_until="load")
            page.wait_for_function("() => document.querySelectorAll('.opblock').length >= 5",
                                   timeout=60_000)
            assert "/api/v1/simulate" in page.inner_text("body")
        page.wait_for_timeout(1500)  # late violations (workers, fonts, lazy modules)
        state = _frames_state(page)
    finally:
        ctx.close()
    assert state and all(s["csp"] == [] for s in state), state
    assert not [e for e in errors if "Content Security Policy" in e], errors
