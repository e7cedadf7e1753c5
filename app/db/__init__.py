"""Storage of the lab's hand-ins: SQLAlchemy 2 models, the engine (SQLite file by default,
PostgreSQL by URL through psycopg 3), Alembic migrations shipped in the package and run at
start-up, and the store the routers use."""

from .engine import make_engine, normalise_url
from .migrate import current_revision, head_revision, upgrade
from .store import SessionClosedError, StorageFullError, SubmissionStore

__all__ = [
    "SessionClosedError",
    "StorageFullError",
    "SubmissionStore",
    "current_revision",
    "head_revision",
    "make_engine",
    "normalise_url",
    "upgrade",
]
