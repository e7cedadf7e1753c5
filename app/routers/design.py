"""Controller design and loop analysis."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from flexarm_core import loop_analysis

from ..payloads import design_payload, dumps
from ..schemas import ScenarioModel
from .common import off_loop, scenario_from, settings_of

router = APIRouter(prefix="/api/v1", tags=["design"])


@router.post("/design")
async def design(request: Request, scenario: ScenarioModel | None = None) -> Response:
    """The GPI design of a scenario: omega0, A, B, both controllers as in the paper's (29) and
    (31) (coefficients highest power first), the feedforwards (30) and (32), the design poles,
    the true sampled-data poles, margins and the discrete controllers."""
    sc = scenario_from(scenario, settings_of(request))
    body: bytes = await off_loop(request, lambda: dumps(design_payload(sc)))
    return Response(body, media_type="application/json")


@router.post("/analysis")
async def analysis(request: Request, scenario: ScenarioModel | None = None) -> Response:
    """Closed-loop poles (design vs true sampled loop), margins and Bode data of each loop."""
    sc = scenario_from(scenario, settings_of(request))

    def work() -> bytes:
        out: dict[str, Any] = loop_analysis(sc)
        return dumps(out)

    return Response(await off_loop(request, work), media_type="application/json")
