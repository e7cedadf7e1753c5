"""Latency of the API on this machine: /simulate and a websocket run (request to done).

Starts `python -m app serve` on a free loopback port in a subprocess, warms it, then measures p50 and
p95 over many requests, and the share of a /simulate request spent serialising (measured in
process on the same payload). Prints JSON. Usage: python benchmarks/bench_api.py [--quick]
"""

from __future__ import annotations

import asyncio
import json
import statistics
import sys
import time
from pathlib import Path

import httpx
import websockets

from app.payloads import dumps, result_payload
from flexarm_core import Scenario, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root, for tests/support
from tests.support.servers import running_server


def pct(v: list[float], q: float) -> float:
    return sorted(v)[min(len(v) - 1, int(round(q * (len(v) - 1))))]


async def ws_runs(url: str, n: int) -> list[float]:
    out = []
    async with websockets.connect(url, max_size=None) as ws:
        for i in range(n):
            t0 = time.perf_counter()
            await ws.send(json.dumps({"type": "run", "id": str(i), "scenario": {}, "pace": "fast"}))
            while True:
                m = json.loads(await ws.recv())
                if m["type"] == "done" and m["id"] == str(i):
                    break
            out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    n = 50 if "--quick" in sys.argv else 300
    with running_server(timeout=90) as base:  # `python -m app serve` on a free loopback port
        sim = []
        with httpx.Client(base_url=base, timeout=30) as c:
            for _ in range(20):
                c.post("/api/v1/simulate", json={})
            for _ in range(n):
                t0 = time.perf_counter()
                r = c.post("/api/v1/simulate", json={})
                r.json()
                sim.append(time.perf_counter() - t0)
            size = len(r.content)
        ws = asyncio.run(ws_runs(base.replace("http://", "ws://") + "/api/v1/stream", n))
    # serialisation share, in process: simulate vs encode the same result
    sc = Scenario()
    simulate(sc)
    t_sim = statistics.median(_time(lambda: simulate(sc)) for _ in range(200))
    res = simulate(sc)
    t_ser = statistics.median(_time(lambda: dumps(result_payload(res))) for _ in range(200))
    print(json.dumps({
        "simulate_p50_ms": round(statistics.median(sim) * 1e3, 2),
        "simulate_p95_ms": round(pct(sim, 0.95) * 1e3, 2),
        "simulate_response_kib": round(size / 1024, 1),
        "ws_run_p50_ms": round(statistics.median(ws) * 1e3, 2),
        "ws_run_p95_ms": round(pct(ws, 0.95) * 1e3, 2),
        "in_process_simulate_ms": round(t_sim * 1e3, 3),
        "in_process_serialise_ms": round(t_ser * 1e3, 3),
        "serialise_share_of_p50": round(t_ser / statistics.median(sim), 3),
        "requests": n,
    }, indent=2))


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
