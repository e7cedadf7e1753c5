"""Batch sweeps as jobs: create, poll (progress, results), cancel."""

from __future__ import annotations

import asyncio
from typing import Any, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import JSONResponse, Response

from flexarm_core import ScenarioError

from ..jobs import JobLimitError, expand
from ..payloads import dumps
from ..schemas import BatchCreated, BatchRequest, BatchStatus, to_scenario
from .common import check_limits, off_loop, settings_of

router = APIRouter(prefix="/api/v1", tags=["batch"])


@router.post("/batch", status_code=202, response_model=BatchCreated)
async def create(request: Request, body: BatchRequest) -> Any:
    """Start a sweep over any scenario field paths (``plant.tip_mass``,
    ``reference.moves.0.to``, ...): every combination (grid) or element-wise (zip)."""
    settings = settings_of(request)
    try:
        base = check_limits(to_scenario(body.base), settings, prefix="base.")
    except ScenarioError as e:
        raise ScenarioError(e.field if e.field.startswith("base.") else f"base.{e.field}",
                            e.message) from None
    sweep = {k: list(v) for k, v in body.sweep.items()}

    def build() -> tuple[Any, Any]:
        params, scenarios = expand(base, sweep, body.mode, settings.max_sweep_runs)
        for i, s in enumerate(scenarios):
            check_limits(s, settings, prefix=f"sweep[{i}].")
        return params, scenarios

    params, scenarios = await off_loop(request, build)
    try:
        job = request.app.state.jobs.submit(body.mode, sweep, params, scenarios)
    except JobLimitError as e:
        return JSONResponse({"detail": str(e), "field": None}, status_code=429,
                            headers={"retry-after": "5"})
    return {"id": job.id, "total": job.total}


def _job(request: Request, job_id: str) -> Any:
    job = request.app.state.jobs.get(job_id)
    if job is None:
        raise HTTPException(404, detail=f"id: no batch job {job_id!r} (finished jobs expire)")
    return job


@router.get("/batch/{job_id}", response_model=BatchStatus,
            responses={200: {"content": {"application/json": {}, "text/csv": {}}}})
async def status(request: Request, job_id: str,
                 format: Literal["json", "csv"] | None = Query(None)) -> Response:
    """Status and progress (done/total); the results, one row of parameters and metrics per
    run, once done (``?format=csv`` for CSV)."""
    job = _job(request, job_id)
    if format == "csv" or (format is None and "text/csv" in request.headers.get("accept", "")):
        if job.status != "done":
            raise HTTPException(409, detail=f"status: job is {job.status}, CSV needs done")
        return Response(await off_loop(request, job.csv), media_type="text/csv")
    return Response(await off_loop(request, lambda: dumps(job.status_dict())),
                    media_type="application/json")


@router.delete("/batch/{job_id}", response_model=BatchStatus)
async def cancel(request: Request, job_id: str) -> Any:
    """Cancel a running job (its finished runs are dropped)."""
    _job(request, job_id)
    job = request.app.state.jobs.cancel(job_id)
    for _ in range(100):  # the worker stops at its next chunk (a few ms); wait a little for it
        if job.status != "running":
            break
        await asyncio.sleep(0.02)
    return job.status_dict(with_results=False)
