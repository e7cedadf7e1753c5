"""The tables (SQLAlchemy 2 declarative). Their history is in migrations/versions: a change
here needs a new revision there (tests/sessions/test_migrations.py compares the two)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Boolean, DateTime, Index, Integer, String
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

EXERCISE_ID_LEN = 64
STUDENT_LEN = 80
KEY_HASH_LEN = 64  # sha256 hex


class Base(DeclarativeBase):
    pass


class Submission(Base):
    """One hand-in: what the student sent, as the server re-ran and graded it."""

    __tablename__ = "submissions"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    exercise: Mapped[str] = mapped_column(String(EXERCISE_ID_LEN), nullable=False)
    student: Mapped[str] = mapped_column(String(STUDENT_LEN), nullable=False)
    # sha256 of the per-browser key handed out at the first submit: the key itself is never
    # stored, so a leaked database does not let anyone read a student's own list
    student_key: Mapped[str | None] = mapped_column(String(KEY_HASH_LEN), nullable=True)
    scenario: Mapped[dict[str, Any]] = mapped_column(JSON, nullable=False)
    metrics: Mapped[dict[str, Any]] = mapped_column(JSON, nullable=False)
    checks: Mapped[list[dict[str, Any]]] = mapped_column(JSON, nullable=False)
    passed: Mapped[bool] = mapped_column(Boolean, nullable=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), nullable=False)

    __table_args__ = (
        Index("ix_submissions_exercise", "exercise"),
        Index("ix_submissions_student_key", "student_key"),
    )


class ExerciseSession(Base):
    """The instructor's state of one exercise: closed to hand-ins since `closed_at` (or open)."""

    __tablename__ = "exercise_sessions"

    exercise: Mapped[str] = mapped_column(String(EXERCISE_ID_LEN), primary_key=True)
    closed_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
