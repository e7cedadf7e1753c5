"""Students see their own hand-ins (a hashed per-browser key); the instructor closes an
exercise to hand-ins (exercise_sessions).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-15
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # rows handed in before this revision keep a NULL key: the instructor still sees them
    with op.batch_alter_table("submissions") as batch:
        batch.add_column(sa.Column("student_key", sa.String(64), nullable=True))
        batch.create_index("ix_submissions_student_key", ["student_key"])
    op.create_table(
        "exercise_sessions",
        sa.Column("exercise", sa.String(64), primary_key=True),
        sa.Column("closed_at", sa.DateTime(timezone=True), nullable=True),
    )


def downgrade() -> None:
    op.drop_table("exercise_sessions")
    with op.batch_alter_table("submissions") as batch:
        batch.drop_index("ix_submissions_student_key")
        batch.drop_column("student_key")
