"""The pole map: metrics over a grid of two scenario fields (SPEC 7)."""

from __future__ import annotations

import asyncio
import threading
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response

from flexarm_core import (
    METRIC_DEFINITIONS,
    METRIC_UNITS,
    MODEL_DEFLECTION_LIMIT,
    CancelToken,
    MapAxis,
    Scenario,
    ScenarioError,
    check_axis,
    check_metrics,
    map_scenarios,
    pole_map,
)

from ..errors import responses
from ..payloads import dumps, map_payload
from ..schemas import MapRequest, MapResponse, MetricCatalogue, to_scenario
from ..settings import Settings
from .common import check_limits, off_loop, settings_of

router = APIRouter(prefix="/api/v1", tags=["map"], responses=responses(404, 409, 413, 429, 503))

_CATALOGUE = {"metrics": [{"name": k, "unit": METRIC_UNITS.get(k, "-"), "definition": v}
                          for k, v in METRIC_DEFINITIONS.items()],
              "model_deflection_limit": MODEL_DEFLECTION_LIMIT}


@router.get("/metrics", response_model=MetricCatalogue)
async def metrics() -> dict[str, Any]:
    """Every metric of a run: name, unit and a one-sentence definition (the page's tooltips),
    and the bound of ``model_valid`` on |theta_m - theta_t| [rad]."""
    return _CATALOGUE

_TIMING = ("duration", "sample_time")
_running = 0
_running_lock = threading.Lock()


def _check_work(base: Scenario, x: MapAxis, y: MapAxis, settings: Settings) -> None:
    """The server's run limits in every cell, and a bound on the map's total samples."""
    if x.path in _TIMING or y.path in _TIMING:  # cells differ in their samples: look at each
        cells = map_scenarios(base, x, y)
        for name, axis in (("x", x), ("y", y)):
            if axis.path in _TIMING:
                for sc in cells:
                    try:
                        check_limits(sc, settings)
                    except ScenarioError as e:
                        part = "stop" if axis.path == "duration" else "start"
                        raise ScenarioError(f"{name}.{part}", e.message) from None
        total = sum(sc.n_samples for sc in cells)
    else:
        total = base.n_samples * x.num * y.num
    if total > settings.max_map_samples:
        raise ScenarioError("y.num", f"{x.num} x {y.num} cells, {total} samples in all; at most "
                            f"{settings.max_map_samples} on this server (fewer cells or a "
                            "shorter base.duration)")


@router.post("/map", responses={200: {"model": MapResponse}})
async def map_(request: Request, body: MapRequest) -> Response:
    """Metrics of every cell of a grid over two scenario fields (``x`` and ``y``, e.g. the
    outer and inner poles), each cell the base scenario with both fields set and run exactly as
    ``/simulate`` runs it: ``{"x", "y", "metrics": {name: [[value for x] for y]}, "stable",
    "spectral_radius"}`` (row index = y). At most 100 values per axis and 10,000 cells."""
    settings = settings_of(request)
    try:
        base = check_limits(to_scenario(body.base), settings)
    except ScenarioError as e:
        raise ScenarioError(f"base.{e.field}", e.message) from None
    x = MapAxis(**body.x.model_dump())
    y = MapAxis(**body.y.model_dump())
    check_axis(x, "x")
    check_axis(y, "y")
    check_metrics(body.metrics)

    global _running
    with _running_lock:
        busy = _running >= settings.max_running_maps
        if not busy:
            _running += 1
    if busy:  # a map holds the batch kernel for up to ~1 s: a few at once, the rest retry
        return JSONResponse({"detail": f"{settings.max_running_maps} maps are being computed; "
                             "retry in a moment", "field": None}, status_code=429,
                            headers={"retry-after": "1"})
    token = CancelToken()

    def work() -> bytes:
        _check_work(base, x, y, settings)
        return dumps(map_payload(pole_map(base, x, y, body.metrics, cancel=token)))

    try:
        task = asyncio.ensure_future(off_loop(request, work))
        while not task.done():  # a client that left (a newer map, a closed tab) stops the runs
            await asyncio.wait({task}, timeout=0.1)
            if not task.done() and await request.is_disconnected():
                token.cancel()
        return Response(task.result(), media_type="application/json")
    finally:
        with _running_lock:
            _running -= 1
