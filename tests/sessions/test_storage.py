"""The storage suite, run against an SQLite file and a real PostgreSQL server alike:
migrations (from empty; an upgrade from the first revision with data kept), the store, and a
class of 30 handing in at once through the real app, kept across a server restart."""

from __future__ import annotations

import threading
from datetime import UTC, datetime
from typing import Any

import httpx
import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext

from app.db import SubmissionStore, current_revision, head_revision, make_engine, upgrade
from app.db.migrate import downgrade
from app.db.models import Base
from app.db.store import NewSubmission
from app.exercises import load_catalog
from tests.support.servers import live_server

TOKEN = "instructor-secret-1"


def test_migrate_from_empty_matches_the_models(db_url: str) -> None:
    engine = make_engine(db_url)
    assert current_revision(engine) is None
    upgrade(engine)
    assert current_revision(engine) == head_revision() == "0002"
    with engine.connect() as conn:
        # the migrations build exactly the tables the models describe (no drift)
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
    upgrade(engine)  # idempotent: a restart runs it again
    assert current_revision(engine) == "0002"
    engine.dispose()


def test_upgrade_from_first_revision_keeps_the_data(db_url: str) -> None:
    engine = make_engine(db_url)
    upgrade(engine, "0001")
    when = datetime(2026, 12, 1, 10, 30, tzinfo=UTC)
    with engine.begin() as conn:
        conn.execute(sa.text(
            "INSERT INTO submissions (exercise, student, scenario, metrics, checks, passed, created_at)"
            " VALUES (:e, :s, :sc, :m, :c, :p, :t)"),
            [{"e": "paper_figures", "s": f"old {i}", "sc": '{"duration": 3.0}',
              "m": '{"overshoot": 1.5}', "c": "[]", "p": i % 2 == 0, "t": when} for i in range(3)])
    with engine.connect() as conn:
        cols = {c["name"] for c in sa.inspect(conn).get_columns("submissions")}
        assert "student_key" not in cols
    upgrade(engine)
    assert current_revision(engine) == "0002"
    store = SubmissionStore(db_url)
    rows = store.list()
    assert [r["student"] for r in rows] == ["old 0", "old 1", "old 2"]
    assert [r["passed"] for r in rows] == [True, False, True]
    assert rows[0]["metrics"] == {"overshoot": 1.5} and rows[0]["scenario"] == {"duration": 3.0}
    assert rows[0]["created_at"] == when.isoformat()
    assert store.list(student_key="x" * 20) == []  # old rows have no key: nobody's "own"
    # the new revision's table works on the upgraded database
    assert store.set_closed("paper_figures", True)["closed"] is True
    # and down again: the rows survive a round trip through 0001
    store.close()
    downgrade(engine, "0001")
    with engine.connect() as conn:
        assert conn.execute(sa.text("SELECT count(*) FROM submissions")).scalar() == 3
    upgrade(engine)
    engine.dispose()


def _new(student: str, key: str = "k" * 20, exercise: str = "paper_figures",
         passed: bool = True) -> NewSubmission:
    return NewSubmission(exercise, student, key, {"controller": {"outer_pole": 12.0}},
                         {"overshoot": 0.5, "stable": True, "settling_time": None},
                         [{"metric": "overshoot", "value": 0.5, "passed": True}], passed)


def test_store_roundtrip_paging_keys_sessions_clear(db_url: str) -> None:
    store = SubmissionStore(db_url, max_rows=5)
    a = store.add(_new("Ann <b>", key="a" * 20))
    b = store.add(_new("Bob", key="b" * 20, exercise="windup", passed=False))
    c = store.add(_new("Ann <b>", key="a" * 20, exercise="windup"))
    assert a["id"] < b["id"] < c["id"]
    assert a["student"] == "Ann <b>" and a["metrics"]["settling_time"] is None
    assert [r["id"] for r in store.list()] == [a["id"], b["id"], c["id"]]
    assert [r["id"] for r in store.list(after=a["id"])] == [b["id"], c["id"]]
    assert [r["id"] for r in store.list("windup")] == [b["id"], c["id"]]
    assert [r["id"] for r in store.list(student_key="a" * 20)] == [a["id"], c["id"]]
    assert [r["id"] for r in store.list("windup", student_key="a" * 20)] == [c["id"]]
    assert store.list(limit=1)[0]["id"] == a["id"]
    assert store.count() == 3 and store.count("windup") == 2
    # the key is stored hashed, never in clear
    with store.engine.connect() as conn:
        keys = conn.execute(sa.text("SELECT student_key FROM submissions")).scalars().all()
    assert all(k and len(k) == 64 and "a" * 20 not in k for k in keys)
    # closing refuses further hand-ins to that exercise only; reopening accepts them again
    store.set_closed("windup", True)
    assert set(store.closed_exercises()) == {"windup"}
    try:
        store.add(_new("Cy", exercise="windup"))
        raise AssertionError("a closed exercise took a hand-in")
    except Exception as e:
        assert type(e).__name__ == "SessionClosedError"
    store.add(_new("Cy"))
    store.set_closed("windup", False)
    assert store.closed_exercises() == {}
    store.add(_new("Dee", exercise="windup"))
    # bounded: the sixth row is refused
    try:
        store.add(_new("Eve"))
        raise AssertionError("stored past max_rows")
    except Exception as e:
        assert type(e).__name__ == "StorageFullError"
    assert store.clear("windup") == 3
    assert [r["student"] for r in store.list()] == ["Ann <b>", "Cy"]
    assert store.clear(None) == 2 and store.count() == 0
    store.close()


def _class_of_30(url: str, exercise: dict[str, Any]) -> list[httpx.Response]:
    """30 students hand in at the same moment (a barrier releases the threads together)."""
    barrier = threading.Barrier(30)
    out: list[httpx.Response | None] = [None] * 30

    def student(i: int) -> None:
        sc = exercise["base"]
        sc = {**sc, "controller": {**sc["controller"], "outer_pole": 6.0 + 0.25 * i}}
        with httpx.Client(base_url=url, timeout=120) as c:
            barrier.wait(timeout=60)
            out[i] = c.post("/api/v1/submissions",
                            json={"exercise": exercise["id"], "student": f"student {i:02d}",
                                  "scenario": sc})

    threads = [threading.Thread(target=student, args=(i,)) for i in range(30)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert all(r is not None for r in out)
    return [r for r in out if r is not None]


def test_thirty_students_at_once_none_lost_and_kept_across_restart(db_url: str) -> None:
    settings = {"database_url": db_url, "instructor_token": TOKEN, "submission_rate": 1000}
    auth = {"Authorization": f"Bearer {TOKEN}"}
    with live_server(**settings) as srv:
        ex = httpx.get(f"{srv.url}/api/v1/exercises").json()[0]
        assert ex["id"] == "paper_figures"
        responses = _class_of_30(srv.url, ex)
        assert [r.status_code for r in responses] == [201] * 30, [r.text for r in responses][:3]
        ids = [r.json()["id"] for r in responses]
        assert len(set(ids)) == 30
        # graded on the server: a = 6 + 0.25 i passes only from a ~ 11.8 to ~ 13 (i = 23..27)
        passed = {r.json()["student"] for r in responses if r.json()["passed"]}
        assert passed and passed < {f"student {i:02d}" for i in range(30)}
        before = httpx.get(f"{srv.url}/api/v1/submissions", headers=auth).json()
    assert len(before) == 30
    assert {r["student"] for r in before} == {f"student {i:02d}" for i in range(30)}
    with live_server(**settings) as srv:  # a new process-equivalent: new app, engine, pool
        after = httpx.get(f"{srv.url}/api/v1/submissions", headers=auth).json()
    assert after == before


def test_independent_grading_matches_the_catalogue(db_url: str) -> None:
    # the server's pass/fail for the paper's a = 12 equals the criteria applied by hand
    from app.exercises import check
    from flexarm_core import simulate

    ex = load_catalog().exercises["paper_figures"]
    sc = ex.base.replace(**{"controller.outer_pole": 12.0})
    m = simulate(sc).metrics
    by_hand = (m["max_abs_error"] <= 2.5e-4 and m["overshoot"] <= 0.05 and m["peak_voltage"] <= 0.75
               and m["saturated_fraction"] == 0 and m["stable"] is True)
    assert by_hand
    assert all(c["passed"] for c in check(ex.criteria, m)) == by_hand
    store = SubmissionStore(db_url)
    row = store.add(NewSubmission(ex.id, "x", "k" * 20, sc.to_dict(), m, check(ex.criteria, m), by_hand))
    assert store.list()[0]["metrics"] == m == row["metrics"]
    store.close()
