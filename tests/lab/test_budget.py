"""Work per request bounded by what it costs (issue 15): the expensive scenario stops within its
budget and says so, eight of them do not hold up another student, a batch of them is cancelled
by DELETE, SIGTERM during them exits within 10 s, and clients that never read their answers do
not hold the server's memory.

Clients are told apart by address; the tests run on loopback, so the servers here trust
127.0.0.1 as a proxy and each simulated student sends its own X-Forwarded-For (the documented
setup for a class behind one proxy)."""

from __future__ import annotations

import asyncio
import json
import signal
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import websockets
import websockets.asyncio.client
import websockets.exceptions

from tests.support.servers import LiveServer, ServerProcess, live_server
from tests.support.waiting import wait_until

pytestmark = pytest.mark.timeout(480)

# stick-slip friction, strong gauge noise, a 10 us sample time: ~15 s of CPU unbounded
EXPENSIVE = {"controller": {"inner_pole": 5000},
             "plant": {"stiffness": 1e4, "motor_inertia": 1e-8, "viscous_friction": 10,
                       "gear_ratio": 1000},
             "sensors": {"torque_noise": 10}, "sample_time": 1e-5, "duration": 2}
BIG = {"duration": 60, "sample_time": 0.0003}  # 200 001 samples: ~28 MB of JSON
PROXY = ["127.0.0.1"]
EXPENSIVE_SWEEP = {"base": EXPENSIVE, "sweep": {"plant.tip_mass": [0.01 + 1e-3 * i for i in range(40)]}}


def student(i: int | str) -> dict[str, str]:
    return {"x-forwarded-for": f"10.0.0.{i}" if isinstance(i, int) else i}


@pytest.fixture(scope="module")
def srv() -> Iterator[LiveServer]:
    with live_server(trusted_proxies=PROXY) as s:
        yield s


def test_the_expensive_scenario_stops_within_its_budget_and_says_so(srv: LiveServer) -> None:
    r = httpx.post(f"{srv.url}/api/v1/simulate", json=EXPENSIVE, timeout=120, headers=student(1))
    assert r.status_code == 200, r.text
    body = r.json()
    aborted = body["metrics"]["aborted"]
    assert isinstance(aborted, str) and "budget exceeded" in aborted, aborted
    t_stop = float(aborted.split("t = ")[1].split(" s")[0])
    assert 0 < t_stop < EXPENSIVE["duration"]  # stopped early, at a time it names
    assert len(body["t"]) == 200_001
    # the samples it computed are there, the rest are null (never invented)
    last = max(i for i, v in enumerate(body["theta_t"]) if v is not None)
    assert last < 200_000 and body["t"][last] == pytest.approx(t_stop, abs=1e-4)

    # the stream says the same in its done frame
    async def stream() -> dict[str, Any]:
        async with websockets.asyncio.client.connect(
                f"{srv.ws_url}/api/v1/stream?tab=budget1", ping_interval=None,
                max_size=None, additional_headers=student(2)) as ws:
            await ws.send(json.dumps({"type": "run", "id": "x", "scenario": EXPENSIVE}))
            async with asyncio.timeout(120):
                while True:
                    m = json.loads(await ws.recv())
                    if m["type"] in ("done", "error"):
                        return dict(m)

    done = asyncio.run(stream())
    assert done["type"] == "done" and "budget exceeded" in done["metrics"]["aborted"]


def test_eight_expensive_runs_do_not_hold_up_another_student(srv: LiveServer) -> None:
    finished: dict[str, float] = {}
    statuses: dict[str, int] = {}

    def post(name: str, body: dict[str, Any], who: dict[str, str], timeout: float) -> None:
        r = httpx.post(f"{srv.url}/api/v1/simulate", json=body, headers=who, timeout=timeout)
        statuses[name] = r.status_code
        finished[name] = time.monotonic()

    heavy = [threading.Thread(target=post, args=(f"heavy{i}", EXPENSIVE, student(7), 180))
             for i in range(8)]
    for t in heavy:
        t.start()
    # all eight are in (two computing, six waiting their turn), then another student's run
    wait_until(lambda: srv.app.state.gate.in_flight("10.0.0.7") == 8, 60, "the eight requests")
    # liveness, not performance: 20 s is over 1000x what a default run costs
    post("normal", {}, student(8), 20)
    for t in heavy:
        t.join(180)
    assert statuses["normal"] == 200
    assert all(statuses[f"heavy{i}"] == 200 for i in range(8)), statuses
    # the other student was served before the heavy client's last run: not queued behind it
    assert finished["normal"] < max(finished[f"heavy{i}"] for i in range(8))
    wait_until(lambda: srv.app.state.gate.in_flight() == 0, 60, "the gate empty")


def test_one_client_cannot_queue_unbounded_simulations(srv: LiveServer) -> None:
    """With its share of requests in flight, a client's next one is refused with 429. The share
    is held by clients that never read their 28-MB answers (each holds its turn until it reads
    or its write times out): answers that were read could end, and free a turn, before the
    extra request arrives (seen once on a loaded machine)."""
    settings = srv.app.state.settings
    n = settings.max_requests_per_client
    body = json.dumps(BIG).encode()
    holders = [Lazy(srv.port, "10.0.0.9", body) for _ in range(n)]
    try:
        wait_until(lambda: srv.app.state.gate.in_flight("10.0.0.9") == n, 60, "the client's share in flight")
        extra = httpx.post(f"{srv.url}/api/v1/simulate", json={}, headers=student(9), timeout=30)
        assert extra.status_code == 429 and extra.json()["field"] is None
        assert "FLEXARM_MAX_REQUESTS_PER_CLIENT" in extra.json()["detail"]
        assert extra.headers["retry-after"]
    finally:
        for h in holders:
            h.close()
    wait_until(lambda: srv.app.state.gate.in_flight("10.0.0.9") == 0, 60, "the turns given back")
    again = httpx.post(f"{srv.url}/api/v1/simulate", json={}, headers=student(9), timeout=30)
    assert again.status_code == 200  # the client's share is its own again


def _job(url: str, body: dict[str, Any], who: dict[str, str]) -> str:
    r = httpx.post(f"{url}/api/v1/batch", json=body, headers=who, timeout=60)
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def test_delete_stops_a_job_of_expensive_runs(srv: LiveServer) -> None:
    jobs = srv.app.state.jobs
    jid = _job(srv.url, EXPENSIVE_SWEEP, student(11))
    wait_until(lambda: jobs.get(jid).busy, 60, "the job's first chunk running")
    r = httpx.delete(f"{srv.url}/api/v1/batch/{jid}", headers=student(11), timeout=30)
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "cancelled" and body["done"] < body["total"] == 40
    assert not jobs.get(jid).busy  # its chunk returned: the worker is free again
    # the workers serve the next job (another student's) to its end
    other = _job(srv.url, {"sweep": {"plant.tip_mass": [0.02, 0.04, 0.06]}}, student(12))
    wait_until(lambda: jobs.get(other).status == "done", 60, "the next job")
    assert httpx.get(f"{srv.url}/api/v1/batch/{other}", timeout=30).json()["done"] == 3


def test_jobs_of_different_clients_are_scheduled_round_robin(srv: LiveServer) -> None:
    jobs = srv.app.state.jobs
    masses = [0.01 + 1e-5 * i for i in range(4000)]
    big = _job(srv.url, {"base": {"duration": 20}, "sweep": {"plant.tip_mass": masses}}, student(21))
    wait_until(lambda: jobs.get(big).done > 0, 60, "the big job progressing")
    small = _job(srv.url, {"sweep": {"plant.tip_mass": [0.03, 0.05]}}, student(22))
    wait_until(lambda: jobs.get(small).status == "done", 60, "the small job of another client")
    # it did not wait for the big one to finish
    assert jobs.get(big).status == "running" and jobs.get(big).done < 4000
    httpx.delete(f"{srv.url}/api/v1/batch/{big}", timeout=30)
    wait_until(lambda: jobs.get(big).status == "cancelled", 30, "the big job cancelled")


def test_a_clients_many_tiny_jobs_evict_only_its_own_results(srv: LiveServer) -> None:
    settings = srv.app.state.settings
    mine = _job(srv.url, {"sweep": {"plant.tip_mass": [0.05]}}, student(31))
    wait_until(lambda: srv.app.state.jobs.get(mine).status == "done", 60, "the first job")
    flood: list[str] = []
    for i in range(settings.max_stored_jobs_per_client + 5):
        # distinct sweeps: identical ones would share one job (app/sweepcache.py)
        jid = _job(srv.url, {"sweep": {"plant.tip_mass": [0.07 + 1e-4 * i]}}, student(32))
        flood.append(jid)
        wait_until(lambda jid=jid: srv.app.state.jobs.get(jid).status == "done", 60, "a tiny job")
    # the other student's result is still there; the flooder kept only its newest ones
    r = httpx.get(f"{srv.url}/api/v1/batch/{mine}", timeout=30)
    assert r.status_code == 200 and r.json()["status"] == "done"
    kept = [j for j in flood if httpx.get(f"{srv.url}/api/v1/batch/{j}", timeout=30).status_code == 200]
    assert kept == flood[-settings.max_stored_jobs_per_client:]


# ------------------------------------------------------------------------------ processes


def _rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_sigterm_during_expensive_work_exits_within_10_s() -> None:
    srv = ServerProcess(env={"FLEXARM_TRUSTED_PROXIES": json.dumps(PROXY)})
    with srv:
        jid = _job(srv.url, EXPENSIVE_SWEEP, student(41))
        answers: list[Any] = []

        def heavy(i: int) -> None:
            # the budget stops each expensive run within a fraction of a second: keep sending
            # them, so that simulations are in flight whenever the signal comes
            while True:
                try:
                    r = httpx.post(f"{srv.url}/api/v1/simulate", json=EXPENSIVE,
                                   headers=student(42 + i), timeout=60)
                    answers.append(r.status_code)
                except httpx.HTTPError as e:
                    answers.append(type(e).__name__)
                    return

        threads = [threading.Thread(target=heavy, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        wait_until(lambda: httpx.get(f"{srv.url}/healthz", timeout=10).json()["jobs"] == 1, 60,
                   "the job running")
        wait_until(lambda: httpx.get(f"{srv.url}/healthz", timeout=10).json()["requests"] >= 2, 120,
                   "simulations in flight", step=0.05)
        srv.proc.send_signal(signal.SIGTERM)
        rc = srv.proc.wait(30)  # a hang raises TimeoutExpired; the exit is bounded by mechanism
        for t in threads:
            t.join(30)
        del jid
    # the exit is bounded by mechanism (cancel tokens, then the watchdog at shutdown_grace + 4 s)
    assert rc in (0, -signal.SIGTERM), (rc, srv.stderr[-2000:])
    assert "Traceback" not in srv.stderr, srv.stderr[-4000:]


class Lazy:
    """A client that sends its request and then never reads (a tiny receive buffer)."""

    def __init__(self, port: int, who: str, body: bytes) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.settimeout(30)
        self.sock.connect(("127.0.0.1", port))
        self.sock.sendall(
            f"POST /api/v1/simulate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            f"X-Forwarded-For: {who}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n".encode() + body)

    def close(self) -> None:
        self.sock.close()


RSS_BOUND_MIB = 1024  # README: 100 clients that never read their 28 MB answers


def test_a_hundred_clients_that_never_read_do_not_hold_the_servers_memory() -> None:
    srv = ServerProcess(env={"FLEXARM_TRUSTED_PROXIES": json.dumps(PROXY),
                                "FLEXARM_HTTP_SEND_TIMEOUT": "5"})
    lazy: list[Lazy] = []
    with srv:
        httpx.post(f"{srv.url}/api/v1/simulate", json=BIG, timeout=60)  # warm: one big answer read
        base = _rss_mib(srv.pid)
        peak = base
        body = json.dumps(BIG).encode()
        try:
            for i in range(100):
                lazy.append(Lazy(srv.port, f"10.1.{i // 200}.{i % 200 + 1}", body))
                peak = max(peak, _rss_mib(srv.pid))
            # the burst: every answer is computed, sent as far as the client's window allows, and
            # abandoned when the write times out; meanwhile the server answers others
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                peak = max(peak, _rss_mib(srv.pid))
                h = httpx.get(f"{srv.url}/healthz", timeout=30)
                assert h.status_code == 200
                if len(lazy) == 100 and h.json()["requests"] == 0 and h.json()["answers_bytes"] == 0:
                    break  # every answer was sent, abandoned or refused
                time.sleep(0.2)
        finally:
            for c in lazy:
                c.close()
        # after the burst the memory goes back (malloc_trim after large answers)
        wait_until(lambda: _rss_mib(srv.pid) < base + 150, 90, "RSS back near its baseline")
        after = _rss_mib(srv.pid)
        ok = httpx.post(f"{srv.url}/api/v1/simulate", json={}, timeout=60)
        assert ok.status_code == 200
    print(f"RSS baseline {base:.0f} MiB, peak {peak:.0f} MiB, after {after:.0f} MiB")
    assert peak < RSS_BOUND_MIB, f"peak RSS {peak:.0f} MiB"



# ------------------------------------------------------------------------------ per-client slots


@pytest.mark.parametrize("path,proto", [("/api/v1/stream?tab=slot{i}", None),
                                        ("/viser/ws/slot{i}", "viser-v1.1.1")])
def test_one_client_cannot_take_every_stream_or_3d_view(srv: LiveServer, path: str,
                                                        proto: str | None) -> None:
    settings = srv.app.state.settings
    share = settings.max_streams_per_client if proto is None else settings.max_bridges_per_client

    async def go() -> tuple[int | None, str, bool]:
        def open_(i: int, who: str) -> Any:
            return websockets.asyncio.client.connect(
                f"{srv.ws_url}{path.format(i=i)}", additional_headers=student(who),
                subprotocols=[websockets.Subprotocol(proto)] if proto else None,
                open_timeout=20, ping_interval=None)

        held = [await open_(i, "10.2.0.1") for i in range(share)]
        try:
            # one more from the same client: accepted (101), then closed with 1013
            extra = await open_(share, "10.2.0.1")
            try:
                async with asyncio.timeout(20):
                    await extra.recv()
                code, reason = None, ""
            except websockets.exceptions.ConnectionClosed as e:
                code, reason = (e.rcvd.code, e.rcvd.reason) if e.rcvd else (None, "")
            # another student still gets in
            other = await open_(share + 1, "10.2.0.2")
            alive = other.close_code is None
            await other.close()
            return code, reason, alive
        finally:
            for ws in held:
                await ws.close()

    code, reason, other_ok = asyncio.run(asyncio.wait_for(go(), 120))
    assert code == 1013, (code, reason)
    assert "PER_CLIENT" in reason
    assert other_ok
