"""Hostile and clumsy clients against the real app on loopback (uvicorn in a thread, or the real
`flexarm serve` process): dropped sockets, clients that never read, shutdown under load, runs
that blow up, path traversal, oversized and deeply nested input, tabs spying on each other, CORS,
and where viser listens. Every wait is bounded; nothing here asserts a timing that load could
break except generous upper bounds on "does it end at all"."""

from __future__ import annotations

import asyncio
import contextlib
import csv
import io
import json
import re
import signal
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

from app.routers.frontend import static_dir
from tests.lab.util import raw_get, stream_tasks
from tests.support.servers import LiveServer, ServerProcess, live_server
from tests.support.waiting import wait_until

pytestmark = pytest.mark.timeout(120)

# saturation + integrator windup: bounded but far off (SPEC: the paper's law has no anti-windup)
WINDUP = {"controller": {"outer_pole": 25, "inner_pole": 250},
          "reference": {"moves": [{"to": 1, "start": 0.5, "duration": 0.2}]}}
# extreme but valid: a near-massless motor, a 1000 V supply and a 0.1 s sample time; the sampled
# loop is violently unstable and the states overflow (a state past 1e6 rad stops the run)
BLOWUP = {"controller": {"outer_pole": 2000, "inner_pole": 5000},
          "plant": {"voltage_limit": 1000, "motor_inertia": 1e-8, "motor_constant": 100,
                    "gear_ratio": 1},
          "sample_time": 0.1, "duration": 60}
BIG = {"duration": 60, "sample_time": 0.0003}  # 200 001 samples: ~24 MB of frames


def strict_json(text: str | bytes) -> Any:
    """JSON as a browser's JSON.parse sees it: NaN and Infinity are not JSON."""

    def bad(token: str) -> Any:
        raise AssertionError(f"invalid JSON token {token}")

    return json.loads(text, parse_constant=bad)


def run(coro: Any, timeout: float = 60.0) -> Any:
    return asyncio.run(asyncio.wait_for(coro, timeout))


async def ws_connect(url: str, **kw: Any) -> websockets.asyncio.client.ClientConnection:
    kw.setdefault("open_timeout", 10)
    kw.setdefault("close_timeout", 2)
    kw.setdefault("ping_interval", None)
    return await websockets.asyncio.client.connect(url, **kw)


async def until_done(ws: Any, run_id: str, timeout: float = 30.0) -> list[dict[str, Any]]:
    frames = []
    async with asyncio.timeout(timeout):
        while True:
            m = strict_json(await ws.recv())
            frames.append(m)
            if m.get("id") == run_id and m["type"] in ("done", "error"):
                return frames


async def nothing_arrives(ws: Any, seconds: float) -> list[Any]:
    got = []
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(seconds):
            while True:
                got.append(await ws.recv())
    return got


@pytest.fixture(scope="module")
def srv() -> Iterator[LiveServer]:
    with live_server() as s:
        yield s


def baseline_idle(s: LiveServer) -> None:
    """No connection of an earlier test is still being torn down."""
    wait_until(lambda: s.app.state.streams == 0 and not stream_tasks(s), 10, "idle server")


# ------------------------------------------------------------------------------ dropped sockets


def test_client_disconnecting_mid_stream_leaks_nothing(srv: LiveServer) -> None:
    baseline_idle(srv)

    async def go() -> None:
        # 1: a realtime run, two chunks read, then the TCP connection dropped without a close frame
        a = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=dropA")
        await a.send(json.dumps({"type": "run", "id": "a", "scenario": {}, "pace": "realtime"}))
        kinds = [strict_json(await a.recv())["type"] for _ in range(3)]
        assert kinds[0] == "started"
        a.transport.abort()
        # 2: a 24 MB fast run, a few frames read, then a clean close while the server is sending
        b = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=dropB")
        await b.send(json.dumps({"type": "run", "id": "b", "scenario": BIG}))
        for _ in range(5):
            await b.recv()
        await b.close()
        # 3: gone before its run even started
        c = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=dropC")
        await c.send(json.dumps({"type": "run", "id": "c", "scenario": BIG}))
        c.transport.abort()

    run(go())
    wait_until(lambda: srv.app.state.streams == 0, 10, "the streams count back to 0")
    wait_until(lambda: not stream_tasks(srv), 10, "no task of the dropped connections left")
    # the server is fine for the next student
    assert httpx.get(f"{srv.url}/healthz", timeout=5).json()["streams"] == 0

    async def again() -> list[dict[str, Any]]:
        async with await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=after") as ws:
            await ws.send(json.dumps({"type": "run", "id": "ok", "scenario": {"duration": 0.5}}))
            return await until_done(ws, "ok")

    assert run(again())[-1]["type"] == "done"


def test_client_that_never_reads_is_dropped_and_others_are_not_held_up() -> None:
    """Bounded buffers: uvicorn stops writing past its high-water mark; a send that cannot get out
    within FLEXARM_WS_SEND_TIMEOUT drops the client: its run, its frames and its stream slot
    are freed (the close frame cannot get out either; the server does not wait for it)."""
    with live_server(ws_send_timeout=1.0) as s:
        baseline_idle(s)

        async def go() -> tuple[float, int, str]:
            # max_queue=1: the client library stops reading the socket after one frame, so the
            # kernel buffers fill and the server's writes block (a 24 MB run cannot fit them)
            lazy = await ws_connect(f"{s.ws_url}/api/v1/stream?tab=lazy", max_queue=1)
            await lazy.send(json.dumps({"type": "run", "id": "big", "scenario": BIG}))
            t0 = time.monotonic()
            # meanwhile another student's runs are served normally
            async with await ws_connect(f"{s.ws_url}/api/v1/stream?tab=busy") as ok:
                for i in range(3):
                    await ok.send(json.dumps({"type": "run", "id": f"r{i}", "scenario": {}}))
                    assert (await until_done(ok, f"r{i}", 20))[-1]["type"] == "done"
            async with asyncio.timeout(15):
                while s.app.state.streams > 0:
                    await asyncio.sleep(0.05)
            dropped_after = time.monotonic() - t0
            # reading now drains what the kernel held, then the connection ends (no hang)
            n = 0
            end = "still open"
            try:
                async with asyncio.timeout(20):
                    while True:
                        await lazy.recv()
                        n += 1
            except websockets.exceptions.ConnectionClosed as e:
                end = f"closed {e.rcvd.code if e.rcvd else None}"
            await lazy.close()
            return dropped_after, n, end

        dropped_after, n, end = run(go())
        assert dropped_after < 15
        assert end.startswith("closed"), end
        assert n < 2001 + 2  # it never got the whole run
        wait_until(lambda: not stream_tasks(s), 10, "no task of the dropped client left")
        assert httpx.get(f"{s.url}/healthz", timeout=5).json()["status"] == "ok"


# ------------------------------------------------------------------------------ shutdown


def _batch(url: str, runs: int) -> str:
    r = httpx.post(f"{url}/api/v1/batch", timeout=30, json={
        "base": {"duration": 40.0}, "sweep": {"plant.tip_mass": [0.01 + i * 1e-5 for i in range(runs)]}})
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def _progress(url: str, jid: str) -> dict[str, Any]:
    return dict(httpx.get(f"{url}/api/v1/batch/{jid}", timeout=10).json())


def test_shutdown_with_jobs_and_streams_running_is_clean_and_leaves_no_thread() -> None:
    before = set(threading.enumerate())
    s = LiveServer(load_settings()).start()
    closes: list[Any] = []
    ready = threading.Event()

    async def clients() -> None:
        from tests.support.viser_client import ViserTestClient

        stream = await ws_connect(f"{s.ws_url}/api/v1/stream?tab=shut1")
        view = await ViserTestClient(f"{s.ws_url}/viser/ws/shut1").connect()
        await stream.send(json.dumps({"type": "run", "id": "rt", "scenario": {"duration": 30},
                                      "pace": "realtime"}))
        assert strict_json(await stream.recv())["type"] == "started"
        ready.set()
        try:
            async with asyncio.timeout(30):
                while True:
                    await stream.recv()
        except websockets.exceptions.ConnectionClosed as e:
            closes.append(e.rcvd.code if e.rcvd else None)
        await view.close()

    client_thread = threading.Thread(target=lambda: asyncio.run(clients()), name="lab-clients")
    stopped = False
    try:
        client_thread.start()
        # a batch cancelled mid-way, and one still running when the server stops
        cancelled = _batch(s.url, 10000)
        wait_until(lambda: _progress(s.url, cancelled)["done"] > 0, 30, "batch progress")
        d = httpx.delete(f"{s.url}/api/v1/batch/{cancelled}", timeout=10).json()
        assert d["status"] == "cancelled" and d["done"] < d["total"]
        running = _batch(s.url, 10000)
        wait_until(lambda: _progress(s.url, running)["done"] > 0, 30, "second batch progress")
        assert ready.wait(20), "the stream client did not start"
        assert httpx.get(f"{s.url}/healthz", timeout=5).json()["jobs"] == 1

        s.stop()  # returns once the server exited (its own bounded wait catches a hang)
        stopped = True
    finally:
        if not stopped:
            s.stop()
        client_thread.join(15)
    assert not client_thread.is_alive()
    assert closes and closes[0] in (1001, 1012), closes  # going away / service restart
    jobs = s.app.state.jobs
    assert jobs.get(cancelled).status == "cancelled"
    assert jobs.get(running).status == "cancelled"  # stopped between chunks, not left running

    def leftovers() -> list[str]:
        return sorted(t.name for t in threading.enumerate() if t not in before and t.is_alive())

    with contextlib.suppress(AssertionError):
        wait_until(lambda: not leftovers(), 5, "threads to end")
    assert leftovers() == []  # no flexarm-sim, flexarm-batch, viewer playback or viser thread


def load_settings(**kw: Any) -> Any:
    from app.settings import Settings

    return Settings(**kw)


def test_sigterm_with_jobs_and_streams_running_exits_cleanly() -> None:
    """`docker stop` sends SIGTERM to `flexarm serve` (PID 1 in the image)."""
    srv = ServerProcess()
    with srv:
        _batch(srv.url, 10000)

        async def go() -> tuple[int, float]:
            ws = await ws_connect(srv.url.replace("http", "ws") + "/api/v1/stream?tab=term")
            await ws.send(json.dumps({"type": "run", "id": "rt", "scenario": {"duration": 30},
                                      "pace": "realtime"}))
            assert strict_json(await ws.recv())["type"] == "started"
            await ws.recv()
            t0 = time.monotonic()
            srv.proc.send_signal(signal.SIGTERM)
            code = None
            try:
                async with asyncio.timeout(15):
                    while True:
                        await ws.recv()
            except websockets.exceptions.ConnectionClosed as e:
                code = e.rcvd.code if e.rcvd else None
            return code, time.monotonic() - t0

        code, _ = run(go())
        t0 = time.monotonic()
        rc = srv.proc.wait(60)
        exit_seconds = time.monotonic() - t0
    assert code in (1001, 1012)  # the graceful path: uvicorn closed the socket, no reset
    # uvicorn re-raises the signal it caught once it has shut down: killed by SIGTERM, after a
    # clean shutdown (Docker reports 143)
    assert rc in (0, -signal.SIGTERM), srv.stderr
    assert exit_seconds < 60  # only a hang fails: the exit is bounded by the watchdog
    assert "Traceback" not in srv.stderr, srv.stderr


# ------------------------------------------------------------------------------ runs that blow up


def test_a_run_that_saturates_and_winds_up_is_a_clear_result(srv: LiveServer) -> None:
    r = httpx.post(f"{srv.url}/api/v1/simulate", json=WINDUP, timeout=30)
    assert r.status_code == 200
    body = strict_json(r.text)
    m = body["metrics"]
    assert isinstance(m["diverged"], bool) and isinstance(m["stable"], bool)
    assert m["saturated_fraction"] > 0.5 and m["peak_voltage"] == pytest.approx(10.0)
    assert m["settling_time"] is None  # never settles: the metrics say so
    assert m["final_error"] > 1.0
    assert len(body["t"]) == 1501


def test_a_run_that_overflows_gives_valid_json_with_the_diverged_flag(srv: LiveServer) -> None:
    # REST
    r = httpx.post(f"{srv.url}/api/v1/simulate", json=BLOWUP, timeout=30)
    assert r.status_code == 200
    body = strict_json(r.text)
    m = body["metrics"]
    assert m["diverged"] is True and m["stable"] is False
    assert m["final_error"] is None  # undefined, not NaN
    assert None in body["theta_t"]  # the samples after the blow-up are null, never NaN
    first_null = body["theta_t"].index(None)
    assert all(v is not None for v in body["t"])
    assert first_null > 0
    # CSV: non-finite samples are empty cells
    c = httpx.post(f"{srv.url}/api/v1/simulate?format=csv", json=BLOWUP, timeout=30)
    assert c.status_code == 200
    rows = list(csv.DictReader(io.StringIO(c.text)))
    assert len(rows) == len(body["t"]) and rows[-1]["theta_t"] == ""
    # the design of such a loop is valid JSON too (margins may be infinite: null)
    d = httpx.post(f"{srv.url}/api/v1/design", json=BLOWUP, timeout=30)
    assert d.status_code == 200
    assert strict_json(d.text)["poles"]["spectral_radius"] > 1

    # websocket: every frame strict JSON, the run ends with done and the flag
    async def go() -> list[dict[str, Any]]:
        async with await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=boom") as ws:
            await ws.send(json.dumps({"type": "run", "id": "x", "scenario": BLOWUP}))
            return await until_done(ws, "x")

    frames = run(go())
    assert frames[-1]["type"] == "done" and frames[-1]["metrics"]["diverged"] is True

    # batch: a sweep into the unstable region reports it per row
    r = httpx.post(f"{srv.url}/api/v1/batch", timeout=30, json={
        "base": BLOWUP, "sweep": {"controller.outer_pole": [12, 2000]}})
    jid = r.json()["id"]
    wait_until(lambda: _progress(srv.url, jid)["status"] != "running", 30, "batch")
    res = strict_json(httpx.get(f"{srv.url}/api/v1/batch/{jid}", timeout=10).text)
    assert res["status"] == "done"
    assert all(isinstance(row["metrics"]["diverged"], bool) for row in res["results"])
    assert res["results"][1]["params"] == {"controller.outer_pole": 2000}
    assert res["results"][1]["metrics"]["diverged"] is True
    csv_text = httpx.get(f"{srv.url}/api/v1/batch/{jid}?format=csv", timeout=10).text
    assert "nan" not in csv_text.lower() and "inf" not in csv_text.lower().replace("info", "")


# ------------------------------------------------------------------------------ path traversal


TRAVERSALS = [
    *(f"/assets/{'../' * k}pyproject.toml" for k in range(1, 6)),
    *(f"/assets/{'../' * k}main.py" for k in range(1, 4)),
    "/assets/../../../../../../../../etc/passwd",
    "/assets/%2e%2e/%2e%2e/%2e%2e/pyproject.toml",
    "/assets/%2E%2E/%2E%2E/main.py",
    "/assets/..%2f..%2f..%2fpyproject.toml",
    "/assets/..%2F..%2Fmain.py",
    "/assets/%2e%2e%2f%2e%2e%2f%2e%2e%2fpyproject.toml",
    "/assets/%252e%252e/%252e%252e/%252e%252e/pyproject.toml",
    "/assets/..%5c..%5c..%5cpyproject.toml",
    "/assets/..\\..\\..\\pyproject.toml",
    "/assets/....//....//....//pyproject.toml",
    "/assets//etc/passwd",
    "/assets/%2fetc%2fpasswd",
    "/assets/..%00/main.py",
    "/assets/%c0%ae%c0%ae/%c0%ae%c0%ae/main.py",
    "/viser/../pyproject.toml",
    "/viser/../../pyproject.toml",
    "/viser/..%2f..%2fpyproject.toml",
    "/viser/%2e%2e/%2e%2e/pyproject.toml",
    "/viser/../app/main.py",
    "/%2e%2e/%2e%2e/pyproject.toml",
    "/../../pyproject.toml",
    "/static/../main.py",
    "/app/main.py",
    "/pyproject.toml",
]
SECRETS = (b"[build-system]", b"root:x:0:0", b"def create_app", b"import ")


@pytest.mark.parametrize("target", TRAVERSALS)
def test_no_path_escapes_the_static_files(srv: LiveServer, target: str) -> None:
    status, _, body = raw_get(srv.port, target)
    assert status in (400, 404), (status, body[:200])
    assert not any(s in body for s in SECRETS), body[:200]


def test_the_real_assets_are_served(srv: LiveServer) -> None:
    index = (static_dir() / "index.html").read_text()
    assets = re.findall(r'(?:src|href)="(/assets/[^"]+)"', index)
    assert assets, "index.html references no /assets/ file"
    for a in assets:
        status, _, body = raw_get(srv.port, a)
        assert status == 200 and body == Path(static_dir(), a.lstrip("/")).read_bytes()


# ------------------------------------------------------------------------------ oversized, nested


def test_oversized_and_deeply_nested_rest_bodies_are_4xx(srv: LiveServer) -> None:
    url = f"{srv.url}/api/v1/simulate"
    big = b'{"duration": 1.0, "pad": "' + b"x" * (2 << 20) + b'"}'
    with httpx.Client(timeout=30) as http:
        r = http.post(url, content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413 and r.json()["field"] == "body"

        def chunks() -> Iterator[bytes]:  # no content-length: the limit counts what arrives
            for _ in range(40):
                yield b" " * 65536

        r = http.post(url, content=chunks(), headers={"content-type": "application/json"})
        assert r.status_code == 413
        deep = b"[" * 200_000 + b"]" * 200_000
        r = http.post(url, content=deep, headers={"content-type": "application/json"})
        assert r.status_code == 400 and "nested" in r.json()["detail"]
        deep_obj = b'{"a":' * 5000 + b"1" + b"}" * 5000
        r = http.post(f"{srv.url}/api/v1/batch", content=deep_obj,
                      headers={"content-type": "application/json"})
        assert r.status_code == 400
        wide = json.dumps({"plant": {f"k{i}": i for i in range(40_000)}})
        assert len(wide) < 1 << 20
        r = http.post(url, content=wide, headers={"content-type": "application/json"})
        assert 400 <= r.status_code < 500 and "plant" in r.text
        r = http.post(url, content=b'{"duration": 1e400}', headers={"content-type": "application/json"})
        assert 400 <= r.status_code < 500
        r = http.post(f"{srv.url}/api/v1/batch", timeout=30, json={
            "sweep": {"plant.tip_mass": [0.01 + i * 1e-6 for i in range(50_000)]}})
        assert r.status_code in (400, 413, 422) and "sweep" in r.text
        assert http.get(f"{srv.url}/healthz").json()["status"] == "ok"


def test_oversized_and_deeply_nested_websocket_frames(srv: LiveServer) -> None:
    async def go() -> None:
        # over FLEXARM_WS_MAX_MESSAGE (1 MiB): the server closes with 1009, nothing else breaks
        async with await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=huge", max_size=None) as ws:
            await ws.send("{" + " " * (2 << 20) + "}")
            with pytest.raises(websockets.exceptions.ConnectionClosed) as e:
                async with asyncio.timeout(10):
                    while True:
                        await ws.recv()
            assert e.value.rcvd is not None and e.value.rcvd.code == 1009
        # under the limit: error frames naming the problem, and the socket lives on
        async with await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=nested") as ws:
            for frame, field in ((("[" * 100_000) + ("]" * 100_000), "frame"),
                                 ('{"type": "run", "id": "n", "scenario": ' + '{"a":' * 40 + "1"
                                  + "}" * 40 + "}", "frame"),
                                 (json.dumps({"type": "run", "id": "w",
                                              "scenario": {"plant": {f"k{i}": i for i in range(30_000)}}}),
                                  "scenario.plant"),
                                 ('{"type": "run", "id": "e", "scenario": {"duration": 1e400}}', None)):
                await ws.send(frame)
                async with asyncio.timeout(10):
                    m = strict_json(await ws.recv())
                assert m["type"] == "error", m
                if field is not None:
                    assert str(m["field"]).startswith(field), m
            await ws.send(json.dumps({"type": "run", "id": "ok", "scenario": {"duration": 0.3}}))
            assert (await until_done(ws, "ok"))[-1]["type"] == "done"

    run(go())
    wait_until(lambda: srv.app.state.streams == 0, 10, "streams back to 0")


# ------------------------------------------------------------------------------ tabs stay apart


def test_a_tab_can_never_read_or_steer_another_tabs_run_or_scene(srv: LiveServer) -> None:
    from tests.support.viser_client import ViserTestClient

    async def go() -> None:
        a = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=tabAAAA1")
        same = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=tabAAAA1")  # a guessed/copied id
        other = await ws_connect(f"{srv.ws_url}/api/v1/stream?tab=tabBBBB2")
        view_a = await ViserTestClient(f"{srv.ws_url}/viser/ws/tabAAAA1").connect()
        view_b = await ViserTestClient(f"{srv.ws_url}/viser/ws/tabBBBB2").connect()
        for v in (view_a, view_b):
            await v.wait_for(lambda v=v: v.own("/arm") is not None, 10, "own arm")
        t0 = time.monotonic()
        # a fast run, then a realtime one the others try to cancel or hijack
        await a.send(json.dumps({"type": "run", "id": "a1", "scenario": {"duration": 1.0}}))
        assert (await until_done(a, "a1"))[-1]["type"] == "done"
        await a.send(json.dumps({"type": "run", "id": "a2", "scenario": {"duration": 1.5},
                                 "pace": "realtime"}))
        for sock in (same, other):
            await sock.send(json.dumps({"type": "cancel"}))
            m = strict_json(await asyncio.wait_for(sock.recv(), 10))
            assert m == {"type": "cancelled", "id": None}  # its own (empty) state, nothing of a's
            await sock.send(json.dumps({"type": "replay"}))
            m = strict_json(await asyncio.wait_for(sock.recv(), 10))
            assert m["type"] == "error" or m["type"] == "replay"
        frames = await until_done(a, "a2", 10)
        assert frames[-1]["type"] == "done"
        assert [f["type"] for f in frames if f["type"] in ("started", "done")] == ["started", "done"]
        # the other sockets received nothing of a's runs
        for sock in (same, other):
            got = await nothing_arrives(sock, 0.5)
            assert got == []
        # another tab's 3D view saw nothing of a's runs; a's own view played them
        owner_a = {o for (o, n) in view_a.nodes if n == "/arm"} - {""}
        owner_b = {o for (o, n) in view_b.nodes if n == "/arm"} - {""}
        assert len(owner_a) == 1 and len(owner_b) == 1 and owner_a != owner_b
        assert view_a.updates("/arm", "SetOrientationMessage", since=t0)
        assert not view_b.updates("/arm", "SetOrientationMessage", since=t0)
        assert view_b.owners() <= {"", *owner_b}
        # the other tab replaying gets its own (empty) scene, not a's run
        await other.send(json.dumps({"type": "replay"}))
        m = strict_json(await asyncio.wait_for(other.recv(), 10))
        assert m["type"] == "error" and "no run" in m["detail"]
        for c in (a, same, other):
            await c.close()
        for v in (view_a, view_b):
            await v.close()

    run(go())


# ------------------------------------------------------------------------------ CORS, loopback


def test_no_cors_headers_by_default(srv: LiveServer) -> None:
    evil = {"Origin": "http://evil.example"}
    with httpx.Client(base_url=srv.url, timeout=10) as http:
        responses = [
            http.options("/api/v1/simulate", headers={**evil, "Access-Control-Request-Method": "POST",
                                                      "Access-Control-Request-Headers": "content-type"}),
            http.get("/healthz", headers=evil),
            http.get("/api/v1/presets", headers=evil),
            http.post("/api/v1/simulate", headers=evil, json={"duration": 0.2}),
            http.get("/", headers=evil),
            http.get("/viser/?tab=corsTab", headers=evil, follow_redirects=True),
        ]
    for r in responses:
        assert r.status_code < 500
        leaked = {k for k in r.headers if k.lower().startswith("access-control-")}
        assert not leaked, (r.request.method, r.request.url, leaked)
    # the viser bridge refuses a cross-site page outright
    async def go() -> None:
        with pytest.raises(websockets.exceptions.InvalidStatus):
            await ws_connect(f"{srv.ws_url}/viser/ws/corsTab", origin="http://evil.example",
                             subprotocols=[websockets.Subprotocol("viser-v1.1.1")])

    run(go())


def _listeners(port: int) -> list[str]:
    """Local addresses LISTENing on `port`, from /proc/net/tcp{,6} (hex, as the kernel has them)."""
    out = []
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            parts = line.split()
            addr, hexport = parts[1].rsplit(":", 1)
            if parts[3] == "0A" and int(hexport, 16) == port:
                out.append(addr)
    return out


def test_viser_listens_on_loopback_only(srv: LiveServer) -> None:
    viewer = srv.app.state.viewer
    assert viewer is not None and viewer.running
    assert viewer.host == "127.0.0.1"
    port = viewer.port
    assert isinstance(port, int) and port != srv.port
    addrs = _listeners(port)
    assert addrs, f"nothing listens on viser's port {port}"
    loopback = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}
    assert set(addrs) <= loopback, addrs  # 127.0.0.1 or ::1 only, never 0.0.0.0 or ::
    health = httpx.get(f"{srv.url}/healthz", timeout=5).json()
    assert health["viewer"]["port"] == port
