"""One run, as JSON or CSV."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from ..schemas import ScenarioModel
from ..workers import simulate_csv, simulate_json
from .common import scenario_from, settings_of

router = APIRouter(prefix="/api/v1", tags=["simulate"])


@router.post("/simulate", responses={200: {"content": {"application/json": {}, "text/csv": {}}}})
async def simulate(
    request: Request,
    scenario: ScenarioModel | None = None,
    format: Literal["json", "csv"] | None = Query(None, description="csv for CSV; or Accept: text/csv"),
) -> Response:
    """Simulate a scenario: the signals of SPEC 4 (one sample per control period) and metrics."""
    sc = scenario_from(scenario, settings_of(request))
    want_csv = format == "csv" or (format is None and "text/csv" in request.headers.get("accept", ""))
    if want_csv:
        # simulation and encoding in a worker process: every core, never the event loop
        text: str = await request.app.state.procs.run(simulate_csv, sc)
        return Response(text, media_type="text/csv",
                        headers={"content-disposition": 'attachment; filename="run.csv"'})
    body: bytes = await request.app.state.procs.run(simulate_json, sc)
    return Response(body, media_type="application/json")
