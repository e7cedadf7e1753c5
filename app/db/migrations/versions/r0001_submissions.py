"""Hand-ins: one row per submission, graded by the server.

Revision ID: 0001
Revises:
Create Date: 2026-12-15
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "submissions",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("exercise", sa.String(64), nullable=False),
        sa.Column("student", sa.String(80), nullable=False),
        sa.Column("scenario", sa.JSON(), nullable=False),
        sa.Column("metrics", sa.JSON(), nullable=False),
        sa.Column("checks", sa.JSON(), nullable=False),
        sa.Column("passed", sa.Boolean(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_index("ix_submissions_exercise", "submissions", ["exercise"])


def downgrade() -> None:
    op.drop_index("ix_submissions_exercise", table_name="submissions")
    op.drop_table("submissions")
