"""Speed as students feel it, in a real browser: slider `input` -> the plots and metrics of that
run drawn, and a 3-s drag.

Starts the real server on a free loopback port and Debian's chromium (software WebGL: no GPU
here), loads the dashboard WITH the 3D view on, waits until the page is quiet (no long task for
a second), then:

- single changes: moves the `plant.tip_mass` slider `--changes` times (one change at a time, as
  a student clicking along the track) and measures inside the page, with performance.now(),
  from the `input` event to the animation frame after the page rendered the `done` frame of the
  run it started (it sets `window.__lastUpdate` and fires `flexarm:update` then; the plots were
  redrawn and the metrics written in that same task, so that frame shows them);
- a drag: an `input` event every animation frame for `--drag-s` seconds, where the page must
  keep up (latest wins: the run drawn at the end is the last value) with no long task over
  50 ms (PerformanceObserver 'longtask', which also sees the same-origin 3D frame's tasks).

`--before REF` also measures the frontend of a git ref (built into a temporary directory and
served in place of app/static by request interception, same server, same browser), so the
figures come with before/after ratios measured in one run: the machine is shared and noisy.

Prints one JSON object. Targets: median <= 50 ms, no long task in the drag.

    .venv/bin/python benchmarks/bench_dashboard.py [--changes 40] [--drag-s 3] [--before REF]
"""

from __future__ import annotations

import argparse
import json
import mimetypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.support.browser import launch_chromium, viser_frame  # noqa: E402
from tests.support.servers import running_server  # noqa: E402

TARGET_MS = 50.0
LONG_TASK_MS = 50.0

# every function below is evaluated by playwright as a function (the page's CSP forbids strings)
OBSERVE = """() => {
  if (window.__bench) return;
  const b = window.__bench = {long: []};
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) b.long.push({t: e.startTime, d: e.duration, name: e.name});
  }).observe({type: 'longtask', buffered: true});
}"""

# quiet: no long task of the page itself (name 'self') for `ms`; the 3D frame's own ones (a
# software-rendered frame can take ~90 ms) go on while the arm is drawn
QUIET = """(ms) => {
  const b = window.__bench;
  const own = b.long.filter((e) => e.name === 'self');
  const last = own.length ? own[own.length - 1] : null;
  const end = last ? last.t + last.d : 0;
  return performance.now() - end > ms
    && window.__lastUpdate && window.__lastSent && window.__lastUpdate.id === window.__lastSent.id;
}"""

ONE_CHANGE = """async ([path, value, timeoutMs]) => {
  const r = document.querySelector(`input[type=range][name="${path}"]`);
  const t0 = performance.now();
  const done = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('timeout')), timeoutMs);
    const on = (ev) => {
      const sent = window.__lastSent;
      if (sent && sent.t >= t0 && ev.detail.id === sent.id) {
        clearTimeout(timer);
        window.removeEventListener('flexarm:update', on);
        resolve({detail: ev.detail, t: performance.now()});
      }
    };
    window.addEventListener('flexarm:update', on);
  });
  r.value = String(value);
  r.dispatchEvent(new Event('input', {bubbles: true}));
  const upd = await done;
  const frame = await new Promise((res) => requestAnimationFrame(() => res(performance.now())));
  const st = window.__lastStarted;
  return {
    total: frame - t0,
    update: upd.t - t0,
    started: st && st.id === upd.detail.id ? st.t - t0 : null,
    error: upd.detail.error || null,
    value: window.__flexarm.run.current.scenario.plant.tip_mass,
  };
}"""

DRAG = """async ([path, lo, hi, ms, timeoutMs]) => {
  const b = window.__bench;
  const r = document.querySelector(`input[type=range][name="${path}"]`);
  const seq0 = window.__flexarm.run.seq;
  let updates = 0;
  const count = () => { updates++; };
  window.addEventListener('flexarm:update', count);
  const n0 = b.long.length;
  const t0 = performance.now();
  let i = 0, last = null, worstGap = 0, prev = t0;
  while (performance.now() - t0 < ms) {
    const v = lo + (hi - lo) * (0.5 + 0.5 * Math.sin(i / 6));
    last = Number(v.toFixed(3));
    r.value = String(last);
    r.dispatchEvent(new Event('input', {bubbles: true}));
    i++;
    await new Promise((res) => requestAnimationFrame(res));
    const now = performance.now();
    worstGap = Math.max(worstGap, now - prev);
    prev = now;
  }
  const tEnd = performance.now();
  // the final state must be drawn: the update of the last run sent, with the last value
  const final = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('timeout')), timeoutMs);
    const check = () => {
      const u = window.__lastUpdate, s = window.__lastSent;
      if (u && s && u.id === s.id && s.t >= tEnd - 100) { clearTimeout(timer); resolve(u); }
      else requestAnimationFrame(check);
    };
    check();
  });
  const tFinal = performance.now();
  window.removeEventListener('flexarm:update', count);
  const long = b.long.slice(n0).filter((e) => e.t + e.d >= t0 && e.t <= tFinal);
  return {
    seconds: ms / 1000,
    inputs: i,
    runs_sent: window.__flexarm.run.seq - seq0,
    runs_rendered: updates,
    settle_ms: tFinal - tEnd,
    final_is_last_value: window.__flexarm.run.current.scenario.plant.tip_mass === last,
    worst_frame_gap_ms: worstGap,
    long_tasks: long.length,
    long_task_max_ms: long.length ? Math.max(...long.map((e) => e.d)) : 0,
    long_task_total_ms: long.reduce((a, e) => a + e.d, 0),
  };
}"""


def pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    k = (len(s) - 1) * q
    f = int(k)
    c = min(f + 1, len(s) - 1)
    return s[f] + (s[c] - s[f]) * (k - f)


def build_ref(ref: str, dest: Path) -> Path:
    """The frontend of git `ref` built into dest/static (node_modules of this worktree)."""
    src = dest / "src"
    src.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "frontend"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    fe = src / "frontend"
    os.symlink(ROOT / "frontend" / "node_modules", fe / "node_modules")
    out = dest / "static"
    subprocess.run(["npx", "vite", "build", "--outDir", str(out), "--emptyOutDir", "--logLevel", "error"],
                   cwd=fe, check=True)
    return out


def serve_static(ctx: Any, base: str, static: Path) -> None:
    """Answer the page and its assets from `static` instead of the server's app/static."""

    def handler(route: Any) -> None:
        path = route.request.url[len(base):].split("?")[0]
        rel = "index.html" if path in ("", "/", "/index.html") else path.lstrip("/")
        f = static / rel
        if not f.is_file():
            route.continue_()
            return
        ctype = mimetypes.guess_type(str(f))[0] or "application/octet-stream"
        route.fulfill(status=200, body=f.read_bytes(), headers={"content-type": ctype})

    ctx.route(lambda url: url.startswith(base) and (url[len(base):].split("?")[0] in ("", "/", "/index.html")
                                                   or url[len(base):].startswith("/assets/")), handler)


def measure(browser: Any, url: str, changes: int, drag_s: float, static: Path | None) -> dict[str, Any]:
    """One page, 3D view on: ~`changes` single slider moves, then a drag."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    if static is not None:
        serve_static(ctx, url, static)
    page = ctx.new_page()
    page.add_init_script(script="try { localStorage.setItem('flexarm.guide.dismissed', '1'); } catch (e) {}")
    page.goto(url + "/", wait_until="load", timeout=60_000)
    page.evaluate(OBSERVE)
    page.wait_for_function(
        "() => window.__lastUpdate && window.__lastSent && window.__lastUpdate.id === window.__lastSent.id",
        timeout=120_000)
    frame = viser_frame(page)
    frame.wait_for_function("() => window.__viserMutable !== undefined", timeout=120_000)
    # the viewer's start-up (shader compilation) is not the slider: wait for a quiet page
    page.wait_for_function(QUIET, arg=1000, timeout=120_000, polling=100)
    values = [round(0.02 + 0.001 * (i % 50), 3) for i in range(changes + 10)]
    for v in values[:10]:  # warm-up: JIT in the browser and the server
        page.evaluate(ONE_CHANGE, ["plant.tip_mass", v + 0.0005, 30_000])
    totals: list[float] = []
    updates: list[float] = []
    starts: list[float] = []
    errors = 0
    for v in values[10:]:
        r = page.evaluate(ONE_CHANGE, ["plant.tip_mass", v, 30_000])
        if r["error"] or abs(r["value"] - v) > 1e-12:
            errors += 1
            continue
        totals.append(r["total"])
        updates.append(r["update"])
        if r["started"] is not None:
            starts.append(r["started"])
        page.wait_for_function(QUIET, arg=100, timeout=60_000, polling=20)
    page.wait_for_function(QUIET, arg=500, timeout=60_000, polling=50)
    drag = page.evaluate(DRAG, ["plant.tip_mass", 0.02, 0.08, drag_s * 1000, 60_000])
    info = page.evaluate(
        "() => ({renderer: window.__flexarm.viewer.renderer, software: window.__flexarm.viewer.software})")
    ctx.close()
    return {
        "frontend": str(static) if static else "this worktree (app/static)",
        "webgl": info["renderer"],
        "software_webgl": info["software"],
        "input_to_drawn_ms": {
            "median": round(statistics.median(totals), 1),
            "p95": round(pct(totals, 0.95), 1),
            "min": round(min(totals), 1),
            "max": round(max(totals), 1),
        },
        "input_to_done_handled_ms": {"median": round(statistics.median(updates), 1)},
        "input_to_started_ms": {"median": round(statistics.median(starts), 1) if starts else None},
        "errors": errors,
        "drag": {k: (round(v, 2) if isinstance(v, float) else v) for k, v in drag.items()},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=40)
    ap.add_argument("--drag-s", type=float, default=3.0)
    ap.add_argument("--before", default=None,
                    help="a git ref whose frontend is measured too, in the same run (ratios)")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    out: dict[str, Any] = {"benchmark": "dashboard", "changes": args.changes, "samples_per_run": 1501,
                           "viewer": "3D on (viser iframe, 3D rate: auto)",
                           "target_median_ms": TARGET_MS, "long_task_ms": LONG_TASK_MS}
    tmp = Path(tempfile.mkdtemp(prefix="bench_dashboard_"))
    try:
        before = build_ref(args.before, tmp) if args.before else None
        with running_server() as url, sync_playwright() as p:
            # the "before" page is answered by request interception, which Chromium's local
            # network access checks treat as a public page talking to loopback: off for both
            browser = launch_chromium(p, ["--disable-features=LocalNetworkAccessChecks"])
            try:
                if before is not None:
                    out["before"] = measure(browser, url, args.changes, args.drag_s, before)
                    out["before"]["ref"] = args.before
                out["now"] = measure(browser, url, args.changes, args.drag_s, None)
            finally:
                browser.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    now = out["now"]
    out["median_ms"] = now["input_to_drawn_ms"]["median"]
    out["p95_ms"] = now["input_to_drawn_ms"]["p95"]
    out["drag_long_tasks"] = now["drag"]["long_tasks"]
    if "before" in out:
        b = out["before"]
        out["ratio_median_now_over_before"] = round(now["input_to_drawn_ms"]["median"]
                                                    / b["input_to_drawn_ms"]["median"], 3)
        out["ratio_drag_long_task_ms_now_over_before"] = (
            round(now["drag"]["long_task_total_ms"] / b["drag"]["long_task_total_ms"], 3)
            if b["drag"]["long_task_total_ms"] else None)
    out["pass"] = (now["input_to_drawn_ms"]["median"] <= TARGET_MS and now["errors"] == 0
                   and now["drag"]["long_tasks"] == 0 and now["drag"]["final_is_last_value"])
    print(json.dumps(out, indent=2))
    return 0 if out["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
