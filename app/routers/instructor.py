"""/instructor: the class view, served only when FLEXARM_INSTRUCTOR_TOKEN is set."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, Response

from .common import settings_of
from .frontend import static_dir

router = APIRouter(include_in_schema=False)


@router.get("/instructor")
async def instructor(request: Request) -> Response:
    if settings_of(request).instructor_token is None:
        raise HTTPException(404, detail="Not Found")
    page = static_dir() / "instructor.html"
    if not page.is_file():
        return HTMLResponse("<h1>flexarm</h1><p>The instructor page is not built: run "
                            "<code>cd frontend && npm ci && npm run build</code>.</p>",
                            status_code=503)
    return FileResponse(page, headers={"cache-control": "no-cache"})
