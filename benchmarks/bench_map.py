"""The pole map and the analysis on this machine: POST /api/v1/map 60 x 60 (the Analysis
view's heatmap) against a real server, the same map in process, and POST /api/v1/analysis.

Starts `python -m app serve` on a free loopback port, warms it, and reports medians and the
spread over repeated requests (the 2-core machine is shared: figures are noisy). Prints JSON.
Usage: python benchmarks/bench_map.py [--quick]
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import httpx

from flexarm_core import MapAxis, Scenario, batch_metrics, loop_analysis, pole_map

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root, for tests/
from tests.support.servers import running_server

X = {"path": "controller.outer_pole", "start": 2.0, "stop": 40.0, "num": 60}
Y = {"path": "controller.inner_pole", "start": 20.0, "stop": 800.0, "num": 60}


def timed(fn, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def summary(v: list[float]) -> dict[str, float]:
    return {"median_s": round(statistics.median(v), 4), "min_s": round(min(v), 4),
            "max_s": round(max(v), 4)}


def main() -> None:
    n = 3 if "--quick" in sys.argv else 10
    base = Scenario()
    x, y = MapAxis(**X), MapAxis(**Y)  # type: ignore[arg-type]
    pole_map(base, x, y, ["max_abs_error"])  # warm the compiled kernels
    t_core = timed(lambda: pole_map(base, x, y, ["max_abs_error"]), n)
    # the same number of runs of the paper's scenario, in the same process and minute: the map's
    # cells cost more (fast inner poles chatter through stick-slip friction events)
    same = [base] * 3600
    t_same = timed(lambda: batch_metrics(same), n)
    t_ana = timed(lambda: loop_analysis(base), 5 * n)
    body = {"base": {}, "x": X, "y": Y, "metrics": ["max_abs_error", "settling_time"]}
    with running_server(timeout=90) as url, httpx.Client(base_url=url, timeout=60) as c:
        for _ in range(2):
            c.post("/api/v1/map", json=body).raise_for_status()
        t_http = timed(lambda: c.post("/api/v1/map", json=body).raise_for_status(), n)
        size = len(c.post("/api/v1/map", json=body).content)
        c.post("/api/v1/analysis", json={}).raise_for_status()
        t_http_ana = timed(lambda: c.post("/api/v1/analysis", json={}).raise_for_status(), 5 * n)
    print(json.dumps({
        "map_60x60_http": summary(t_http),
        "map_60x60_http_runs_per_s": round(3600 / statistics.median(t_http)),
        "map_60x60_response_kib": round(size / 1024, 1),
        "map_60x60_in_process": summary(t_core),
        "paper_scenario_x3600_batch": summary(t_same),
        "map_cost_ratio_to_paper_runs": round(statistics.median(t_core) / statistics.median(t_same), 2),
        "analysis_in_process": summary(t_ana),
        "analysis_http": summary(t_http_ana),
        "repeats": n,
    }, indent=2))


if __name__ == "__main__":
    main()
