"""Dashboard latency in a real browser: slider `input` -> plots and metrics of that run rendered.

Starts the real server on a free loopback port and Debian's chromium, loads the dashboard, then
moves the `plant.tip_mass` slider ~50 times (one change at a time, like a student clicking along
the track) and measures with performance.now() inside the page, from the `input` event to the
moment the page rendered the `done` frame of the run it started (it sets `window.__lastUpdate`
and fires `flexarm:update` then). Also reports input -> `started` (first plot redraw) and a drag:
input events every animation frame for ~1.5 s, where the page must keep up (latest wins).

Prints one JSON object. Target: median <= 100 ms.

    .venv/bin/python benchmarks/bench_dashboard.py [--changes 50] [--no-viewer]

Runs twice: with the 3D view stubbed out (the plots alone) and with the real viser iframe (same
main thread as the page; on a machine without a GPU its software WebGL is what costs).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.support.browser import launch_chromium, viser_frame
from tests.support.servers import running_server

TARGET_MS = 100.0

ONE_CHANGE = """
async ([path, value, timeoutMs]) => {
  const r = document.querySelector(`input[type=range][name="${path}"]`);
  const done = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('timeout')), timeoutMs);
    const on = (ev) => {
      const sent = window.__lastSent;
      if (sent && sent.t >= t0 && ev.detail.id === sent.id) {
        clearTimeout(timer);
        window.removeEventListener('flexarm:update', on);
        resolve(ev.detail);
      }
    };
    window.addEventListener('flexarm:update', on);
  });
  const t0 = performance.now();
  r.value = String(value);
  r.dispatchEvent(new Event('input', {bubbles: true}));
  const upd = await done;
  const st = window.__lastStarted;
  return {
    total: upd.t - t0,
    started: st && st.id === upd.id ? st.t - t0 : null,
    error: upd.error || null,
    n: upd.n || null,
  };
}
"""

DRAG = """
async ([path, lo, hi, ms, timeoutMs]) => {
  const r = document.querySelector(`input[type=range][name="${path}"]`);
  const seq0 = window.__flexarm.run.seq;
  let updates = 0;
  const count = () => { updates++; };
  window.addEventListener('flexarm:update', count);
  const t0 = performance.now();
  let i = 0, last = null;
  while (performance.now() - t0 < ms) {
    const v = lo + (hi - lo) * (0.5 + 0.5 * Math.sin(i / 6));
    last = Number(v.toFixed(3));
    r.value = String(last);
    r.dispatchEvent(new Event('input', {bubbles: true}));
    i++;
    await new Promise((res) => requestAnimationFrame(res));
  }
  const tEnd = performance.now();
  // the final state must be rendered: wait for the update of the last run sent
  const final = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('timeout')), timeoutMs);
    const check = () => {
      const u = window.__lastUpdate, s = window.__lastSent;
      if (u && s && u.id === s.id && s.t >= tEnd - 50) { clearTimeout(timer); resolve(u); }
      else requestAnimationFrame(check);
    };
    check();
  });
  window.removeEventListener('flexarm:update', count);
  return {
    inputs: i,
    runs_sent: window.__flexarm.run.seq - seq0,
    runs_rendered: updates,
    settle_ms: final.t - tEnd,
    final_tip_mass: window.__flexarm.run.current.scenario.plant.tip_mass,
    last_value: last,
    fps_of_updates: updates / (ms / 1000),
  };
}
"""


def pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    k = (len(s) - 1) * q
    f = int(k)
    c = min(f + 1, len(s) - 1)
    return s[f] + (s[c] - s[f]) * (k - f)


def measure(browser: Any, url: str, changes: int, viewer: bool) -> dict[str, Any]:
    """One page: ~`changes` single slider moves, then a drag."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    if not viewer:
        ctx.route("**/viser/**", lambda route: route.fulfill(
            status=200, content_type="text/html", body="<!doctype html><title>stub</title>"))
    page = ctx.new_page()
    page.goto(url + "/", wait_until="load", timeout=30_000)
    page.wait_for_function("window.__lastUpdate && window.__lastUpdate.id === window.__lastSent.id",
                           timeout=30_000)
    if viewer:
        frame = viser_frame(page)
        frame.wait_for_function("() => window.__viserMutable !== undefined", timeout=30_000)
        page.wait_for_timeout(2000)  # the viewer's start-up (shader compilation) is not the slider
    # warm-up: JIT in the browser and the server
    values = [round(0.02 + 0.001 * (i % 50), 3) for i in range(changes + 10)]
    for v in values[:10]:
        page.evaluate(ONE_CHANGE, ["plant.tip_mass", v + 0.0005, 10_000])
    totals: list[float] = []
    starts: list[float] = []
    errors = 0
    for v in values[10:]:
        r = page.evaluate(ONE_CHANGE, ["plant.tip_mass", v, 10_000])
        if r["error"]:
            errors += 1
            continue
        totals.append(r["total"])
        if r["started"] is not None:
            starts.append(r["started"])
        page.wait_for_timeout(30)
    drag = page.evaluate(DRAG, ["plant.tip_mass", 0.02, 0.08, 1500, 10_000])
    info = page.evaluate(
        "({renderer: window.__flexarm.viewer.renderer, software: window.__flexarm.viewer.software})")
    ctx.close()
    return {
        "viewer": "viser iframe (3D rate: auto)" if viewer else "stubbed out",
        "webgl": info["renderer"],
        "software_webgl": info["software"],
        "input_to_rendered_ms": {
            "median": round(statistics.median(totals), 1),
            "p95": round(pct(totals, 0.95), 1),
            "min": round(min(totals), 1),
            "max": round(max(totals), 1),
        },
        "input_to_started_ms": {
            "median": round(statistics.median(starts), 1) if starts else None,
            "p95": round(pct(starts, 0.95), 1) if starts else None,
        },
        "errors": errors,
        "drag": {k: (round(v, 2) if isinstance(v, float) else v) for k, v in drag.items()},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=50)
    ap.add_argument("--no-viewer", action="store_true",
                    help="only measure with the 3D iframe stubbed out")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    out: dict[str, Any] = {"benchmark": "dashboard", "changes": args.changes, "samples_per_run": 1501,
                           "target_median_ms": TARGET_MS}
    with running_server() as url, sync_playwright() as p:
        browser = launch_chromium(p)
        try:
            out["without_3d"] = measure(browser, url, args.changes, viewer=False)
            if not args.no_viewer:
                out["with_3d"] = measure(browser, url, args.changes, viewer=True)
        finally:
            browser.close()
    main_run = out.get("with_3d", out["without_3d"])
    out["median_ms"] = main_run["input_to_rendered_ms"]["median"]
    out["p95_ms"] = main_run["input_to_rendered_ms"]["p95"]
    out["pass"] = all(r["input_to_rendered_ms"]["median"] <= TARGET_MS and r["errors"] == 0
                      for r in (out.get("with_3d"), out["without_3d"]) if r)
    print(json.dumps(out, indent=2))
    return 0 if out["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
