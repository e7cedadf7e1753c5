"""The exercises of a graded lab (SPEC 11) and the report of the files that did not load."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, Request

from ..errors import responses
from ..lab import Lab
from .common import off_loop

router = APIRouter(prefix="/api/v1", tags=["lab"], responses=responses(401, 403, 404, 409, 413, 429, 503))


def lab_of(request: Request) -> Lab:
    lab: Lab = request.app.state.lab
    return lab


@router.get("/exercises")
async def exercises(request: Request) -> list[dict[str, Any]]:
    """Every exercise: id, title, goal, base scenario, the `free` field paths a student may
    change and the pass `criteria` ({metric, op, value}); `closed` when the instructor has
    closed it to hand-ins."""
    lab = lab_of(request)
    closed = await off_loop(request, lab.store.closed_exercises)
    return [{**ex.to_dict(), "closed": ex.id in closed} for ex in lab.catalog.exercises.values()]


@router.get("/exercises/report")
async def report(request: Request) -> dict[str, Any]:
    """Which exercise files loaded (id -> file) and which did not, with the field at fault."""
    cat = lab_of(request).catalog
    return {"loaded": {ex.id: ex.source for ex in cat.exercises.values()},
            "problems": [p.to_dict() for p in cat.problems]}


@router.get("/exercises/{exercise_id}")
async def exercise(request: Request, exercise_id: str) -> dict[str, Any]:
    lab = lab_of(request)
    ex = lab.catalog.get(exercise_id)
    if ex is None:
        raise HTTPException(404, detail=f"exercise: no exercise {exercise_id[:64]!r}")
    closed = await off_loop(request, lab.store.closed_exercises)
    return {**ex.to_dict(), "closed": ex.id in closed}
