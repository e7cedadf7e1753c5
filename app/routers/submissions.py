"""Hand-ins (SPEC 11): the server re-runs and grades a student's scenario and keeps it; the
instructor lists, exports, closes and clears; a student lists their own."""

from __future__ import annotations

import hmac
import math
import secrets
import unicodedata
from typing import Any, Literal

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from flexarm_core import Scenario, ScenarioError
from flexarm_core import simulate as run

from ..classlist import class_csv
from ..db import SessionClosedError, StorageFullError
from ..db.models import EXERCISE_ID_LEN, STUDENT_LEN
from ..db.store import MAX_PAGE, NewSubmission
from ..errors import responses
from ..exercises import check, locked_changes
from ..lab import FieldError
from ..payloads import dumps
from .common import check_limits, client_of, off_loop, settings_of
from .exercises import lab_of

router = APIRouter(prefix="/api/v1", tags=["lab"], responses=responses(401, 403, 404, 409, 413, 429, 503))
KEY_PATTERN = r"^[A-Za-z0-9_-]{16,128}$"


class SubmissionRequest(BaseModel):
    """A hand-in: which exercise, who, the scenario as the student tuned it, and the key this
    browser got at its first hand-in (omit it the first time)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    exercise: str = Field(..., max_length=EXERCISE_ID_LEN)
    student: str = Field(..., max_length=4 * STUDENT_LEN)  # the real limit is checked below
    # validated by the core (Scenario.from_dict, errors named by field): the one definition that
    # always matches the exercises' own bases (Scenario.to_dict), whatever fields the core adds
    scenario: dict[str, Any] = Field(..., description="a Scenario (SPEC 5), as for /simulate")
    student_key: str | None = Field(None, pattern=KEY_PATTERN)


class SessionState(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    closed: bool


def clean_student(name: str) -> str:
    """A name as shown in the class table: trimmed, 1 to 80 characters, no control chars."""
    s = unicodedata.normalize("NFC", name).strip()
    if not s:
        raise FieldError(422, "student", "must not be blank")
    if len(s) > STUDENT_LEN:
        raise FieldError(422, "student", f"at most {STUDENT_LEN} characters, got {len(s)}")
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in s):
        raise FieldError(422, "student", "must not contain control or format characters")
    return s


def _finite(metrics: dict[str, Any]) -> dict[str, Any]:
    # JSON columns (PostgreSQL's especially) refuse NaN: a diverged run's metrics become null
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}


@router.post("/submissions", status_code=201)
async def submit(request: Request, body: SubmissionRequest) -> Response:
    """Hand in a scenario for an exercise. The server checks that only the exercise's `free`
    fields changed, re-runs the scenario and grades it: 201 `{id, passed, checks: [{metric,
    value, passed, op, target}], metrics, student_key}`. Keep `student_key` and send it with
    the next hand-ins: `GET /api/v1/submissions/mine` lists this student's own."""
    settings = settings_of(request)
    lab = lab_of(request)
    wait = lab.rate.acquire(client_of(request))  # the peer, or the trusted proxy's client
    if wait > 0:
        raise FieldError(429, None, f"too many hand-ins from this computer: at most "
                         f"{settings.submission_rate} per {settings.submission_window:g} s; "
                         f"try again in {math.ceil(wait)} s",
                         headers={"retry-after": str(math.ceil(wait))})
    student = clean_student(body.student)
    ex = lab.catalog.get(body.exercise)
    if ex is None:
        raise FieldError(422, "exercise", f"no exercise {body.exercise!r} (GET /api/v1/exercises)")
    try:
        sc = check_limits(Scenario.from_dict(body.scenario), settings)
    except ScenarioError as e:
        raise FieldError(422, f"scenario.{e.field}", e.message) from None
    changed = locked_changes(ex, sc)
    if changed:
        path, base, got = changed[0]
        raise FieldError(422, f"scenario.{path}",
                         f"locked by exercise {ex.id!r} (free: {', '.join(ex.free)}): must stay "
                         f"{base!r}, got {got!r}")
    if ex.id in await off_loop(request, lab.store.closed_exercises):  # before spending a run
        raise FieldError(409, "exercise", f"exercise {ex.id!r} is closed to hand-ins by the "
                         "instructor")
    key = body.student_key or secrets.token_urlsafe(24)

    def grade_and_store() -> dict[str, Any]:
        metrics = _finite(run(sc).metrics)
        checks = check(ex.criteria, metrics)
        passed = all(c["passed"] for c in checks)
        row = lab.store.add(NewSubmission(ex.id, student, key, sc.to_dict(), metrics, checks,
                                          passed))
        return {**row, "student_key": key}

    try:
        out = await off_loop(request, grade_and_store)
    except SessionClosedError:
        raise FieldError(409, "exercise", f"exercise {ex.id!r} is closed to hand-ins by the "
                         "instructor") from None
    except StorageFullError:
        raise FieldError(507, None, f"the server stores at most {settings.max_submissions} "
                         "hand-ins; ask the instructor to export and clear") from None
    return Response(dumps(out), status_code=201, media_type="application/json")


def require_instructor(request: Request, authorization: str | None) -> None:
    """401 without a bearer token, 403 with a wrong one (compared in constant time)."""
    if not authorization or not authorization.lower().startswith("bearer "):
        raise FieldError(401, "authorization", "the instructor's token is needed: "
                         "Authorization: Bearer <FLEXARM_INSTRUCTOR_TOKEN>",
                         headers={"www-authenticate": "Bearer"})
    token = settings_of(request).instructor_token
    given = authorization[7:].strip().encode("utf-8")
    if token is None:
        hmac.compare_digest(given, given)
        raise FieldError(403, "authorization", "the instructor's view is disabled on this "
                         "server (FLEXARM_INSTRUCTOR_TOKEN is not set)")
    if not hmac.compare_digest(given, token.get_secret_value().encode("utf-8")):
        raise FieldError(403, "authorization", "wrong instructor token")


@router.get("/submissions")
async def class_list(
    request: Request,
    exercise: str | None = Query(None, max_length=EXERCISE_ID_LEN),
    after: int = Query(0, ge=0, description="only hand-ins with a larger id (for polling)"),
    limit: int = Query(MAX_PAGE, ge=1, le=MAX_PAGE),
    format: Literal["json", "csv"] = Query("json"),
    authorization: str | None = Header(None),
) -> Response:
    """The class's hand-ins, oldest first (instructor only): `?exercise=` one exercise,
    `?after=<id>` only newer ones, `?format=csv` a spreadsheet."""
    require_instructor(request, authorization)
    lab = lab_of(request)
    rows = await off_loop(request, lambda: lab.store.list(exercise, after=after, limit=limit))
    if format == "csv":
        name = f"flexarm-{exercise or 'class'}.csv"
        return Response(class_csv(rows), media_type="text/csv",
                        headers={"content-disposition": f'attachment; filename="{name}"'})
    return Response(dumps(rows), media_type="application/json")


@router.get("/submissions/mine")
async def mine(
    request: Request,
    exercise: str | None = Query(None, max_length=EXERCISE_ID_LEN),
    x_student_key: str | None = Header(None, pattern=KEY_PATTERN),
) -> Response:
    """A student's own hand-ins, by the key their browser got at its first hand-in
    (header `X-Student-Key`)."""
    if not x_student_key:
        raise FieldError(401, "x-student-key", "send the student key of the first hand-in")
    lab = lab_of(request)
    rows = await off_loop(request, lambda: lab.store.list(exercise, student_key=x_student_key))
    return Response(dumps(rows), media_type="application/json")


@router.delete("/submissions")
async def clear(
    request: Request,
    exercise: str | None = Query(None, max_length=EXERCISE_ID_LEN),
    all: bool = Query(False, description="clear every exercise's hand-ins"),
    authorization: str | None = Header(None),
) -> dict[str, Any]:
    """Clear hand-ins (instructor only): one exercise's, or with `?all=true` everyone's."""
    require_instructor(request, authorization)
    if exercise is None and not all:
        raise FieldError(422, "exercise", "name the exercise to clear (or all=true)")
    lab = lab_of(request)
    n = await off_loop(request, lambda: lab.store.clear(None if all else exercise))
    return {"deleted": n, "exercise": None if all else exercise}


@router.get("/sessions")
async def sessions(request: Request, authorization: str | None = Header(None)) -> list[dict[str, Any]]:
    """Each exercise's state: closed to hand-ins or open, and how many are in (instructor)."""
    require_instructor(request, authorization)
    lab = lab_of(request)

    def work() -> list[dict[str, Any]]:
        closed = lab.store.closed_exercises()
        return [{"exercise": ex_id, "title": ex.title, "closed": ex_id in closed,
                 "closed_at": closed.get(ex_id), "submissions": lab.store.count(ex_id)}
                for ex_id, ex in lab.catalog.exercises.items()]

    return await off_loop(request, work)


@router.put("/sessions/{exercise}")
async def set_session(request: Request, exercise: str, body: SessionState,
                      authorization: str | None = Header(None)) -> dict[str, Any]:
    """Close an exercise to hand-ins (`{"closed": true}`: they then get 409) or reopen it."""
    require_instructor(request, authorization)
    lab = lab_of(request)
    if lab.catalog.get(exercise) is None:
        raise FieldError(404, "exercise", f"no exercise {exercise[:64]!r}")
    return await off_loop(request, lambda: lab.store.set_closed(exercise, body.closed))
