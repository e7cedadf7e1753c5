"""Controller design and loop analysis."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import Response

from flexarm_core import loop_analysis

from ..payloads import analysis_payload, design_payload, dumps, plant_payload
from ..schemas import AnalysisResponse, ScenarioModel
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


@router.post("/analysis", responses={200: {"model": AnalysisResponse}})
async def analysis(request: Request, scenario: ScenarioModel | None = None) -> Response:
    """The real loop's margins, broken at the actuator (``margins.actuator``: phase margin,
    crossover, upper and lower gain margins, delay margin, min |1 + L|, stable), the closed-loop
    poles (design vs true sampled loop), Bode data of every loop in the -180 deg convention, the
    actuator loop's Nyquist curve, and the continuous per-loop margins as a labelled design
    view (``margins.design_view``); ``plant``: the true arm's clamped and free natural
    frequencies, one per mode (SPEC 8), beside the design's omega_0."""
    sc = scenario_from(scenario, settings_of(request))

    def work() -> bytes:
        return dumps({**analysis_payload(loop_analysis(sc)), "plant": plant_payload(sc)})

    return Response(await off_loop(request, work), media_type="application/json")
