"""The class of benchmarks/load_class.py (tests/support/classload.py) in a short, bounded form:
10 students dragging sliders for 5 s with
5 3D views open, against the real `python -m app serve` process. It asserts correctness, not
speed (the benchmark holds the latency target): no error of any kind, every frame valid and in
order, every client's last run completed under its own id, each 3D view animated by its own tab's
runs, and the server healthy and back to zero streams and bridges afterwards."""

from __future__ import annotations

import asyncio
from typing import Any

import httpx
import pytest

from tests.support.classload import run_load
from tests.support.servers import ServerProcess
from tests.support.viser_client import decode_frame
from tests.support.waiting import wait_until

pytestmark = pytest.mark.timeout(180)

CLIENTS, SECONDS, TABS = 10, 5.0, 5


def _health(url: str) -> dict[str, Any]:
    return dict(httpx.get(f"{url}/healthz", timeout=10).json())


def test_a_short_class_is_served_correctly() -> None:
    # one load generator stands in for a whole class on one address: the per-client limits
    # (FLEXARM_MAX_*_PER_CLIENT) are raised to the class, as benchmarks/load_class.py does
    size = str(max(CLIENTS, TABS) + 2)
    with ServerProcess(env={"FLEXARM_MAX_STREAMS_PER_CLIENT": size,
                            "FLEXARM_MAX_BRIDGES_PER_CLIENT": size}) as srv:
        out = asyncio.run(asyncio.wait_for(
            run_load(srv.url, clients=CLIENTS, seconds=SECONDS, interval=0.1, tabs=TABS,
                        validate=True, keep_viser_frames=2000, linger=1.5), 120))

        def settled() -> bool:
            h = _health(srv.url)
            v = h.get("viewer") or {}
            return h["streams"] == 0 and v.get("bridges", 0) == 0 and v.get("clients", 0) == 0

        wait_until(settled, 15, "streams, bridges and viser clients back to 0", step=0.2)
        health = _health(srv.url)
    streams, views = out["_streams"], out["_views"]

    assert out["errors"] == 0, out["error_samples"]
    assert health["status"] == "ok"
    # every student's last run completed, under the id that student sent (latest wins, never a
    # run of somebody else)
    for s in streams:
        assert s.st.sent >= 0.5 * SECONDS / 0.1, (s.st.tab, s.st.sent)
        assert s.st.last_done == s.st.last_sent, (s.st.tab, s.st.last_sent, s.st.last_done)
        assert s.st.last_sent.startswith(s.st.tab + "-")
        assert s.st.completed >= 1 and not s.st.errors
    runs = out["runs"]
    assert runs["completed"] + runs["superseded"] == runs["sent"]
    assert out["request_to_done_ms"]["n"] == runs["completed"] > 0  # latency is the benchmark's
    # each 3D view got its own arm, and its tab's runs played on it: the tip follows the dragged
    # tip mass, and the last run (nothing supersedes it) swings the hub. Every update is scoped to
    # this view's own client, none to another's.
    for v in views:
        assert not v.st.errors and v.st.raw, v.st.tab
        msgs = [m for raw in v.st.raw for m in decode_frame(raw)]
        owners = {m.get("owner") for m in msgs if m.get("name") == "/arm"} - {None, ""}
        assert len(owners) == 1, (v.st.tab, owners)
        assert {m.get("owner") for m in msgs} <= {None, "", *owners}
        tips = [m for m in msgs if m.get("name") == "/arm/tip" and m.get("type") == "SceneNodeUpdateMessage"]
        moves = [m for m in msgs if m.get("name") == "/arm" and m.get("type") == "SetOrientationMessage"]
        assert tips, f"{v.st.tab}: no run of its tab reached the 3D view"
        assert moves, f"{v.st.tab}: the last run did not move the arm"
    assert srv.proc.returncode is not None
    assert "Traceback" not in srv.stderr, srv.stderr[-3000:]
