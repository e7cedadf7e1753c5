"""Every bad input becomes a 4xx that names the field; nothing becomes a 500.

One envelope for every error answer, ``{"detail": str, "field": str | null, "errors": [...]}``,
built here only, and documented in the OpenAPI for every status a route can answer with
(``responses(...)``). ``field`` is the path as a user wrote it (``plant.tip_mass``,
``sweep.plant.tip_mass.0``, ``Host``, ``body``); it is null only where no input is at fault
(the server is busy, a job is in the wrong state), and then ``detail`` says why.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from flexarm_core import ScenarioError

from .limits import ClientLimitError

log = logging.getLogger("flexarm")

__all__ = ["ApiError", "ErrorBody", "error_response", "field_path", "install", "responses",
           "scenario_error_payload", "validation_payload"]


class ErrorItem(BaseModel):
    field: str | None = Field(description="the offending path, as written in the request")
    message: str


class ErrorBody(BaseModel):
    """The body of every error answer."""

    detail: str = Field(description="what is wrong, starting with the field it names")
    field: str | None = Field(description="the offending input (null: none is; detail says why)")
    errors: list[ErrorItem] | None = Field(None, description="every problem found (at most 20)")


_WHAT = {
    400: "Malformed request: JSON that does not parse or nests too deeply, a Host this server "
         "does not answer to, a bad tab id",
    401: "No instructor token given (Authorization: Bearer <FLEXARM_INSTRUCTOR_TOKEN>)",
    403: "The instructor token is wrong, or the class list is not enabled on this server",
    404: "No such resource (finished batch jobs expire)",
    409: "The resource is not in a state that allows this (e.g. CSV of an unfinished job)",
    413: "Request body larger than the server's FLEXARM_MAX_BODY_BYTES",
    422: "A field is out of range, of the wrong type or unknown; `field` names it",
    429: "This client holds its share of the server already (see Retry-After)",
    503: "The server is busy or shutting down (see Retry-After)",
}


def responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses=`` for the error statuses a route can answer with."""
    return {s: {"model": ErrorBody, "description": _WHAT[s]} for s in statuses}


class ApiError(Exception):
    """An error answer: status, detail, the field at fault (None: say why in detail)."""

    def __init__(self, status: int, detail: str, field: str | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.field = field
        self.headers = headers


def error_response(status: int, detail: str, field: str | None,
                   errors: Iterable[dict[str, Any]] | None = None,
                   headers: Mapping[str, str] | None = None) -> JSONResponse:
    body: dict[str, Any] = {"detail": detail, "field": field}
    body["errors"] = list(errors) if errors is not None else [{"field": field, "message": detail}]
    return JSONResponse(body, status_code=status, headers=dict(headers) if headers else None)


# pydantic appends the member of a union (``float``, ``int``, ...) or a validator's tag to the
# location of some errors: they are not part of the path the user wrote
_TYPE_TAGS = frozenset({"float", "int", "bool", "str", "list", "dict", "none", "json-or-python"})


def field_path(loc: tuple[Any, ...] | list[Any]) -> str:
    """('body', 'sweep', 'plant.tip_mass', 0, 'float') -> 'sweep.plant.tip_mass.0'."""
    parts: list[str] = []
    for i, p in enumerate(loc):
        if i == 0 and p in ("body", "query", "path", "header"):
            continue
        s = str(p)
        if isinstance(p, str) and (s in _TYPE_TAGS or "[" in s or s.startswith("function-")):
            continue
        parts.append(s)
    return ".".join(parts) or "body"


def validation_payload(errors: Sequence[Any]) -> dict[str, Any]:
    items = []
    for e in errors[:20]:
        loc = e.get("loc", ())
        path = field_path(loc)
        msg = e.get("msg", "invalid")
        if e.get("type") == "extra_forbidden":
            msg = "unknown field"
        elif e.get("type") == "json_invalid":
            path = "body"
            msg = f"malformed JSON: {e.get('ctx', {}).get('error', msg)}"
        elif e.get("type") == "missing" and path == "body":
            msg = "a JSON body is required"
        items.append({"field": path, "message": msg})
    # one error per distinct path: a value failing every member of a union reports once
    unique: list[dict[str, Any]] = []
    for item in items:
        if all(u["field"] != item["field"] for u in unique):
            unique.append(item)
    first = unique[0] if unique else {"field": "body", "message": "invalid"}
    return {"detail": f"{first['field']}: {first['message']}", "field": first["field"],
            "errors": unique}


def scenario_error_payload(e: ScenarioError, prefix: str = "") -> dict[str, Any]:
    path = f"{prefix}{e.field}"
    return {"detail": f"{path}: {e.message}", "field": path,
            "errors": [{"field": path, "message": e.message}]}


_ROUTING = {404: ("path", "no such route"), 405: ("method", "method not allowed on this route")}


def install(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        payload = validation_payload(list(exc.errors()))
        malformed = payload["field"] == "body" and "malformed" in payload["errors"][0]["message"]
        return error_response(400 if malformed else 422, payload["detail"], payload["field"],
                              payload["errors"])

    @app.exception_handler(ScenarioError)
    async def _scenario(_: Request, exc: ScenarioError) -> JSONResponse:
        p = scenario_error_payload(exc)
        return error_response(422, p["detail"], p["field"], p["errors"])

    @app.exception_handler(ApiError)
    async def _api(_: Request, exc: ApiError) -> JSONResponse:
        return error_response(exc.status, exc.detail, exc.field, headers=exc.headers)

    @app.exception_handler(ClientLimitError)
    async def _client_limit(_: Request, exc: ClientLimitError) -> JSONResponse:
        return error_response(429, exc.detail, exc.field, headers={"retry-after": "5"})

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        field, reason = _ROUTING.get(exc.status_code, (None, ""))
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        if field is not None and detail in ("Not Found", "Method Not Allowed"):
            detail = f"{field}: {reason}"
        return error_response(exc.status_code, detail, field, headers=exc.headers)

    @app.exception_handler(ArithmeticError)
    @app.exception_handler(np.linalg.LinAlgError)
    async def _numeric(_: Request, exc: Exception) -> JSONResponse:
        # the bounds keep the physics sane, but a combination of extremes can still leave the
        # design numerically degenerate: that is the input's doing, so a 422, not a 500
        log.warning("numerically degenerate scenario: %r", exc)
        return error_response(422, f"scenario: numerically degenerate ({type(exc).__name__}: "
                              f"{exc})", "scenario")

    @app.exception_handler(RecursionError)
    async def _recursion(_: Request, exc: RecursionError) -> JSONResponse:
        return error_response(400, "body: JSON nested too deeply", "body")
