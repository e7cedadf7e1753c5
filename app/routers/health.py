"""Liveness and readiness: /healthz answers from the first moment; ``status`` is "starting" while
the simulation kernels compile (app/startup.py), then "ok" ("failed" if they could not build)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from flexarm_core import __version__

from ..deps import JobsDep, ViewerDep
from ..schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, response_model_exclude_none=True)
async def healthz(request: Request, jobs: JobsDep, viewer: ViewerDep) -> dict[str, Any]:
    st = request.app.state
    startup = st.startup
    return {"status": startup.status, "detail": startup.detail, "startup_seconds": startup.seconds,
            "version": __version__, "viewer": viewer.stats() if viewer is not None else {},
            "jobs": jobs.running(), "streams": st.streams, "requests": st.gate.in_flight(),
            "answers_bytes": st.answers.used}
