"""The built dashboard (Vite output shipped in app/static) at /, and the API docs at /docs and
/redoc with their JavaScript and CSS from app/static/docs-assets (the npm packages swagger-ui-dist
and redoc, copied there by the Vite build): nothing is fetched from a CDN, so they work offline."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

DOCS_ASSETS = "/docs-assets"
# The docs pages may load only what this server serves: redoc's sidebar always shows a logo from
# cdn.redoc.ly (no option turns it off) and neither page must reach out from an offline lab. Inline
# script/style: Swagger UI's configuration script, redoc's styled-components; blob: redoc's worker.
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
            "img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; connect-src 'self'; "
            "frame-ancestors 'self'")


def static_dir() -> Path:
    return Path(str(resources.files("app") / "static"))


def _not_built(what: str) -> HTMLResponse:
    return HTMLResponse(
        f"<h1>flexarm</h1><p>{what} is not built: run <code>make run</code> "
        "(or <code>cd frontend && npm ci && npm run build</code>). The API's schema is at "
        "<a href='/openapi.json'>/openapi.json</a>.</p>", status_code=503)


def mount(app: FastAPI) -> None:
    root = static_dir()
    docs = root / "docs-assets"
    router = APIRouter(include_in_schema=False)

    @router.get("/")
    async def index() -> Response:
        page = root / "index.html"
        if not page.is_file():
            return _not_built("The dashboard")
        return FileResponse(page, headers={"cache-control": "no-cache"})

    @router.get("/docs")
    async def swagger_ui(request: Request) -> Response:
        if not (docs / "swagger-ui-bundle.js").is_file():
            return _not_built("The API documentation (/docs)")
        base = request.scope.get("root_path", "").rstrip("/")
        page = get_swagger_ui_html(
            openapi_url=f"{base}{app.openapi_url}", title=f"{app.title} - API",
            swagger_js_url=f"{base}{DOCS_ASSETS}/swagger-ui-bundle.js",
            swagger_css_url=f"{base}{DOCS_ASSETS}/swagger-ui.css",
            swagger_favicon_url=f"{base}{DOCS_ASSETS}/favicon-32x32.png")
        page.headers["content-security-policy"] = DOCS_CSP
        return page

    @router.get("/redoc")
    async def redoc(request: Request) -> Response:
        if not (docs / "redoc.standalone.js").is_file():
            return _not_built("The API documentation (/redoc)")
        base = request.scope.get("root_path", "").rstrip("/")
        page = get_redoc_html(
            openapi_url=f"{base}{app.openapi_url}", title=f"{app.title} - API",
            redoc_js_url=f"{base}{DOCS_ASSETS}/redoc.standalone.js",
            redoc_favicon_url=f"{base}{DOCS_ASSETS}/favicon-32x32.png", with_google_fonts=False)
        page.headers["content-security-policy"] = DOCS_CSP
        return page

    app.include_router(router)
    assets = root / "assets"
    if assets.is_dir():
        # StaticFiles resolves paths inside its directory only (no traversal)
        app.mount("/assets", StaticFiles(directory=assets), name="assets")
    if docs.is_dir():
        app.mount(DOCS_ASSETS, StaticFiles(directory=docs), name="docs-assets")
