"""The built dashboard (Vite output shipped in app/static) at /."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse, HTMLResponse, Response
from fastapi.staticfiles import StaticFiles


def static_dir() -> Path:
    return Path(str(resources.files("app") / "static"))


def mount(app: FastAPI) -> None:
    root = static_dir()
    router = APIRouter(include_in_schema=False)

    @router.get("/")
    async def index() -> Response:
        page = root / "index.html"
        if not page.is_file():
            return HTMLResponse(
                "<h1>flexarm</h1><p>The dashboard is not built: run <code>make run</code> "
                "(or <code>cd frontend && npm ci && npm run build</code>). The API is at "
                "<a href='/docs'>/docs</a>.</p>", status_code=503)
        return FileResponse(page, headers={"cache-control": "no-cache"})

    app.include_router(router)
    assets = root / "assets"
    if assets.is_dir():
        # StaticFiles resolves paths inside its directory only (no traversal)
        app.mount("/assets", StaticFiles(directory=assets), name="assets")
