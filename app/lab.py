"""The lab's state on the app: the exercises, the hand-ins' database and the hand-in limit,
opened at start-up (migrations run then) and closed at shutdown."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from .db import SubmissionStore
from .exercises import Catalog, load_catalog
from .handin_rate import HandinRate
from .settings import Settings

log = logging.getLogger("flexarm.lab")


@dataclass(frozen=True)
class Lab:
    """What the exercise and submission routers work with."""

    catalog: Catalog
    store: SubmissionStore
    rate: HandinRate

    def close(self) -> None:
        self.store.close()


def open_lab(settings: Settings) -> Lab:
    catalog = load_catalog([settings.exercises_dir])
    log.info("exercises: %d loaded, %d not (GET /api/v1/exercises/report)",
             len(catalog.exercises), len(catalog.problems))
    store = SubmissionStore(settings.db_url(), settings.max_submissions)
    return Lab(catalog, store, HandinRate(settings.submission_rate, settings.submission_window))


class FieldError(Exception):
    """A 4xx in the `{detail, field}` envelope of app/errors.py."""

    def __init__(self, status: int, field: str | None, message: str,
                 headers: dict[str, str] | None = None) -> None:
        self.status = status
        self.field = field
        self.message = message
        self.headers = headers
        super().__init__(message)


def install(app: FastAPI) -> None:
    """Register the lab's routers and its error envelope (the state is opened in the lifespan)."""
    from .routers import exercises, instructor, submissions

    @app.exception_handler(FieldError)
    async def _field_error(_: Request, exc: FieldError) -> JSONResponse:
        detail = f"{exc.field}: {exc.message}" if exc.field else exc.message
        return JSONResponse({"detail": detail, "field": exc.field}, status_code=exc.status,
                            headers=exc.headers)

    for r in (exercises.router, submissions.router, instructor.router):
        app.include_router(r)
