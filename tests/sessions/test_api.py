"""The hand-in API through the real app: auth (401/403), bad input named by field, closed
exercises, clearing, CSV, a student's own list, the rate limit per client."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.support.servers import live_server

TOKEN = "instructor-secret-1"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def lab(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'lab.sqlite3'}",
                        instructor_token=TOKEN, submission_rate=1000)
    with TestClient(create_app(settings, with_viewer=False), base_url="http://127.0.0.1") as c:
        yield c


def exercise(c: TestClient, ex_id: str = "paper_figures") -> dict[str, Any]:
    return next(e for e in c.get("/api/v1/exercises").json() if e["id"] == ex_id)


def hand_in(c: TestClient, student: str = "Ann", outer: float = 12.0, **extra: Any) -> httpx.Response:
    ex = exercise(c)
    sc = ex["base"]
    sc["controller"]["outer_pole"] = outer
    return c.post("/api/v1/submissions", json={"exercise": ex["id"], "student": student,
                                                "scenario": sc, **extra})


def test_exercises_listing_is_spec_11(lab: TestClient) -> None:
    exs = lab.get("/api/v1/exercises").json()
    assert [e["id"] for e in exs][:2] == ["paper_figures", "heavy_payload"]
    for e in exs:
        assert {"id", "title", "goal", "base", "free", "criteria"} <= set(e)
        assert e["closed"] is False
        assert all(c["op"] in ("<=", ">=", "==") for c in e["criteria"])
    rep = lab.get("/api/v1/exercises/report").json()
    assert rep["problems"] == [] and rep["loaded"]["windup"] == "builtin:05_windup.toml"


def test_handin_is_graded_on_the_server(lab: TestClient) -> None:
    r = hand_in(lab, outer=12.0)
    assert r.status_code == 201
    body = r.json()
    assert body["passed"] is True and body["id"] >= 1 and len(body["student_key"]) >= 16
    assert [c["metric"] for c in body["checks"]] == ["max_abs_error", "overshoot", "peak_voltage",
                                                     "saturated_fraction", "stable"]
    assert 2.0e-4 < body["metrics"]["max_abs_error"] < 2.5e-4
    r = hand_in(lab, outer=6.0)
    assert r.json()["passed"] is False
    failing = [c for c in r.json()["checks"] if not c["passed"]]
    assert [c["metric"] for c in failing] == ["max_abs_error"] and failing[0]["value"] > 4.5e-4
    # the page cannot claim a result: metrics/passed in the body are unknown fields
    r = hand_in(lab, outer=6.0, passed=True)
    assert r.status_code == 422 and r.json()["field"] == "passed"


def test_bad_handins_name_the_field(lab: TestClient) -> None:
    ex = exercise(lab)
    cases = [
        ({"student": "A" * 81}, "student"),
        ({"student": "   "}, "student"),
        ({"student": "Ann\u0000"}, "student"),
        ({"student": "x" * 100_000}, "student"),
        ({"exercise": "no_such_exercise"}, "exercise"),
        ({"scenario": {**ex["base"], "duration": 4.0}}, "scenario.duration"),
        ({"scenario": {**ex["base"], "plant": {**ex["base"]["plant"], "tip_mass": 0.05}}},
         "scenario.plant.tip_mass"),
        ({"scenario": {**ex["base"], "plant": {**ex["base"]["plant"], "tip_mass": -1.0}}},
         "scenario.plant.tip_mass"),
        ({"student_key": "short"}, "student_key"),
    ]
    for change, field in cases:
        body = {"exercise": ex["id"], "student": "Ann", "scenario": ex["base"], **change}
        r = lab.post("/api/v1/submissions", json=body)
        assert 400 <= r.status_code < 500, (change, r.status_code)
        assert r.json()["field"] == field, (change, r.json())
    auth = lab.get("/api/v1/submissions", headers=AUTH).json()
    assert auth == []  # nothing stored by a refused hand-in


def test_class_list_needs_the_token(lab: TestClient) -> None:
    hand_in(lab)
    assert lab.get("/api/v1/submissions").status_code == 401
    assert lab.get("/api/v1/submissions", headers={"Authorization": "Bearer wrong"}).status_code == 403
    assert lab.get("/api/v1/submissions", headers={"Authorization": f"Bearer {TOKEN}x"}).status_code == 403
    assert lab.get("/api/v1/submissions", headers={"Authorization": "Basic abc"}).status_code == 401
    assert lab.delete("/api/v1/submissions?all=true").status_code == 401
    assert lab.put("/api/v1/sessions/windup", json={"closed": True},
                   headers={"Authorization": "Bearer nope"}).status_code == 403
    rows = lab.get("/api/v1/submissions", headers=AUTH).json()
    assert [r["student"] for r in rows] == ["Ann"]
    assert lab.get("/api/v1/submissions?exercise=windup", headers=AUTH).json() == []


def test_without_a_token_the_instructor_view_is_off(tmp_path: Path) -> None:
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'x.sqlite3'}")
    with TestClient(create_app(settings, with_viewer=False), base_url="http://127.0.0.1") as c:
        assert c.get("/instructor").status_code == 404
        assert c.get("/api/v1/submissions").status_code == 401
        r = c.get("/api/v1/submissions", headers={"Authorization": "Bearer anything"})
        assert r.status_code == 403 and "not set" in r.json()["detail"]


def test_html_in_a_name_is_stored_verbatim_and_csv_is_formula_safe(lab: TestClient) -> None:
    name = '<img src=x onerror="alert(1)"> & <b>Bo</b>'
    assert hand_in(lab, student=name).status_code == 201
    assert hand_in(lab, student="=HYPERLINK(\"http://x\")").status_code == 201
    rows = lab.get("/api/v1/submissions", headers=AUTH).json()
    assert rows[0]["student"] == name
    r = lab.get("/api/v1/submissions?format=csv", headers=AUTH)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    table = list(csv.DictReader(io.StringIO(r.text)))
    assert [t["student"] for t in table] == [name, "'=HYPERLINK(\"http://x\")"]
    assert float(table[0]["controller.outer_pole"]) == 12.0
    assert table[0]["passed"] == "True" and "max_abs_error <= 0.00025 ->" in table[0]["checks"]


def test_close_reopen_and_clear(lab: TestClient) -> None:
    assert hand_in(lab).status_code == 201
    r = lab.put("/api/v1/sessions/paper_figures", json={"closed": True}, headers=AUTH)
    assert r.status_code == 200 and r.json()["closed"] is True
    assert exercise(lab)["closed"] is True
    r = hand_in(lab, student="Late")
    assert r.status_code == 409 and r.json()["field"] == "exercise"
    states = {s["exercise"]: s for s in lab.get("/api/v1/sessions", headers=AUTH).json()}
    assert states["paper_figures"]["closed"] and states["paper_figures"]["submissions"] == 1
    assert not states["windup"]["closed"]
    assert lab.put("/api/v1/sessions/nope", json={"closed": True}, headers=AUTH).json()["field"] == "exercise"
    lab.put("/api/v1/sessions/paper_figures", json={"closed": False}, headers=AUTH)
    assert hand_in(lab, student="Late").status_code == 201
    r = lab.delete("/api/v1/submissions", headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "exercise"
    assert lab.delete("/api/v1/submissions?exercise=paper_figures", headers=AUTH).json()["deleted"] == 2
    assert lab.get("/api/v1/submissions", headers=AUTH).json() == []


def test_students_see_only_their_own(lab: TestClient) -> None:
    a = hand_in(lab, student="Ann").json()
    b = hand_in(lab, student="Bob").json()
    assert a["student_key"] != b["student_key"]
    a2 = hand_in(lab, student="Ann", outer=6.0, student_key=a["student_key"]).json()
    assert a2["student_key"] == a["student_key"]
    mine = lab.get("/api/v1/submissions/mine", headers={"X-Student-Key": a["student_key"]}).json()
    assert [r["id"] for r in mine] == [a["id"], a2["id"]]
    assert all(r["student"] == "Ann" for r in mine)
    assert lab.get("/api/v1/submissions/mine").status_code == 401
    other = lab.get("/api/v1/submissions/mine", headers={"X-Student-Key": "z" * 24}).json()
    assert other == []


def test_rate_limit_per_client() -> None:
    # two clients: 127.0.0.1 and 127.0.0.2 (both loopback); the limit is each one's own
    import tempfile

    with tempfile.TemporaryDirectory() as d, live_server(
            database_url=f"sqlite:///{d}/rate.sqlite3", submission_rate=3,
            submission_window=3600) as srv:
        ex = httpx.get(f"{srv.url}/api/v1/exercises").json()[0]
        body = {"exercise": ex["id"], "student": "Ann", "scenario": ex["base"]}
        with httpx.Client(base_url=srv.url, timeout=60) as one:
            codes = [one.post("/api/v1/submissions", json=body).status_code for _ in range(3)]
            assert codes == [201, 201, 201]
            r = one.post("/api/v1/submissions", json=body)
            assert r.status_code == 429 and int(r.headers["retry-after"]) > 3000
            assert "at most 3 per 3600 s" in r.json()["detail"]
        other = httpx.HTTPTransport(local_address="127.0.0.2")
        with httpx.Client(base_url=srv.url, transport=other, timeout=60) as two:
            assert two.post("/api/v1/submissions", json=body).status_code == 201


def test_a_bad_exercise_file_is_reported_by_the_server_and_the_rest_load(tmp_path: Path) -> None:
    d = tmp_path / "exercises"
    d.mkdir()
    (d / "broken.toml").write_text('id = "broken"\ntitle = "x"\ngoal = "y"\nfree = ["plant.nope"]\n'
                                   '[base]\n[[criteria]]\nmetric = "overshoot"\nop = "<="\nvalue = 1\n')
    (d / "mine.toml").write_text('id = "mine"\ntitle = "Mine"\ngoal = "Go."\n'
                                 'free = ["controller.outer_pole"]\n[base]\n[[criteria]]\n'
                                 'metric = "settle_after_move"\nop = "<="\nvalue = 1.0\n')
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'x.sqlite3'}", exercises_dir=d)
    with TestClient(create_app(settings, with_viewer=False), base_url="http://127.0.0.1") as c:
        ids = [e["id"] for e in c.get("/api/v1/exercises").json()]
        assert "mine" in ids and "broken" not in ids and "windup" in ids
        rep = c.get("/api/v1/exercises/report").json()
        assert rep["problems"] == [{"path": str(d / "broken.toml"), "field": "free[0]",
                                    "message": rep["problems"][0]["message"]}]
        assert "plant.nope" in rep["problems"][0]["message"]
        # a metric the core added later (settle_after_move) is usable in criteria at once
        ex = exercise(c, "mine")
        r = c.post("/api/v1/submissions", json={"exercise": "mine", "student": "Ann",
                                                 "scenario": ex["base"]})
        assert r.status_code == 201 and r.json()["checks"][0]["metric"] == "settle_after_move"
