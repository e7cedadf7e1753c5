"""Batch jobs: grid and zip sweeps, progress, results, CSV, cancel, limits."""

import csv
import io
import time

import pytest

from flexarm_core import Scenario, simulate
from tests.support.waiting import wait_until


def wait_done(client, jid, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = client.get(f"/api/v1/batch/{jid}").json()
        if s["status"] != "running":
            return s
        time.sleep(0.05)
    raise AssertionError("job did not finish")


def test_grid_3_by_2_gives_6_rows(client):
    masses, poles = [0.03, 0.06, 0.09], [10.0, 12.0]
    r = client.post(
        "/api/v1/batch", json={"sweep": {"plant.tip_mass": masses, "controller.outer_pole": poles}}
    )
    assert r.status_code == 202 and r.json()["total"] == 6
    s = wait_done(client, r.json()["id"])
    assert s["status"] == "done" and s["done"] == s["total"] == 6
    rows = s["results"]
    assert [(row["params"]["plant.tip_mass"], row["params"]["controller.outer_pole"]) for row in rows] == [
        (m, a) for m in masses for a in poles
    ]
    # each row's metrics are those of the same run done alone
    sc = Scenario().replace(**{"plant.tip_mass": 0.06, "controller.outer_pole": 12.0})
    assert rows[3]["metrics"] == simulate(sc).metrics


def test_zip_and_list_paths(client):
    r = client.post(
        "/api/v1/batch",
        json={
            "mode": "zip",
            "base": {"duration": 2.0},
            "sweep": {
                "reference.moves.0.to": [0.5, 1.0, -1.0],
                "controller.anti_windup": [False, True, False],
            },
        },
    )
    s = wait_done(client, r.json()["id"])
    assert s["total"] == 3 and [row["params"]["reference.moves.0.to"] for row in s["results"]] == [
        0.5,
        1.0,
        -1.0,
    ]
    c = client.get(f"/api/v1/batch/{r.json()['id']}?format=csv")
    table = list(csv.DictReader(io.StringIO(c.text)))
    assert len(table) == 3 and float(table[2]["reference.moves.0.to"]) == -1.0
    assert float(table[0]["max_abs_error"]) == pytest.approx(s["results"][0]["metrics"]["max_abs_error"])


def test_progress_and_cancel(client):
    r = client.post(
        "/api/v1/batch",
        json={
            "base": {"duration": 40.0},
            "sweep": {"plant.tip_mass": [0.01 + i * 1e-5 for i in range(10000)]},
        },
    )
    jid = r.json()["id"]
    wait_until(lambda: client.get(f"/api/v1/batch/{jid}").json()["done"] > 0, 120, "the job under way")
    mid = client.get(f"/api/v1/batch/{jid}").json()
    assert mid["status"] == "running" and mid["total"] == 10000
    d = client.delete(f"/api/v1/batch/{jid}").json()
    assert d["status"] == "cancelled"
    after = client.get(f"/api/v1/batch/{jid}").json()
    assert after["status"] == "cancelled" and after["done"] < after["total"]
    assert "results" not in after or after["results"] is None
    time.sleep(0.2)  # an absence check: no run lands after the cancel
    assert client.get(f"/api/v1/batch/{jid}").json()["done"] == after["done"]  # really stopped


def test_unknown_job_is_404(client):
    r = client.get("/api/v1/batch/nope")
    assert r.status_code == 404 and "nope" in r.json()["detail"]
    assert client.delete("/api/v1/batch/nope").status_code == 404


def test_too_many_running_jobs_is_429(client):
    body = {"base": {"duration": 40.0}, "sweep": {"plant.tip_mass": [0.01 + i * 1e-5 for i in range(10000)]}}
    ids = []
    try:
        # three different sweeps (identical ones would share one job: app/sweepcache.py)
        for k in range(2):
            r = client.post("/api/v1/batch", json={**body, "base": {"duration": 40.0 - k}})
            assert r.status_code == 202
            ids.append(r.json()["id"])
        r = client.post("/api/v1/batch", json={**body, "base": {"duration": 37.0}})
        assert r.status_code == 429 and r.headers["retry-after"]
    finally:
        for jid in ids:
            client.delete(f"/api/v1/batch/{jid}")
