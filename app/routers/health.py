"""Liveness."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from flexarm_core import __version__

from ..schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz(request: Request) -> dict[str, Any]:
    st = request.app.state
    viewer = st.viewer.stats() if getattr(st, "viewer", None) is not None else {}
    return {"status": "ok", "version": __version__, "viewer": viewer,
            "jobs": st.jobs.running(), "streams": st.streams}
