"""First start (issue 16.2): the server answers while the simulation kernels compile. /healthz says
"starting" (then "ok"), the API answers 503 with a detail saying why (its websocket closes with
1013, "try again later"), and one line on stderr says what is going on."""

from __future__ import annotations

import asyncio
import json
import threading
from pathlib import Path
from typing import Any

import httpx
import pytest
import websockets
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.startup import StartupGate, StartupState
from tests.support.servers import ServerProcess
from tests.support.waiting import healthz, wait_until


def _gated_app(state: StartupState) -> FastAPI:
    app = FastAPI()

    @app.get("/api/v1/thing")
    async def thing() -> dict[str, int]:
        return {"answer": 42}

    @app.get("/page")
    async def page() -> dict[str, str]:
        return {"page": "served"}

    @app.websocket("/api/v1/ws")
    async def ws(sock: WebSocket) -> None:
        await sock.accept()
        await sock.send_text("hello")
        await sock.close()

    app.add_middleware(StartupGate, state=state)
    return app


def test_the_gate_answers_503_until_the_warm_up_is_done() -> None:
    state, said = StartupState(), []
    release = threading.Event()
    state.run_in_background(lambda: release.wait(60), say=said.append)
    with TestClient(_gated_app(state)) as c:
        r = c.get("/api/v1/thing")
        assert r.status_code == 503 and r.headers["retry-after"] == "5"
        assert r.json() == {"detail": "starting: compiling simulation kernels (first start only, ~30 s); "
                                      "retry shortly", "field": None}
        assert c.get("/page").json() == {"page": "served"}  # only /api/ waits for the kernels
        with pytest.raises(WebSocketDisconnect) as closed, c.websocket_connect("/api/v1/ws") as s:
            s.receive_text()
        assert closed.value.code == 1013
        wait_until(lambda: said, 30, "the start-up announcement")
        assert said[0].startswith("flexarm: compiling simulation kernels (first start only, ~30 s)")
        assert state.status == "starting"
        release.set()
        wait_until(lambda: state.ready, 30, "the warm-up to finish")
        assert c.get("/api/v1/thing").json() == {"answer": 42}
        with c.websocket_connect("/api/v1/ws") as s:
            assert s.receive_text() == "hello"
        wait_until(lambda: len(said) == 2, 30, "the ready line")
        assert said[1].startswith("flexarm: simulation kernels ready after ")
        assert state.seconds is not None and state.seconds >= 0.0


def test_a_failed_warm_up_says_why() -> None:
    state, said = StartupState(), []

    def broken() -> None:
        raise RuntimeError("LLVM exploded")

    state.run_in_background(broken, say=said.append)
    wait_until(lambda: state.status == "failed", 30, "the failure")
    with TestClient(_gated_app(state)) as c:
        r = c.get("/api/v1/thing")
        assert r.status_code == 503 and "retry-after" not in r.headers
        assert r.json()["detail"] == ("failed: the simulation kernels did not build "
                                      "(RuntimeError: LLVM exploded)")
    assert said == ["flexarm: failed: the simulation kernels did not build (RuntimeError: LLVM exploded)"]


@pytest.mark.timeout(1200)
def test_a_first_start_answers_while_it_compiles(tmp_path: Path) -> None:
    """The real `flexarm serve` with an empty numba cache: answers at once, says what it does,
    serves the API once the kernels are built (and cached)."""
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    srv = ServerProcess(env={"NUMBA_CACHE_DIR": str(cache)})
    try:
        # the first answer (a hang-catcher: a starved machine imports numba and the app slowly)
        first = srv.wait_healthy(600, ready=lambda body: body is not None)
        assert first["status"] == "starting", first
        assert "compiling simulation kernels" in first["detail"]
        r = httpx.post(f"{srv.url}/api/v1/simulate", json={}, timeout=30)
        if healthz(srv.url)["status"] == "starting":  # type: ignore[index]  # (still compiling)
            assert r.status_code == 503 and r.json()["detail"].startswith("starting: compiling")

            async def stream_answer() -> Any:
                async with websockets.connect(f"ws://127.0.0.1:{srv.port}/api/v1/stream") as ws:
                    try:
                        await ws.send('{"type": "ping", "id": "p"}')
                        return json.loads(await asyncio.wait_for(ws.recv(), 60))["type"]
                    except websockets.ConnectionClosed as e:
                        return e.rcvd.code if e.rcvd else None

            answer = asyncio.run(stream_answer())
            # closed with "try again later", or (the kernels got ready in between) a pong
            assert answer == 1013 or (answer == "pong" and healthz(srv.url)["status"] == "ok"), answer  # type: ignore[index]
        assert httpx.get(f"{srv.url}/", timeout=30).status_code in (200, 503)  # the page is served
        done = srv.wait_healthy(900)  # the kernels compiled: status ok
        assert done["status"] == "ok" and done["startup_seconds"] > 0
        r = httpx.post(f"{srv.url}/api/v1/simulate", json={"duration": 1.0}, timeout=60)
        assert r.status_code == 200 and r.json()["metrics"]["max_abs_error"] > 0
        wait_until(lambda: "ready after" in srv.output(), 30, "the ready line")
        out = srv.output()
        assert "flexarm: compiling simulation kernels (first start only, ~30 s)" in out, out
        assert "Traceback" not in out, out
        assert any(cache.rglob("*.nbi")), "numba cached nothing in NUMBA_CACHE_DIR"
    finally:
        srv.stop()
