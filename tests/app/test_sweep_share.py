"""A class opening the Analysis view at once: 30 identical robustness sweeps from one address
all get a job (none 429) and share one computation; one student's cancel does not stop it for
the others."""

import asyncio
import time

import httpx

from flexarm_core import Scenario, batch_metrics

MASSES = [round(0.01 + i * 0.005, 6) for i in range(29)]  # the page's default sweep


def sweep_body(base=None):
    return {"base": base or {"controller": {"outer_pole": 12.0}}, "sweep": {"plant.tip_mass": MASSES},
            "mode": "grid"}


def test_30_tabs_opening_the_same_sweep_at_once_all_succeed(server):
    async def go():
        async with httpx.AsyncClient(base_url=server.url, timeout=60) as c:
            return await asyncio.gather(*(c.post("/api/v1/batch", json=sweep_body()) for _ in range(30)))

    answers = asyncio.run(go())
    assert [r.status_code for r in answers] == [202] * 30  # none 429
    ids = {r.json()["id"] for r in answers}
    assert len(ids) == 1  # one computation for the class
    (jid,) = ids
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        s = httpx.get(f"{server.url}/api/v1/batch/{jid}", timeout=30).json()
        if s["status"] != "running":
            break
        time.sleep(0.05)
    assert s["status"] == "done" and s["total"] == 29
    ref = batch_metrics([Scenario().replace(**{"controller.outer_pole": 12.0, "plant.tip_mass": m})
                         for m in MASSES])
    assert [r["metrics"] for r in s["results"]] == ref
    # the same request later still reads the kept results, no new job
    again = httpx.post(f"{server.url}/api/v1/batch", json=sweep_body(), timeout=30)
    assert again.status_code == 202 and again.json()["id"] == jid
    # an explicit default is the same scenario as an omitted one
    explicit = httpx.post(f"{server.url}/api/v1/batch", timeout=30,
                          json=sweep_body({"controller": {"outer_pole": 12.0, "inner_pole": 110.0}}))
    assert explicit.json()["id"] == jid


def test_one_holders_cancel_leaves_the_shared_job_running_for_the_other(server):
    body = {"base": {"duration": 40.0}, "sweep": {"plant.tip_mass": [0.01 + i * 1e-5 for i in range(8000)]}}
    a = httpx.post(f"{server.url}/api/v1/batch", json=body, timeout=30).json()
    b = httpx.post(f"{server.url}/api/v1/batch", json=body, timeout=30).json()
    assert a["id"] == b["id"]
    jid = a["id"]
    try:
        first = httpx.delete(f"{server.url}/api/v1/batch/{jid}", timeout=30).json()
        assert first["status"] == "running" and "shared with 1" in first["detail"]
        mid = httpx.get(f"{server.url}/api/v1/batch/{jid}", timeout=30).json()
        assert mid["status"] == "running"
    finally:
        last = httpx.delete(f"{server.url}/api/v1/batch/{jid}", timeout=30).json()
    assert last["status"] == "cancelled"
    # a cancelled job is not handed to the next identical request: a fresh one starts
    c = httpx.post(f"{server.url}/api/v1/batch", json=body, timeout=30).json()
    assert c["id"] != jid
    httpx.delete(f"{server.url}/api/v1/batch/{c['id']}", timeout=30)
