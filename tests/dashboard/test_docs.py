"""/docs (Swagger UI) and /redoc render the API offline: their scripts, styles and icon come from
the server (/docs-static, the files of the fastapi-offline package, app/docs.py), and the pages
work with every request off the loopback blocked."""

from __future__ import annotations

import urllib.parse
from typing import Any

import httpx


def _offline_page(browser: Any, base: str) -> tuple[Any, Any, list[str], list[str]]:
    """A page whose requests to anything but the server are aborted (and recorded)."""
    ctx = browser.new_context(viewport={"width": 1200, "height": 900}, service_workers="block")
    blocked: list[str] = []
    errors: list[str] = []
    host = urllib.parse.urlsplit(base).netloc

    def route(r: Any) -> None:
        url = urllib.parse.urlsplit(r.request.url)
        if url.scheme in ("data", "blob") or url.netloc == host:
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    ctx.route("**/*", route)
    page = ctx.new_page()
    page.on("pageerror", lambda e: errors.append(str(e)))
    return ctx, page, blocked, errors


def _operations(base: str) -> list[tuple[str, str, str]]:
    spec = httpx.get(f"{base}/openapi.json", timeout=30).json()
    return [(m.upper(), p, op.get("summary") or "") for p, item in spec["paths"].items()
            for m, op in item.items() if m in ("get", "post", "put", "delete", "patch")]


def test_swagger_ui_renders_every_operation_offline(server_url: str, browser: Any) -> None:
    ops = _operations(server_url)
    assert len(ops) >= 8  # design, simulate, batch (3), stream's siblings, fields, presets, ...
    ctx, page, blocked, errors = _offline_page(browser, server_url)
    try:
        page.goto(f"{server_url}/docs", wait_until="load", timeout=60_000)
        page.wait_for_function(f"() => document.querySelectorAll('.opblock').length >= {len(ops)}",
                               timeout=120_000, polling=200)
        shown = page.evaluate("""() => Array.from(document.querySelectorAll('.opblock'), (b) => [
            b.querySelector('.opblock-summary-method')?.textContent.trim(),
            b.querySelector('.opblock-summary-path')?.getAttribute('data-path')])""")
        assert sorted(map(tuple, shown)) == sorted((m, p) for m, p, _ in ops)
        assert page.title() == "flexarm - API"
    finally:
        ctx.close()
    assert blocked == [], f"/docs asked the network for {blocked}"
    assert errors == []


def test_redoc_renders_the_api_offline(server_url: str, browser: Any) -> None:
    ops = _operations(server_url)
    ctx, page, blocked, errors = _offline_page(browser, server_url)
    try:
        page.goto(f"{server_url}/redoc", wait_until="load", timeout=60_000)
        # redoc renders one section per operation, each headed by its summary
        page.wait_for_function(
            "() => document.querySelectorAll('[data-section-id^=\"operation/\"]').length > 0",
            timeout=120_000, polling=200)
        n = page.evaluate("document.querySelectorAll('[data-section-id^=\"operation/\"]').length")
        assert n == len(ops)
        text = page.inner_text("body")
        assert all(path in text for _, path, _ in ops), "redoc lists every path"
    finally:
        ctx.close()
    assert blocked == [], f"/redoc asked the network for {blocked}"
    assert errors == []
    # redoc's sidebar logo is always a cdn.redoc.ly URL: the page's policy keeps the browser from
    # even asking (the route above would have caught the request)
    csp = httpx.get(f"{server_url}/redoc", timeout=30).headers["content-security-policy"]
    assert "img-src 'self' data:" in csp and "default-src 'self'" in csp


def test_docs_assets_are_the_packaged_files(server_url: str) -> None:
    """Served from the installed fastapi-offline package, byte for byte."""
    from importlib import resources

    static = resources.files("fastapi_offline") / "static"
    for name in ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js"):
        r = httpx.get(f"{server_url}/docs-static/{name}", timeout=30)
        assert r.status_code == 200, name
        assert r.content == (static / name).read_bytes(), name
