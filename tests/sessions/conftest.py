"""The storage suite runs against both databases: an SQLite file and a real PostgreSQL server
started here (tests/sessions/pg.py). Under CI=true a missing PostgreSQL fails the tests."""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from . import pg

_counter = itertools.count()


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


@pytest.fixture(scope="session")
def pg_server() -> Iterator[pg.PgServer]:
    why = pg.available()
    if why:
        if in_ci():
            pytest.fail(f"{why} (CI=true: the PostgreSQL tests must run)", pytrace=False)
        pytest.skip(why)
    with pg.postgres_server() as srv:
        yield srv


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: Any, tmp_path: Path) -> str:
    """A fresh, empty database of each kind."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'lab.sqlite3'}"
    srv: pg.PgServer = request.getfixturevalue("pg_server")
    return srv.create_database(f"flexarm_test_{os.getpid()}_{next(_counter)}")
