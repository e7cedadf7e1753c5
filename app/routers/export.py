"""Controller export (SPEC 10): the scenario's controller as C99 or Python source, zipped."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from flexarm_core import export_controller

from ..errors import responses
from ..schemas import ScenarioModel
from .common import off_loop, scenario_from, settings_of

router = APIRouter(prefix="/api/v1", tags=["export"], responses=responses(404, 409, 413, 429, 503))


@router.post("/export", response_class=Response,
             responses={200: {"content": {"application/zip": {}},
                              "description": "a zip of the generated sources, the scenario and a README"}})
async def export(
    request: Request,
    scenario: ScenarioModel | None = None,
    lang: Literal["c", "python"] = Query("c", description="c (C99: flexarm_controller.h/.c) or python"),
) -> Response:
    """The scenario's controller as code that returns the simulator's voltages sample for sample:
    reference generator, feedforwards, both discrete loops, compensation, saturation,
    anti-windup and computation delay as the scenario says. Call its step every sample_time."""
    sc = scenario_from(scenario, settings_of(request))
    ex = await off_loop(request, export_controller, sc, lang)
    body: bytes = await off_loop(request, ex.zip_bytes)
    return Response(body, media_type="application/zip",
                    headers={"content-disposition": f'attachment; filename="{ex.filename}"'})
