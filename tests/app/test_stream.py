"""WS /api/v1/stream against uvicorn on a loopback port, with a real websocket client."""

import asyncio
import json
import time

import httpx
import numpy as np
import pytest
import websockets

from flexarm_core import SIGNALS
from tests.support.waiting import wait_until


async def collect(ws, run_id, timeout=30.0, until=("done", "error")):
    """Frames until one of the run's ``until`` frames (frames of other ids are returned too)."""
    frames = []
    async with asyncio.timeout(timeout):
        while True:
            m = json.loads(await ws.recv())
            frames.append(m)
            if m.get("id") == run_id and m["type"] in until:
                return frames


async def until_started(ws, run_id):
    """Frames until the run's ``started`` frame (a run under way, not a guess at how long)."""
    return await collect(ws, run_id, until=("started",))


async def collect_raw(ws, timeout=30.0):
    """One run's messages as received (text or binary frames) until its done/error."""
    raw = []
    async with asyncio.timeout(timeout):
        while True:
            m = await ws.recv()
            raw.append(m)
            if isinstance(m, str) and json.loads(m)["type"] in ("done", "error"):
                return raw


def assemble(frames, run_id):
    chunks = [f for f in frames if f["type"] == "chunk" and f["id"] == run_id]
    out = {name: [] for name in SIGNALS}
    expect = 0
    for c in chunks:
        assert c["offset"] == expect
        for name in SIGNALS:
            out[name].extend(c[name])
        expect += len(c["t"])
    return {k: np.array(v, dtype=float) for k, v in out.items()}, len(chunks)


def run(coro):
    return asyncio.run(coro)


def test_stream_equals_simulate(server):
    scenario = {
        "plant": {"tip_mass": 0.05, "coulomb_friction": 0.04},
        "sensors": {"torque_noise": 0.001, "seed": 5},
    }

    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream?tab=t1") as ws:
            await ws.send(json.dumps({"type": "run", "id": "a", "scenario": scenario, "pace": "fast"}))
            return await collect(ws, "a")

    frames = run(go())
    assert frames[0]["type"] == "started" and frames[0]["n"] == 1501
    assert frames[0]["design"]["outer"]["den"] == [1.0, 36.0]
    streamed, n_chunks = assemble(frames, "a")
    assert n_chunks >= 10  # small enough that plots fill as chunks arrive
    ref = httpx.post(f"{server.url}/api/v1/simulate", json=scenario, timeout=30).json()
    for name in SIGNALS:
        np.testing.assert_array_equal(np.array(streamed[name], dtype=float), np.array(ref[name], dtype=float))
    assert frames[-1]["type"] == "done" and frames[-1]["metrics"] == ref["metrics"]


def test_latest_run_wins(server):
    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream") as ws:
            # a realtime run takes 3 s; a second run must cut it short and win
            await ws.send(json.dumps({"type": "run", "id": "slow", "scenario": {}, "pace": "realtime"}))
            before = await until_started(ws, "slow")
            await ws.send(json.dumps({"type": "run", "id": "new", "scenario": {"duration": 1.0}}))
            return before + await collect(ws, "new")

    frames = run(go())
    # the 3-s realtime run was cut short: it never finishes (a behaviour, not a stopwatch)
    assert not any(f["id"] == "slow" and f["type"] == "done" for f in frames)
    after_new = frames[next(i for i, f in enumerate(frames) if f["id"] == "new") :]
    assert all(f["id"] == "new" for f in after_new)  # nothing of the old run after the new one
    streamed, _ = assemble(frames, "new")
    assert streamed["t"].size == 501


def test_realtime_pace_takes_the_simulated_time(server):
    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream") as ws:
            t0 = time.monotonic()
            await ws.send(
                json.dumps({"type": "run", "id": "rt", "scenario": {"duration": 1.5}, "pace": "realtime"})
            )
            frames = await collect(ws, "rt")
            return frames, time.monotonic() - t0

    frames, elapsed = run(go())
    assert frames[-1]["type"] == "done"
    # paced: never faster than the simulated 1.5 s (a hang is pytest-timeout's to catch)
    assert elapsed > 1.4


def test_cancel_stops_a_run(server):
    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream") as ws:
            await ws.send(json.dumps({"type": "run", "id": "c", "scenario": {}, "pace": "realtime"}))
            frames = await until_started(ws, "c")
            await ws.send(json.dumps({"type": "cancel"}))
            async with asyncio.timeout(30):  # a hang-catcher only
                while True:
                    m = json.loads(await ws.recv())
                    frames.append(m)
                    if m["type"] == "cancelled":
                        break
            # nothing more arrives for the cancelled run
            with pytest.raises(TimeoutError):
                async with asyncio.timeout(0.5):
                    await ws.recv()
            return frames

    frames = run(go())
    assert not any(f["type"] == "done" for f in frames)


@pytest.mark.parametrize(
    "frame,field",
    [
        ("garbage", "frame"),
        ("[1, 2]", "frame"),
        ('{"type": "explode"}', "type"),
        ('{"type": "run", "id": "x", "scenario": {"plant": {"tip_mass": -1}}}', "scenario.plant.tip_mass"),
        ('{"type": "run", "id": "x", "scenario": {"duration": 1e9}}', "scenario.duration"),
        (
            '{"type": "run", "id": "x", "scenario": {"plant": {"tip_mass": "heavy"}}}',
            "scenario.plant.tip_mass",
        ),
        ('{"type": "run", "id": "x", "scenario": 7}', "scenario"),
        ('{"type": "run", "id": "x", "pace": "warp"}', "pace"),
        ('{"type": "run", "id": "x", "format": "msgpack"}', "format"),
        ('{"type": "run", "id": {"a": 1}}', "id"),
        ("[" * 5000 + "]" * 5000, "frame"),
    ],
)
def test_garbage_frames_get_error_frames_and_the_socket_lives(server, frame, field):
    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream") as ws:
            await ws.send(frame)
            async with asyncio.timeout(10):
                err = json.loads(await ws.recv())
            await ws.send(json.dumps({"type": "run", "id": "ok", "scenario": {"duration": 0.2}}))
            frames = await collect(ws, "ok")
            return err, frames

    err, frames = run(go())
    assert err["type"] == "error"
    assert err["field"] == field
    assert frames[-1]["type"] == "done"


def test_binary_garbage_and_oversized_frames(server):
    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream", max_size=None) as ws:
            await ws.send(b"\xff\xfe\xfd")
            e1 = json.loads(await ws.recv())
            try:
                await ws.send("x" * (2 << 20))  # over the 1 MiB frame limit: the server closes
                await asyncio.wait_for(ws.recv(), 5)
            except websockets.ConnectionClosed as e:
                return e1, e.rcvd.code if e.rcvd else None
            return e1, None

    e1, code = run(go())
    assert e1["type"] == "error" and e1["field"] == "frame"
    assert code == 1009  # message too big
    assert httpx.get(f"{server.url}/healthz").json()["status"] == "ok"


def test_disconnect_mid_stream_leaves_nothing_running(server):
    async def go():
        for _ in range(5):
            ws = await websockets.connect(f"{server.ws_url}/api/v1/stream")
            await ws.send(json.dumps({"type": "run", "id": "d", "scenario": {}, "pace": "realtime"}))
            await until_started(ws, "d")  # mid-stream: the realtime run takes 3 s
            await ws.close()

    run(go())
    wait_until(lambda: httpx.get(f"{server.url}/healthz").json()["streams"] == 0, 60, "no stream left")
    loop = server.app.state.loop
    assert asyncio.run_coroutine_threadsafe(_stream_tasks(), loop).result(5) == 0


async def _stream_tasks():
    return sum(1 for t in asyncio.all_tasks() if "Stream.run" in repr(t.get_coro()))


def test_bad_tab_id_is_refused(server):
    async def go():
        try:
            async with websockets.connect(f"{server.ws_url}/api/v1/stream?tab=../../x") as ws:
                await ws.recv()
        except (websockets.InvalidStatus, websockets.ConnectionClosed) as e:
            return e
        return None

    assert run(go()) is not None


def test_cross_site_pages_cannot_open_streams(server):
    async def go(origin):
        try:
            async with websockets.connect(f"{server.ws_url}/api/v1/stream",
                                          additional_headers={"Origin": origin}) as ws:
                await ws.send(json.dumps({"type": "run", "id": "x", "scenario": {"duration": 0.2}}))
                return (await collect(ws, "x"))[-1]["type"]
        except (websockets.InvalidStatus, websockets.ConnectionClosed):
            return "refused"

    assert run(go("http://evil.example")) == "refused"
    assert run(go(server.url)) == "done"  # the dashboard's own origin


def test_binary_stream_equals_json_stream_and_simulate(server):
    """format=binary: chunks are binary frames (app/frames.py) carrying exactly the JSON
    stream's and /simulate's numbers; started, done and error stay JSON text."""
    from app.frames import decode_chunk

    scenario = {"plant": {"tip_mass": 0.0713, "coulomb_friction": 0.0291},
                "controller": {"outer_pole": 13.37}, "sensors": {"torque_noise": 0.0015, "seed": 3}}

    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream?tab=bin1") as ws:
            await ws.send(json.dumps({"type": "run", "id": "b", "scenario": scenario, "format": "binary"}))
            raw = await collect_raw(ws)
            await ws.send(json.dumps({"type": "run", "id": "j", "scenario": scenario}))
            return raw, await collect(ws, "j")

    raw, jframes = run(go())
    assert isinstance(raw[0], str) and json.loads(raw[0])["type"] == "started"
    assert json.loads(raw[0])["format"] == "binary" and json.loads(raw[0])["n"] == 1501
    chunks = [decode_chunk(m) for m in raw[1:-1]]
    assert all(isinstance(m, bytes) for m in raw[1:-1]) and len(chunks) == 16
    assert [c.offset for c in chunks] == list(range(0, 1501, 100)) and all(c.id == "b" for c in chunks)
    streamed = {k: np.concatenate([c.signals[k] for c in chunks]) for k in SIGNALS}
    as_json, _ = assemble(jframes, "j")
    ref = httpx.post(f"{server.url}/api/v1/simulate", json=scenario, timeout=30).json()
    for name in SIGNALS:
        np.testing.assert_array_equal(streamed[name], as_json[name])
        np.testing.assert_array_equal(np.array(streamed[name], dtype=float), np.array(ref[name], dtype=float))
    assert json.loads(raw[-1])["metrics"] == jframes[-1]["metrics"] == ref["metrics"]
    # the JSON run's chunk frames were text
    assert sum(len(m) for m in raw[1:-1]) < 0.6 * sum(len(json.dumps(f)) for f in jframes[1:-1])


def test_runs_are_computed_in_worker_processes_on_every_core(server):
    import os

    from app.workers import processes_for

    procs = server.app.state.procs
    pids = procs.pids()
    assert len(pids) == processes_for(server.app.state.settings) == len(os.sched_getaffinity(0))
    assert os.getpid() not in pids  # not the server's (event loop's) process


def test_a_killed_worker_is_replaced_and_streams_go_on(server):
    """A worker dying (out of memory, killed) costs at most the runs it held: the pool is
    rebuilt and later runs complete."""
    import os
    import signal

    procs = server.app.state.procs
    victim = procs.pids()[0]
    os.kill(victim, signal.SIGKILL)

    async def go(i):
        async with websockets.connect(f"{server.ws_url}/api/v1/stream") as ws:
            await ws.send(json.dumps({"type": "run", "id": f"k{i}", "scenario": {"duration": 0.5}}))
            # the first waits for a fresh worker to start and warm (tens of s on a busy machine)
            return (await collect(ws, f"k{i}", timeout=240))[-1]

    frames = [run(go(i)) for i in range(3)]  # the first meets the broken pool: it is retried
    assert [f["type"] for f in frames] == ["done"] * 3
    assert procs.restarts >= 1 and victim not in procs.pids()
    deadline = time.monotonic() + 120  # the replacement pool spawns all its workers
    while len(procs.pids()) < procs.processes and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(procs.pids()) == procs.processes


def test_a_run_may_ask_for_its_chunk_size(server):
    """"chunk": samples per chunk frame. A whole default run in one binary frame equals
    /simulate; 500-sample JSON chunks start at 0, 500, 1000, 1500; a bad size is an error frame
    naming "chunk" and the socket lives on."""
    from app.frames import decode_chunk

    scenario = {"plant": {"tip_mass": 0.0441}, "controller": {"outer_pole": 9.73}}

    async def go():
        async with websockets.connect(f"{server.ws_url}/api/v1/stream?tab=chunk1") as ws:
            await ws.send(json.dumps({"type": "run", "id": "one", "scenario": scenario,
                                      "format": "binary", "chunk": 4096}))
            raw = await collect_raw(ws)
            await ws.send(json.dumps({"type": "run", "id": "j", "scenario": scenario, "chunk": 500}))
            jframes = await collect(ws, "j")
            bad = []
            for value in (5, 16385, "100", True, 12.5):
                await ws.send(json.dumps({"type": "run", "id": f"bad{value}", "chunk": value}))
                bad.append(json.loads(await ws.recv()))
            await ws.send(json.dumps({"type": "ping", "id": "alive"}))
            return raw, jframes, bad, json.loads(await ws.recv())

    raw, jframes, bad, pong = run(go())
    assert [type(m) for m in raw] == [str, bytes, str]  # started, ONE chunk frame, done
    chunk = decode_chunk(raw[1])
    assert chunk.offset == 0 and len(chunk.signals["t"]) == 1501
    ref = httpx.post(f"{server.url}/api/v1/simulate", json=scenario, timeout=30).json()
    for name in SIGNALS:
        np.testing.assert_array_equal(chunk.signals[name], np.array(ref[name], dtype=float))
    offsets = [f["offset"] for f in jframes if f["type"] == "chunk"]
    assert offsets == [0, 500, 1000, 1500]
    streamed, _ = assemble(jframes, "j")
    np.testing.assert_array_equal(streamed["theta_t"], np.array(ref["theta_t"], dtype=float))
    assert all(b["type"] == "error" and b["field"] == "chunk" and "[10, 16384]" in b["detail"]
               for b in bad), bad
    assert pong == {"type": "pong", "id": "alive"}
