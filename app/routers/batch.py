"""Batch sweeps as jobs: create, poll (progress, results), cancel."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from typing import Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from flexarm_core import Scenario, ScenarioError

from ..answers import StreamedAnswer
from ..errors import ApiError, responses
from ..jobs import Job, JobLimitError, expand
from ..payloads import dumps
from ..schemas import BatchCreated, BatchRequest, BatchStatus
from ..sweepcache import sweep_key
from .common import check_size, client_of, off_loop, scenario_from, settings_of

router = APIRouter(prefix="/api/v1", tags=["batch"])
ROWS_PER_PIECE = 2000
CANCEL_WAIT = 5.0  # DELETE answers once the job stopped (well under a second), or after this


@router.post("/batch", status_code=202, response_model=BatchCreated,
             responses=responses(400, 413, 422, 429))
async def create(request: Request, body: BatchRequest) -> Any:
    """Start a sweep over any scenario field paths (``plant.tip_mass``,
    ``reference.moves.0.to``, ...): every combination (grid) or element-wise (zip)."""
    settings = settings_of(request)
    base = scenario_from(body.base, settings, prefix="base.")
    sweep = {k: list(v) for k, v in body.sweep.items()}

    # the server's size limits per swept value, named as written (sweep.duration.1), then per
    # combination when both are swept
    for key in ("duration", "sample_time"):
        for i, v in enumerate(sweep.get(key, [])):
            if isinstance(v, int | float) and not isinstance(v, bool) and v > 0:
                d, ts = (v, base.sample_time) if key == "duration" else (base.duration, v)
                try:
                    check_size(d, ts, settings)
                except ScenarioError as e:
                    raise ScenarioError(f"sweep.{key}.{i}", e.message) from None

    def check(p: dict[str, Any]) -> None:
        if "duration" in p and "sample_time" in p:
            check_size(p["duration"], p["sample_time"], settings, prefix="sweep.")

    def build() -> list[Scenario]:
        return expand(base, sweep, body.mode, settings.max_sweep_runs, check)

    # identical requests (a class opening the same sweep) share one job (app/sweepcache.py)
    jobs, shared = request.app.state.jobs, request.app.state.sweeps
    key = sweep_key(base, sweep, body.mode)
    async with shared.single(key):
        jid = shared.lookup(key)
        if jid is not None:
            old = jobs.get(jid)
            if old is not None and old.status in ("running", "done"):
                shared.hold(key, old.id)
                return {"id": old.id, "total": old.total}
            shared.forget(key)
        scenarios = await off_loop(request, build)
        try:
            job = jobs.submit(body.mode, sweep, scenarios, client=client_of(request))
        except JobLimitError as e:
            raise ApiError(429, f"jobs: {e}", None, headers={"retry-after": "5"}) from None
        shared.hold(key, job.id)
    return {"id": job.id, "total": job.total}


def _job(request: Request, job_id: str) -> Job:
    job: Job | None = request.app.state.jobs.get(job_id)
    if job is None:
        raise ApiError(404, f"id: no batch job {job_id[:64]!r} (finished jobs expire after "
                       f"{settings_of(request).job_ttl:g} s)", "id")
    return job


def _json_pieces(job: Job) -> Iterator[bytes]:
    """The status with its results, a few thousand rows per piece."""
    head = dumps(job.status_dict(with_results=False))
    if job.status != "done":
        yield head
        return
    yield head[:-1] + b',"results":['
    for start in range(0, job.done, ROWS_PER_PIECE):
        rows = [job.row(i) for i in range(start, min(job.done, start + ROWS_PER_PIECE))]
        yield (b"," if start else b"") + dumps(rows)[1:-1]
    yield b"]}"


@router.get("/batch/{job_id}", response_model=BatchStatus,
            responses={200: {"content": {"text/csv": {"schema": {"type": "string"}}}},
                       **responses(400, 404, 409, 422)})
async def status(request: Request, job_id: str,
                 format: Literal["json", "csv"] | None = Query(None)) -> Response:
    """Status and progress (done/total); the results, one row of parameters and metrics per
    run, once done (``?format=csv`` for CSV)."""
    job = _job(request, job_id)
    settings = settings_of(request)
    if format == "csv" or (format is None and "text/csv" in request.headers.get("accept", "")):
        if job.status != "done":
            raise ApiError(409, f"status: the job is {job.status}; CSV needs it done", "status")
        pieces: Iterator[bytes] = (p().encode() for p in job.csv_pieces(ROWS_PER_PIECE))
        return StreamedAnswer(pieces, media_type="text/csv",
                              send_timeout=settings.http_send_timeout,
                              size_hint=job.done * 200)
    return StreamedAnswer(_json_pieces(job), media_type="application/json",
                          send_timeout=settings.http_send_timeout, size_hint=job.done * 300)


@router.delete("/batch/{job_id}", response_model=BatchStatus,
               responses=responses(400, 404, 422))
async def cancel(request: Request, job_id: str) -> Any:
    """Cancel a job: it stops within its running chunk (well under a second) and its status
    becomes ``cancelled``; the runs it finished are dropped. A finished job is left as it is."""
    held = _job(request, job_id)
    others = request.app.state.sweeps.release(job_id)
    if others:  # other requests share this job: it keeps running for them
        return {**held.status_dict(with_results=False),
                "detail": f"shared with {others} other identical request(s): it keeps running for them"}
    jobs = request.app.state.jobs
    job = jobs.cancel(job_id)
    if job is None:  # expired in between
        _job(request, job_id)
    await asyncio.get_running_loop().run_in_executor(None, jobs.wait, job, CANCEL_WAIT)
    return job.status_dict(with_results=False)
