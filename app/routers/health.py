"""Liveness."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from flexarm_core import __version__

from ..deps import JobsDep, ViewerDep
from ..schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz(request: Request, jobs: JobsDep, viewer: ViewerDep) -> dict[str, Any]:
    return {"status": "ok", "version": __version__,
            "viewer": viewer.stats() if viewer is not None else {},
            "jobs": jobs.running(), "streams": request.app.state.streams,
            "requests": request.app.state.gate.in_flight(),
            "answers_bytes": request.app.state.answers.used}
