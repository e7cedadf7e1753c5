"""Engines for the two supported databases: an SQLite file (the default) and PostgreSQL."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url


def normalise_url(url: str) -> str:
    """`postgresql://` and `postgres://` mean psycopg 3 here (SQLAlchemy's bare default is
    psycopg2, which is not installed)."""
    u = make_url(url.replace("postgres://", "postgresql://", 1) if url.startswith("postgres://")
                 else url)
    if u.drivername == "postgresql":
        u = u.set(drivername="postgresql+psycopg")
    if u.get_backend_name() not in ("sqlite", "postgresql"):
        raise ValueError(f"database_url: only sqlite and postgresql are supported, got "
                         f"{u.get_backend_name()!r}")
    return u.render_as_string(hide_password=False)


def make_engine(url: str) -> Engine:
    """An engine with the settings a class's burst of hand-ins needs."""
    url = normalise_url(url)
    u = make_url(url)
    kwargs: dict[str, Any] = {"future": True}
    if u.get_backend_name() == "sqlite":
        if u.database and u.database != ":memory:":
            Path(u.database).parent.mkdir(parents=True, exist_ok=True)
        # writers queue on SQLite's file lock: wait for it (30 s) rather than fail
        kwargs["connect_args"] = {"timeout": 30.0, "check_same_thread": False}
    else:
        kwargs["pool_pre_ping"] = True  # a restarted database server is reconnected to
        kwargs["pool_size"] = 5
        kwargs["max_overflow"] = 10
    engine = create_engine(url, **kwargs)
    if u.get_backend_name() == "sqlite":
        @event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn: Any, _: Any) -> None:
            cur = dbapi_conn.cursor()
            # WAL: readers (the instructor's poll) never block the writers (the hand-ins)
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()
    return engine
