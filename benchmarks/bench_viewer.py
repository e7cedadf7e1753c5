"""The 3D viewer's costs on this machine (the figures tests/app/test_viewer.py used to assert):

- CPU ms of one playback tick with 30 tabs animating at 30 Hz (of the 33 ms period), and bytes
  per client frame;
- how long play() takes to return (it only stores the run: it must not block the event loop);
- the frame lag: how far behind the wall clock the shown sample is when a frame arrives;
- viewer start() and stop() times, and an app shutdown with a client watching.

Prints JSON. Noisy on a shared machine: compare figures measured in one run.
Usage: python benchmarks/bench_viewer.py [--tabs 30]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root, for tests/support

from app.viewer import ArmViewer
from tests.support.servers import viewer_app
from tests.support.viser_client import ViserTestClient, hub_angle


def make_run(duration: float, final: float, n: int) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, duration, n)
    s = t / duration
    theta_m = final * (3 * s**2 - 2 * s**3)
    theta_t = theta_m - 0.05 * s - 0.1 * np.sin(4 * math.pi * s) * (1 - s)
    return {"t": t, "theta_m": theta_m, "theta_t": theta_t, "theta_t_ref": np.full(n, final)}


async def connect(port: int, tab: str) -> ViserTestClient:
    c = await ViserTestClient(f"ws://127.0.0.1:{port}/viser/ws/{tab}").connect()
    await c.wait_for(lambda: c.own("/arm") is not None, 60, "own arm")
    return c


async def tabs_at_once(viewer: ArmViewer, port: int, n_tabs: int) -> dict[str, Any]:
    tabs = [f"bench{i}" for i in range(n_tabs)]
    r = make_run(1.5, 1.0, 751)
    clients = await asyncio.gather(*(connect(port, tab) for tab in tabs))
    s0 = viewer.stats()
    b0 = sum(c.bytes for c in clients)
    play_ms = []
    t_play = time.monotonic()
    for tab in tabs:
        t0 = time.perf_counter()
        viewer.play(tab, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
        play_ms.append(1000 * (time.perf_counter() - t0))
    for c in clients:
        await c.wait_for(lambda c=c: abs(hub_angle(c.own("/arm").wxyz) - 1.0) < 1e-6, 120, "final frame")
    s1 = viewer.stats()
    frames = s1["frames"] - s0["frames"]
    cpu = (s1["frame_ms"] * s1["frames"] - s0["frame_ms"] * s0["frames"]) / max(frames, 1)
    wall = (s1["frame_wall_ms"] * s1["frames"] - s0["frame_wall_ms"] * s0["frames"]) / max(frames, 1)
    client_frames = s1["client_frames"] - s0["client_frames"]
    # lag: elapsed time at arrival minus the time of the sample shown (hub angle -> t by inversion)
    lags = []
    for c in clients[:5]:
        for e in c.updates("/arm", "SetOrientationMessage", since=t_play):
            ang = hub_angle(e.payload)
            shown_t = float(np.interp(ang, r["theta_m"], r["t"]))
            if 0.05 < ang < 0.95:
                lags.append(1000 * ((e.at - t_play) - shown_t))
    await asyncio.gather(*(c.close() for c in clients))
    return {
        "tabs": n_tabs,
        "tick_cpu_ms": round(cpu, 2),
        "tick_wall_ms": round(wall, 2),
        "tick_period_ms": round(1000 / viewer.fps, 1),
        "ticks": frames,
        "bytes_per_client_frame": round((sum(c.bytes for c in clients) - b0) / max(client_frames, 1)),
        "play_call_ms_median": round(statistics.median(play_ms), 3),
        "play_call_ms_max": round(max(play_ms), 3),
        "frame_lag_ms_median": round(statistics.median(lags), 1) if lags else None,
        "frame_lag_ms_max": round(max(lags), 1) if lags else None,
    }


def start_stop(repeat: int = 5) -> dict[str, float]:
    starts, stops = [], []
    for _ in range(repeat):
        v = ArmViewer()
        t0 = time.perf_counter()
        v.start()
        t1 = time.perf_counter()
        v.stop()
        starts.append(t1 - t0)
        stops.append(time.perf_counter() - t1)
    return {"start_ms_median": round(1000 * statistics.median(starts), 1),
            "stop_ms_median": round(1000 * statistics.median(stops), 1)}


def shutdown_with_a_client() -> float:
    cm = viewer_app()
    viewer, _base, port = cm.__enter__()

    async def main() -> float:
        c = await connect(port, "shut")
        viewer.play("shut", *make_run(10.0, 1.0, 501).values())
        await c.wait_for(lambda: len(c.updates("/arm", "SetOrientationMessage")) >= 3, 60, "frames")
        t0 = time.perf_counter()
        await asyncio.to_thread(cm.__exit__, None, None, None)
        took = time.perf_counter() - t0
        await c.close()
        return took

    return round(1000 * asyncio.run(main()), 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tabs", type=int, default=30)
    args = ap.parse_args(argv)
    with viewer_app() as (viewer, _base, port):
        out = asyncio.run(tabs_at_once(viewer, port, args.tabs))
    out.update(start_stop())
    out["app_shutdown_with_a_client_ms"] = shutdown_with_a_client()
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
