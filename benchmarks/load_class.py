"""A class of 30 or 100: many students changing parameters at once, each with the 3D view open.

Starts `python -m app serve` on a free loopback port (or uses --url), then for --seconds:

- --clients websocket clients on /api/v1/stream?tab=<id>, each sending a new run every --interval
  seconds. --values arbitrary (the default): plant.tip_mass and controller.outer_pole drawn at
  full precision within the sliders' ranges, as number boxes and scripts send them (every run a
  fresh controller design); --values slider: a drag, a random walk on the dashboard's slider steps
  (0.001 kg, 0.5 rad/s). --format binary (the default, as the dashboard asks) or json chunks.
  Latest wins on the server: a run still in flight
  when the next one arrives is superseded. Measured: request-to-`done` of the runs that complete,
  the runs superseded (sent, never done), and every error (error frames, malformed or out-of-order
  frames, a done of the wrong id, a dropped socket);
- --tabs viser clients on the /viser/ws/<id> bridge (the same tab ids as the stream clients, so
  every run also plays on its tab's 3D arm), reading frames continuously;
- a probe socket sending `ping` every 0.1 s: the event loop's responsiveness under load.

The server's RSS (VmRSS of /proc/<pid>/status) before, right after and after --idle seconds of
idle, its CPU time over the load, and its threads are reported. Prints JSON; with --check the exit
status is 1 when a target is missed (zero errors, p95 request-to-done <= --p95-target ms, memory
flat: the RSS after idle within --rss-slack MiB of the RSS a third into the load, once the working
set is built; with --passes N the class runs N times and the last pass may add <= slack/4 MiB).
The machine's CPU use by other processes meanwhile is reported too: the figures mean little when
something else is eating the cores.

The server's RSS and CPU include its worker processes (app/workers.py). One load generator stands
in for a class of machines: the server is started with per-client stream and 3D-view limits
raised to the class size (FLEXARM_MAX_STREAMS_PER_CLIENT, FLEXARM_MAX_BRIDGES_PER_CLIENT).

Usage: python benchmarks/load_class.py [--clients 100 --seconds 30 --interval 0.1 --tabs 30
       --p95-target 150 --completed-target 0.9 --check]
tests/lab/test_load.py runs `run_load` in a short form with full frame validation.
"""
from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root, for tests/support

from tests.support.classload import cpu_seconds, machine_busy_seconds, rss_mib, run_load, threads_of
from tests.support.servers import ServerProcess


async def _measured(srv: ServerProcess | None, base_url: str, args: argparse.Namespace) -> dict[str, Any]:
    pid = srv.pid if srv is not None else None
    before = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)} if pid else {}
    cpu0, t0 = (cpu_seconds(pid) if pid else None), time.perf_counter()
    own0 = time.process_time()
    mach0 = machine_busy_seconds()
    timeline: list[float] = []

    async def sample_rss() -> None:  # the server's RSS once a second during the load
        while pid:
            r = rss_mib(pid)
            if r is not None:
                timeline.append(r)
            await asyncio.sleep(1.0)

    sampler = asyncio.ensure_future(sample_rss())
    try:
        out = await run_load(base_url, clients=args.clients, seconds=args.seconds,
                             interval=args.interval, tabs=args.tabs, seed=args.seed,
                             validate=args.validate, values=args.values, fmt=args.format,
                             chunk=args.chunk or None)
    finally:
        sampler.cancel()
    wall = time.perf_counter() - t0
    own = time.process_time() - own0
    out["load_generator_cpu_percent_of_one_core"] = round(100.0 * own / wall, 1)
    mach1 = machine_busy_seconds()
    srv_cpu = ((cpu_seconds(pid) or cpu0) - cpu0) if pid and cpu0 is not None else 0.0
    if mach0 and mach1:
        # the machine is shared: what everything else took meanwhile (it skews the figures)
        busy = mach1[0] - mach0[0]
        steal = mach1[2] - mach0[2]
        # steal: a VM's host running someone else on our cores; it takes capacity from the
        # server as surely as a local process does
        out["machine"] = {"busy_percent_of_one_core": round(100.0 * busy / wall, 1),
                          "steal_percent_of_one_core": round(100.0 * steal / wall, 1),
                          "others_percent_of_one_core": round(
                              100.0 * max(0.0, busy - steal - own - srv_cpu) / wall, 1),
                          "cores": os.cpu_count()}
    server: dict[str, Any] = {}
    if pid:
        cpu1 = cpu_seconds(pid)
        after = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)}
        await asyncio.sleep(args.idle)
        idle = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)}
        # the same class (tab ids) again, dragging other values: a leak would show as RSS growing
        # pass after pass (bounded caches fill up, then stay)
        again = []
        for k in range(1, args.passes):
            m0, w0 = machine_busy_seconds(), time.perf_counter()
            o = await run_load(base_url, clients=args.clients, seconds=args.seconds,
                               interval=args.interval, tabs=args.tabs, seed=args.seed + k,
                               tab_seed=args.seed, values=args.values, fmt=args.format,
                               chunk=args.chunk or None)
            m1 = machine_busy_seconds()
            steal = (round(100.0 * (m1[2] - m0[2]) / (time.perf_counter() - w0), 1)
                     if m0 and m1 else None)  # the host's share varies pass to pass
            again.append({"errors": o["errors"], "p95_ms": o["request_to_done_ms"]["p95"],
                          "completed": o["runs"]["completed"], "rss_mib_after": rss_mib(pid),
                          "steal_percent_of_one_core": steal})
            out["errors"] += o["errors"]
            out["error_samples"] += o["error_samples"][:5]
        if again:
            await asyncio.sleep(args.idle)
            idle["rss_mib_after_all_passes"] = rss_mib(pid)
            out["more_passes"] = again
        runs = out["runs"]
        # what a run costs the server (event loop, 3D view and workers), whatever the machine's
        # load: the figure that sizes a server. Superseded runs are in it too (their requests
        # were parsed and queued; some were computed)
        per_run = {"cpu_ms_per_completed_run": (round(1000.0 * srv_cpu / runs["completed"], 3)
                                                if runs["completed"] else None),
                   "cpu_ms_per_sent_run": (round(1000.0 * srv_cpu / runs["sent"], 3)
                                           if runs["sent"] else None),
                   # runs computed and (partly) sent: the closest to the cost of one run
                   "cpu_ms_per_started_run": (round(1000.0 * srv_cpu / runs["started"], 3)
                                              if runs["started"] else None)}
        server = {**per_run, "before": before, "after": after, "after_idle": idle,
                  "rss_mib_during": {"max": max(timeline, default=None),
                                     "warm": timeline[len(timeline) // 3] if timeline else None,
                                     "every_5s": timeline[::5]},
                  "cpu_percent_of_one_core": (round(100.0 * (cpu1 - cpu0) / wall, 1)
                                              if cpu0 is not None and cpu1 is not None else None),
                  "cores": os.cpu_count()}
    async with httpx.AsyncClient(timeout=10) as http:
        try:
            health = (await http.get(f"{base_url}/healthz")).json()
        except httpx.HTTPError as e:
            health = {"error": repr(e)}
    server["healthz_after"] = health
    out["server"] = server
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=30, help="stream clients (dashboard tabs)")
    ap.add_argument("--seconds", type=float, default=30.0, help="how long they drag")
    ap.add_argument("--interval", type=float, default=0.1, help="seconds between runs of one client")
    ap.add_argument("--tabs", type=int, default=30, help="viser clients (3D views)")
    ap.add_argument("--idle", type=float, default=10.0, help="idle seconds before the last RSS reading")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--passes", type=int, default=1, help="run the class this many times (memory check)")
    ap.add_argument("--validate", action="store_true", help="parse and check every frame")
    ap.add_argument("--url", help="use a running server instead of starting one (no RSS/CPU figures)")
    ap.add_argument("--values", choices=("arbitrary", "slider"), default="arbitrary",
                    help="parameter values: arbitrary floats (number boxes, scripts) or slider steps")
    ap.add_argument("--format", choices=("binary", "json"), default="binary",
                    help="chunk frames asked for (the dashboard asks binary)")
    ap.add_argument("--chunk", type=int, default=4096,
                    help="samples per chunk frame asked (the dashboard asks 4096 at fast pace: "
                         "a default run in one frame); 0: the server's default (100)")
    ap.add_argument("--p95-target", type=float, default=150.0, help="p95 request-to-done target [ms]")
    ap.add_argument("--completed-target", type=float, default=0.9,
                    help="fraction of runs that must complete (not superseded)")
    ap.add_argument("--rss-slack", type=float, default=16.0,
                    help="allowed RSS growth after the warm-up (a third into the load) [MiB]")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)
    if not (1 <= args.clients <= 500 and 0 <= args.tabs <= 500 and 0 < args.seconds <= 600
            and 0.01 <= args.interval <= 10 and 1 <= args.passes <= 10):
        ap.error("clients 1-500, tabs 0-500, seconds (0, 600], interval [0.01, 10], passes 1-10")

    srv = None
    if args.url:
        base_url = args.url.rstrip("/")
    else:
        # one load generator is the whole class: its per-client limits are the class size
        size = str(max(args.clients, args.tabs) + 8)
        srv = ServerProcess(env={"FLEXARM_MAX_STREAMS_PER_CLIENT": size,
                                 "FLEXARM_MAX_BRIDGES_PER_CLIENT": size})
        srv.__enter__()
        base_url = srv.url
    try:
        out = asyncio.run(_measured(srv, base_url, args))
    finally:
        if srv is not None:
            rc = srv.stop()
    out.pop("_streams"), out.pop("_views")
    if srv is not None:
        out["server"]["exit_code"] = rc
        out["server"]["exit_seconds"] = srv.exit_seconds
    p95 = out["request_to_done_ms"]["p95"]
    srv_fig = out["server"]
    rss_ok = True
    if srv is not None and srv_fig["before"].get("rss_mib") and srv_fig["after_idle"].get("rss_mib"):
        # the working set builds up in the first seconds (thread stacks, malloc arenas, socket
        # buffers, the bounded caches); "flat" is what comes after: from a third into the first
        # pass to the end (after idle, after every pass)
        warm = srv_fig["rss_mib_during"]["warm"] or srv_fig["after"]["rss_mib"]
        last = srv_fig["after_idle"].get("rss_mib_after_all_passes") or srv_fig["after_idle"]["rss_mib"]
        srv_fig["rss_mib_growth"] = {"working_set": round(warm - srv_fig["before"]["rss_mib"], 1),
                                     "after_warm_up": round(last - warm, 1)}
        rss_ok = last - warm <= args.rss_slack
        if out.get("more_passes"):
            # several passes: the allocator's high-water mark steps up once more on the second
            # one (new peaks), then it stays; flat = the last pass added at most slack/4
            after = [srv_fig["after"]["rss_mib"], *(p["rss_mib_after"] for p in out["more_passes"])]
            steps = [round(b - a, 1) for a, b in itertools.pairwise(after)]
            srv_fig["rss_mib_growth"]["per_pass"] = steps
            rss_ok = steps[-1] <= args.rss_slack / 4
    out["config"] = {k: getattr(args, k) for k in ("clients", "seconds", "interval", "tabs", "seed",
                                                   "passes", "validate", "values", "format", "chunk")}
    out["targets"] = {"zero_errors": out["errors"] == 0,
                      f"p95_le_{args.p95_target:g}ms": p95 is not None and p95 <= args.p95_target,
                      "memory_flat": rss_ok,
                      f"completed_ge_{args.completed_target:g}": (
                          (out["runs"]["completed_fraction"] or 0.0) >= args.completed_target)}
    out["pass"] = all(out["targets"].values())
    print(json.dumps(out, indent=2))
    return 0 if out["pass"] or not args.check else 1


if __name__ == "__main__":
    sys.exit(main())
