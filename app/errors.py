"""Every bad input becomes a 4xx that names the field; nothing becomes a 500."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from flexarm_core import ScenarioError

log = logging.getLogger("flexarm")


def field_path(loc: tuple[Any, ...] | list[Any]) -> str:
    """('body', 'plant', 'tip_mass') -> 'plant.tip_mass'; list indices stay as numbers."""
    parts = [str(p) for p in loc if p not in ("body", "query", "path")]
    # pydantic puts the union member / type name last for some errors: drop function-like tags
    parts = [p for p in parts if not p.startswith(("function-", "json-or-python"))]
    return ".".join(parts) or "body"


def validation_payload(errors: Sequence[Any]) -> dict[str, Any]:
    items = []
    for e in errors[:20]:
        path = field_path(e.get("loc", ()))
        msg = e.get("msg", "invalid")
        if e.get("type") == "extra_forbidden":
            msg = "unknown field"
        elif e.get("type") == "json_invalid":
            path = "body"
            msg = f"malformed JSON: {e.get('ctx', {}).get('error', msg)}"
        items.append({"field": path, "message": msg})
    first = items[0] if items else {"field": "body", "message": "invalid"}
    return {"detail": f"{first['field']}: {first['message']}", "field": first["field"],
            "errors": items}


def scenario_error_payload(e: ScenarioError, prefix: str = "") -> dict[str, Any]:
    path = f"{prefix}{e.field}"
    return {"detail": f"{path}: {e.message}", "field": path,
            "errors": [{"field": path, "message": e.message}]}


def install(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        payload = validation_payload(list(exc.errors()))
        status = 400 if payload["errors"] and payload["errors"][0]["field"] == "body" and \
            "malformed" in payload["errors"][0]["message"] else 422
        return JSONResponse(payload, status_code=status)

    @app.exception_handler(ScenarioError)
    async def _scenario(_: Request, exc: ScenarioError) -> JSONResponse:
        return JSONResponse(scenario_error_payload(exc), status_code=422)

    @app.exception_handler(ArithmeticError)
    @app.exception_handler(np.linalg.LinAlgError)
    async def _numeric(_: Request, exc: Exception) -> JSONResponse:
        # the bounds keep the physics sane, but a combination of extremes can still leave the
        # design numerically degenerate: that is the input's doing, so a 422, not a 500
        log.warning("numerically degenerate scenario: %r", exc)
        return JSONResponse({"detail": f"scenario: numerically degenerate ({type(exc).__name__}: "
                             f"{exc})", "field": "scenario"}, status_code=422)

    @app.exception_handler(RecursionError)
    async def _recursion(_: Request, exc: RecursionError) -> JSONResponse:
        return JSONResponse({"detail": "body: JSON nested too deeply", "field": "body"},
                            status_code=400)
