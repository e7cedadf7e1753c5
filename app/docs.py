"""/docs (Swagger UI) and /redoc served from files shipped in a Python package (fastapi-offline),
not a CDN: they work on an offline lab network and under the strict CSP, which allows exactly
their inline script/style by hash. redoc's sidebar always shows a logo from cdn.redoc.ly (no option
turns it off): the policy's img-src ('self' data: blob:) keeps the browser from asking for it."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from .security import csp, script_hash

__all__ = ["mount"]

STATIC = "/docs-static"
_INLINE = re.compile(rb"<(script|style)>(.*?)</\1>", re.S)


def _static_dir() -> Path:
    return Path(str(resources.files("fastapi_offline") / "static"))


def _with_csp(page: HTMLResponse, host: str, inline_styles: bool = False) -> HTMLResponse:
    body = bytes(page.body)
    scripts = [script_hash(m.group(2)) for m in _INLINE.finditer(body) if m.group(1) == b"script"]
    styles = [script_hash(m.group(2)) for m in _INLINE.finditer(body) if m.group(1) == b"style"]
    page.headers["content-security-policy"] = csp(host, scripts=scripts, styles=styles,
                                                  inline_styles=inline_styles)
    page.headers["cache-control"] = "no-cache"
    return page


def mount(app: FastAPI) -> None:
    router = APIRouter(include_in_schema=False)
    openapi_url = app.openapi_url or "/openapi.json"

    @router.get("/docs")
    async def swagger(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "").rstrip("/")
        page = get_swagger_ui_html(
            openapi_url=f"{root}{openapi_url}", title=f"{app.title} - API",
            swagger_js_url=f"{root}{STATIC}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{STATIC}/swagger-ui.css",
            swagger_favicon_url=f"{root}{STATIC}/favicon.png", oauth2_redirect_url=None)
        return _with_csp(page, request.headers.get("host", ""))

    @router.get("/redoc")
    async def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "").rstrip("/")
        page = get_redoc_html(
            openapi_url=f"{root}{openapi_url}", title=f"{app.title} - API",
            redoc_js_url=f"{root}{STATIC}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{STATIC}/favicon.png", with_google_fonts=False)
        # redoc renders with styled-components (runtime style elements) and a blob: worker
        return _with_csp(page, request.headers.get("host", ""), inline_styles=True)

    app.include_router(router)
    app.mount(STATIC, StaticFiles(directory=_static_dir()), name="docs-static")
