"""The hand-ins' repository: every read and write of the lab's tables goes through here.

Synchronous SQLAlchemy (the routers call it on the worker pool, never on the event loop)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import Engine, delete, func, select
from sqlalchemy.orm import Session, sessionmaker

from .engine import make_engine
from .migrate import upgrade
from .models import ExerciseSession, Submission

MAX_PAGE = 5000  # rows in one listing


class SessionClosedError(Exception):
    """The instructor closed this exercise to hand-ins."""


class StorageFullError(Exception):
    """max_submissions rows are stored already."""


def hash_key(key: str) -> str:
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def _utc(dt: datetime | None) -> datetime | None:
    # SQLite hands back naive datetimes: they were written as UTC
    if dt is None:
        return None
    return dt if dt.tzinfo is not None else dt.replace(tzinfo=UTC)


def submission_dict(row: Submission) -> dict[str, Any]:
    created = _utc(row.created_at)
    assert created is not None
    return {"id": row.id, "exercise": row.exercise, "student": row.student,
            "passed": row.passed, "checks": row.checks, "metrics": row.metrics,
            "scenario": row.scenario, "created_at": created.isoformat()}


@dataclass(frozen=True)
class NewSubmission:
    """What the router hands the store once the server has graded a run."""

    exercise: str
    student: str
    student_key: str  # the plain key; stored hashed
    scenario: dict[str, Any]
    metrics: dict[str, Any]
    checks: list[dict[str, Any]]
    passed: bool


class SubmissionStore:
    """Hand-ins and the exercises' open/closed state in one database.

    Parameters
    ----------
    url : str
        SQLAlchemy URL (``sqlite:///path`` or ``postgresql://...``).
    max_rows : int
        Hand-ins kept at most; past it `add` raises StorageFullError.
    migrate : bool
        Upgrade the schema to the newest revision first (what the server does at start-up).
    """

    def __init__(self, url: str, max_rows: int = 100_000, *, migrate: bool = True) -> None:
        self.engine: Engine = make_engine(url)
        self.max_rows = max_rows
        if migrate:
            upgrade(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)

    def close(self) -> None:
        self.engine.dispose()

    def _db(self) -> Session:
        return self._sessions()

    # ------------------------------------------------------------ hand-ins

    def add(self, new: NewSubmission, now: datetime | None = None) -> dict[str, Any]:
        """Store a graded hand-in; refuses it if its exercise is closed or storage is full."""
        with self._db() as db, db.begin():
            state = db.get(ExerciseSession, new.exercise)
            if state is not None and state.closed_at is not None:
                raise SessionClosedError(new.exercise)
            if (db.scalar(select(func.count()).select_from(Submission)) or 0) >= self.max_rows:
                raise StorageFullError(str(self.max_rows))
            row = Submission(exercise=new.exercise, student=new.student,
                             student_key=hash_key(new.student_key), scenario=new.scenario,
                             metrics=new.metrics, checks=new.checks, passed=new.passed,
                             created_at=now or datetime.now(UTC))
            db.add(row)
            db.flush()
            return submission_dict(row)

    def list(self, exercise: str | None = None, *, after: int = 0, limit: int = MAX_PAGE,
             student_key: str | None = None) -> list[dict[str, Any]]:
        """Hand-ins in the order they arrived (ids above `after`), at most `limit`."""
        q = select(Submission).where(Submission.id > after)
        if exercise is not None:
            q = q.where(Submission.exercise == exercise)
        if student_key is not None:
            q = q.where(Submission.student_key == hash_key(student_key))
        q = q.order_by(Submission.id).limit(max(1, min(limit, MAX_PAGE)))
        with self._db() as db:
            return [submission_dict(r) for r in db.scalars(q)]

    def count(self, exercise: str | None = None) -> int:
        q = select(func.count()).select_from(Submission)
        if exercise is not None:
            q = q.where(Submission.exercise == exercise)
        with self._db() as db:
            return int(db.scalar(q) or 0)

    def clear(self, exercise: str | None) -> int:
        """Delete the hand-ins of one exercise (or of all when None); returns how many."""
        q = delete(Submission)
        if exercise is not None:
            q = q.where(Submission.exercise == exercise)
        with self._db() as db, db.begin():
            return int(db.execute(q).rowcount or 0)  # type: ignore[attr-defined]

    # ------------------------------------------------------------ open / closed

    def set_closed(self, exercise: str, closed: bool, now: datetime | None = None) -> dict[str, Any]:
        with self._db() as db, db.begin():
            state = db.get(ExerciseSession, exercise)
            if state is None:
                state = ExerciseSession(exercise=exercise)
                db.add(state)
            state.closed_at = (now or datetime.now(UTC)) if closed else None
            db.flush()
            return self._state_dict(exercise, state.closed_at)

    def closed_exercises(self) -> dict[str, str]:
        """exercise id -> when it was closed (ISO 8601), for the closed ones."""
        with self._db() as db:
            rows = db.scalars(select(ExerciseSession).where(ExerciseSession.closed_at.is_not(None)))
            out: dict[str, str] = {}
            for r in rows:
                at = _utc(r.closed_at)
                if at is not None:
                    out[r.exercise] = at.isoformat()
            return out

    @staticmethod
    def _state_dict(exercise: str, closed_at: datetime | None) -> dict[str, Any]:
        at = _utc(closed_at)
        return {"exercise": exercise, "closed": at is not None,
                "closed_at": at.isoformat() if at is not None else None}
