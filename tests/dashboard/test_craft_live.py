"""Dashboard craft in a real browser, live: the 3D arm (the viser page in the dashboard's iframe,
on the real viser server behind the app) follows the plots' cursor by hover and by keyboard,
draws its deflection at a chosen scale, has a top view and a legend, and comes back by itself
after the server restarts on the same port; the plots, the metrics, the status line and the
robustness sweep say when what they show is offline or stale.

Every number read from the 3D view is the scene the viser client holds (window.__viserSceneTree:
the messages the server sent; window.__viserMutable: three.js objects), compared with the run's
own arrays (window.__flexarm.run.current) and SPEC 6's cantilever, w(L) = (theta_m - theta_t) L.
Every wait is on a condition."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from tests.dashboard.conftest import VIEWPORT, WAIT_MS, Page
from tests.dashboard.test_craft import axe_serious
from tests.support.browser import viser_frame
from tests.support.ports import free_port
from tests.support.servers import ServerProcess
from tests.support.waiting import wait_until

CLOCK = re.compile(r"t = (-?[0-9.]+) s")
# the arm as the viser client holds it: clock label, hub angle (from the hub frame's quaternion)
# and the beam's points in the hub frame
ARM = """() => {
  const s = window.__viserSceneTree?.getState?.();
  const hub = window.__viserMutable?.nodeRefFromName?.['/arm'];
  if (!s || !s['/clock'] || !s['/arm/beam'] || !hub) return null;
  const q = hub.quaternion;
  return {clock: s['/clock'].message.props.text,
          hub: 2 * Math.atan2(q.z, q.w),
          beam: Array.from(s['/arm/beam'].message.props.points)};
}"""
RUN = """() => { const r = window.__flexarm.run.current; const n = r.filled;
  return {t: Array.from(r.data.t.subarray(0, n)), theta_m: Array.from(r.data.theta_m.subarray(0, n)),
          theta_t: Array.from(r.data.theta_t.subarray(0, n)), dt: r.dt,
          length: r.scenario.plant?.length ?? 0.5}; }"""


def clock_time(text: str) -> float:
    m = CLOCK.search(text)
    assert m, text
    return float(m.group(1))


def arm_state(frame: Any) -> dict[str, Any]:
    st = frame.evaluate(ARM)
    assert st is not None, "the 3D scene has no arm"
    return st


def wait_arm_at(frame: Any, t: float, tol: float) -> dict[str, Any]:
    """Wait until the 3D clock shows a time within ``tol`` of ``t``; the arm then."""
    frame.wait_for_function(
        """([t, tol]) => { const s = window.__viserSceneTree?.getState?.();
          const c = s && s['/clock'] && s['/clock'].message.props.text;
          const m = c && /t = (-?[0-9.]+) s/.exec(c);
          return !!m && Math.abs(Number(m[1]) - t) <= tol; }""",
        arg=[t, tol], timeout=WAIT_MS,
    )
    return arm_state(frame)


def tip_offset(st: dict[str, Any]) -> float:
    """The drawn tip's distance across the beam [m] (hub frame y of the last point)."""
    assert len(st["beam"]) % 3 == 0
    return float(st["beam"][-2])


def check_pose(st: dict[str, Any], run: dict[str, Any], idx: int, scale: float) -> None:
    """The drawn arm is the run's sample idx: hub at theta_m, tip deflected by
    scale * (theta_m - theta_t) L across the beam (SPEC 6's cubic, trailing the hub)."""
    dq = run["theta_m"][idx] - run["theta_t"][idx]
    assert abs(st["hub"] - run["theta_m"][idx]) < 1e-6, (st["hub"], run["theta_m"][idx])
    want = -scale * dq * run["length"]
    got = tip_offset(st)
    assert got == pytest.approx(want, rel=1e-5, abs=1e-7), (got, want)
    # and the tip stays at x = L along the beam (the scale bends across the beam only)
    assert st["beam"][-3] == pytest.approx(run["length"], rel=1e-6)


def bend_peak(run: dict[str, Any]) -> float:
    """The time of the run's largest deflection |theta_m - theta_t| (where the bend shows)."""
    dq = [abs(m - t) for m, t in zip(run["theta_m"], run["theta_t"], strict=True)]
    return float(run["t"][max(range(len(dq)), key=dq.__getitem__)])


def cursor(p: Page) -> dict[str, Any] | None:
    return p.page.evaluate("() => window.__flexarm.viewer.cursor")


def hover_at(p: Page, t: float, plot: int = 0) -> dict[str, Any]:
    """Move the mouse over plot ``plot`` at time t; the cursor the dashboard then holds."""
    box = p.page.evaluate(
        """([i, t]) => { const u = window.__flexarm.plots.plots[i].u;
          const r = u.over.getBoundingClientRect();
          return {x: r.left + u.valToPos(t, 'x'), y: r.top + r.height / 2}; }""", [plot, t])
    p.page.mouse.move(box["x"], box["y"])
    p.page.wait_for_function(
        "t => { const c = window.__flexarm.viewer.cursor; return c && Math.abs(c.t - t) < 0.05; }",
        arg=t, timeout=WAIT_MS)
    c = cursor(p)
    assert c is not None
    return c


def open_live(browser: Any, base: str) -> tuple[Any, Page, Any]:
    """A context, the dashboard with its first run rendered, and its 3D frame with the arm."""
    ctx = browser.new_context(viewport=VIEWPORT)
    ctx.set_default_timeout(WAIT_MS)
    p = Page(ctx.new_page(), base)
    p.goto("/")
    p.wait_run()
    frame = viser_frame(p.page)
    frame.wait_for_function(f"() => ({ARM})() !== null", timeout=WAIT_MS)
    return ctx, p, frame


@pytest.fixture(scope="module")
def live(browser: Any, server_url: str) -> Iterator[tuple[Page, Any]]:
    """One dashboard with its real 3D view for the cursor tests (a software-rendered viser page
    costs a core: one is enough for them all)."""
    ctx, p, frame = open_live(browser, server_url)
    try:
        yield p, frame
    finally:
        ctx.close()


def test_hover_moves_the_arm_to_the_cursor_time(live: tuple[Page, Any]) -> None:
    p, frame = live
    run = p.page.evaluate(RUN)
    c = hover_at(p, bend_peak(run))  # where the beam bends most
    idx = c["idx"]
    assert c["t"] == run["t"][idx]
    st = wait_arm_at(frame, c["t"], run["dt"] / 2 + 5e-4)  # the nearest sample, printed to 1 ms
    assert abs(clock_time(st["clock"]) - c["t"]) <= run["dt"]
    dq = run["theta_m"][idx] - run["theta_t"][idx]
    assert abs(dq) * run["length"] > 1e-3, "pick a time with a visible bend"
    check_pose(st, run, idx, 1.0)
    # a second hover, later: the arm follows again
    c2 = hover_at(p, 2.2, plot=2)
    st2 = wait_arm_at(frame, c2["t"], run["dt"] / 2 + 5e-4)
    check_pose(st2, run, c2["idx"], 1.0)
    assert p.page.inner_text("[data-clock]").startswith(f"t = {c2['t']:.3f}")
    assert p.errors == []


def test_keyboard_cursor_moves_the_arm(live: tuple[Page, Any]) -> None:
    p, frame = live
    run = p.page.evaluate(RUN)
    n = len(run["t"])
    step = max(1, round(n / 100))
    card = p.page.locator('[data-plot="tip"]')
    assert card.get_attribute("tabindex") == "0"
    card.focus()
    p.page.keyboard.press("Home")
    p.page.wait_for_function("() => window.__flexarm.viewer.cursor?.idx === 0", timeout=WAIT_MS)
    for _ in range(40):
        p.page.keyboard.press("ArrowRight")
    p.page.keyboard.press("Shift+ArrowLeft")  # one sample back
    want = 40 * step - 1
    p.page.wait_for_function("i => window.__flexarm.viewer.cursor?.idx === i", arg=want, timeout=WAIT_MS)
    c = cursor(p)
    assert c is not None and c["t"] == run["t"][want]
    st = wait_arm_at(frame, c["t"], run["dt"] / 2 + 5e-4)
    check_pose(st, run, want, 1.0)
    # every plot's cursor moved with it (uPlot cursor sync), and the values are announced
    idxs = p.page.evaluate("() => window.__flexarm.plots.plots.map(p => p.u.cursor.idx)")
    assert set(idxs) == {want}, idxs
    live_text = p.page.inner_text("[data-cursor-live]")
    assert f"{c['t']:.4g}"[:4] in live_text and "tip angle" in live_text


def test_scale_multiplies_the_drawn_deflection(live: tuple[Page, Any]) -> None:
    p, frame = live
    run = p.page.evaluate(RUN)
    c = hover_at(p, bend_peak(run))
    st1 = wait_arm_at(frame, c["t"], run["dt"] / 2 + 5e-4)
    y1 = tip_offset(st1)
    badge = p.page.locator("[data-viewer-scale-badge]")
    assert badge.is_hidden()
    p.page.select_option('select[name="viewer_scale"]', "10")
    frame.wait_for_function(
        "() => (window.__viserSceneTree.getState()['/clock']?.message.props.text ?? '').includes('×10')",
        timeout=WAIT_MS)
    frame.wait_for_function(
        "y => { const b = window.__viserSceneTree.getState()['/arm/beam'].message.props.points;"
        " return Math.abs(b[b.length - 2] - 10 * y) <= 1e-5 * Math.abs(10 * y); }", arg=y1, timeout=WAIT_MS)
    st10 = arm_state(frame)
    assert tip_offset(st10) / y1 == pytest.approx(10.0, rel=1e-5)
    check_pose(st10, run, c["idx"], 10.0)  # the same sample, ten times the run's deflection
    assert "exaggerated" in st10["clock"]
    assert badge.is_visible() and "×10" in badge.inner_text() and "exaggerated" in badge.inner_text()
    p.page.select_option('select[name="viewer_scale"]', "1")
    frame.wait_for_function(
        "() => !(window.__viserSceneTree.getState()['/clock']?.message.props.text ?? '').includes('×')",
        timeout=WAIT_MS)
    assert tip_offset(arm_state(frame)) == pytest.approx(y1, rel=1e-6)
    assert badge.is_hidden()


def test_top_view_and_legend(live: tuple[Page, Any]) -> None:
    p, frame = live
    cam = ("() => { const c = window.__viserMutable.camera;"
           " const d = c.getWorldDirection(c.position.clone());"
           " return {pos: c.position.toArray(), dir: d.toArray()}; }")
    before = frame.evaluate(cam)
    btn = p.page.locator('[data-action="viewer-top"]')
    assert btn.get_attribute("aria-pressed") == "false"
    btn.click()
    assert btn.get_attribute("aria-pressed") == "true"
    # three.js is y-up: viser's +z (the table normal) is three's +y. Top view: 1.35 m above the
    # table, looking straight down
    frame.wait_for_function(
        "() => { const c = window.__viserMutable.camera; const d = c.getWorldDirection(c.position.clone());"
        " return d.y < -0.99; }", timeout=WAIT_MS)
    top = frame.evaluate(cam)
    assert top["pos"] != before["pos"]
    assert before["dir"][1] > -0.9  # the perspective view looked obliquely
    assert max(top["pos"]) == pytest.approx(1.35, abs=0.02)
    btn.click()
    frame.wait_for_function(
        "() => { const c = window.__viserMutable.camera; const d = c.getWorldDirection(c.position.clone());"
        " return d.y > -0.9; }", timeout=WAIT_MS)
    assert btn.get_attribute("aria-pressed") == "false"
    legend = p.page.inner_text(".viewer-legend")
    assert "arm" in legend and "tip mass" in legend and "ghost" in legend and "reference" in legend


def test_cursor_moves_are_latest_wins(live: tuple[Page, Any]) -> None:
    """200 cursor moves inside one task: at most one seek per animation frame leaves the page,
    and the arm ends at the last one."""
    p, frame = live
    run = p.page.evaluate(RUN)
    out = p.page.evaluate(
        """async () => {
          const u = window.__flexarm.plots.plots[1].u; const r = u.over.getBoundingClientRect();
          const s = window.__flexarm.viewer.seeker; const s0 = s.sent, p0 = s.pushed;
          let frames = 0; let counting = true;
          const tick = () => { if (counting) { frames++; requestAnimationFrame(tick); } };
          requestAnimationFrame(tick);
          for (let k = 0; k < 200; k++) {
            const x = r.left + u.valToPos(0.3 + 2.0 * k / 199, 'x');
            u.over.dispatchEvent(new MouseEvent('mousemove',
              {clientX: x, clientY: r.top + r.height / 2, bubbles: true}));
          }
          const burst = {sent: s.sent - s0, pushed: s.pushed - p0};
          for (let i = 0; i < 3; i++) await new Promise(res => requestAnimationFrame(res));
          counting = false;
          return {burst, sent: s.sent - s0, pushed: s.pushed - p0, frames,
                  cursor: window.__flexarm.viewer.cursor};
        }""")
    assert out["pushed"] >= 100, out  # the moves reached the arm's sender...
    assert out["burst"]["sent"] == 0, out  # ...none was sent inside the burst...
    assert 1 <= out["sent"] <= out["frames"] + 1, out  # ...and then at most one per frame
    last = out["cursor"]
    assert last["t"] == pytest.approx(2.3, abs=0.01)
    st = wait_arm_at(frame, last["t"], run["dt"] / 2 + 5e-4)
    check_pose(st, run, last["idx"], 1.0)


def test_rejected_change_marks_plots_and_metrics_stale(dash: Page) -> None:
    """A change the server rejects (a load starting before t = 0: the core's bound, not the
    page's) leaves the previous run on the plots: marked stale, in words, until a run of the
    controls is rendered."""
    pg = dash.page
    assert pg.evaluate("() => window.__marks?.mark ?? null") is None
    prev = dash.last_id()
    pg.click('[data-action="add-disturbance"]')
    dash.wait_run(prev)
    pg.wait_for_function("() => window.__marks?.mark === null", timeout=WAIT_MS)
    start = pg.locator('[data-dist="0"] [name="dist-start"]')
    start.fill("-1")
    start.dispatch_event("change")
    pg.wait_for_function("() => window.__marks?.mark === 'stale'", timeout=WAIT_MS)
    marks = pg.evaluate("() => [...document.querySelectorAll('[data-plot-mark]')]"
                        ".map(e => ({hidden: e.hidden, text: e.textContent}))")
    assert len(marks) >= 5 and all(not m["hidden"] and m["text"].startswith("Stale") for m in marks), marks
    assert "rejected" in marks[0]["text"] and "disturbances.0.start" in marks[0]["text"], marks[0]
    note = pg.locator("[data-metrics-note]")
    assert note.is_visible() and "Stale" in note.inner_text()
    # the card's name says it too (the plot is an image to assistive technology)
    assert "Stale" in (pg.get_attribute('[data-plot="tip"]', "aria-label") or "")
    # the status line says the run was rejected, beside a dot that is not green
    assert "rejected" in pg.inner_text("[data-status-text]")
    assert pg.get_attribute("[data-status]", "data-status") == "error"
    bad = axe_serious(dash)  # the marks are readable (contrast) and named
    assert bad == [], bad
    prev = dash.last_id()
    start.fill("1")
    start.dispatch_event("change")
    dash.wait_run(prev)
    pg.wait_for_function("() => window.__marks?.mark === null", timeout=WAIT_MS)
    assert pg.locator("[data-plot-mark]").first.is_hidden()
    assert pg.locator("[data-metrics-note]").is_hidden()
    assert not (pg.get_attribute('[data-plot="tip"]', "aria-label") or "").endswith(")")


def sweep_done(p: Page) -> None:
    p.page.wait_for_function(
        "() => (document.querySelector('[data-sweep-status]').textContent || '').startsWith('done')"
        " && !window.__flexarm.analysis.sweepJob", timeout=WAIT_MS)


def new_sweep(p: Page, action: str) -> None:
    """Click ``action`` and wait for a new sweep to be rendered (a 7-run sweep may be done
    before a wait for it to be running would look)."""
    p.page.evaluate("() => { window.__prevSweep = window.__flexarm.analysis.sweep ?? null; }")
    p.page.click(f'[data-action="{action}"]')
    p.page.wait_for_function(
        "() => window.__flexarm.analysis.sweep && window.__flexarm.analysis.sweep !== window.__prevSweep",
        timeout=WAIT_MS)
    sweep_done(p)


def sweep_columns(p: Page) -> list[list[float | None]]:
    return p.page.evaluate("() => window.__flexarm.analysis.sweepPlot.data.map(c => Array.from(c))")


def test_sweep_goes_stale_reruns_and_keeps_one_for_comparison(dash: Page) -> None:
    pg = dash.page
    pg.click('[role="tab"][data-view="analysis"]')
    sweep_done(dash)  # the first sweep runs by itself on the first visit
    pg.fill('[name="sweep_n"]', "7")
    new_sweep(dash, "sweep")  # the 7-point sweep
    first = sweep_columns(dash)
    assert len(first[0]) == 7
    stale = pg.locator("[data-sweep-stale]")
    assert stale.is_hidden()
    # only the swept field changes: the sweep stays current
    dash.set_slider("plant.tip_mass", 0.05)
    assert stale.is_hidden()
    # a controller change: greyed, labelled stale (naming the field), status no longer "done"
    dash.set_slider("controller.outer_pole", 16)
    pg.wait_for_function("() => document.querySelector('#sweep-plot').classList.contains('stale')",
                         timeout=WAIT_MS)
    assert stale.is_visible()
    assert "controller.outer_pole" in stale.inner_text() and "Stale" in stale.inner_text()
    assert "stale" in pg.inner_text("[data-sweep-status]")
    opacity = pg.evaluate("() => getComputedStyle(document.querySelector('#sweep-plot canvas')).opacity")
    assert float(opacity) < 0.6
    bad = axe_serious(dash)
    assert bad == [], bad
    # keep it for comparison, then re-run for the new controls
    pg.click('[data-action="sweep-keep"]')
    new_sweep(dash, "sweep-rerun")
    assert stale.is_hidden()
    assert not pg.evaluate("() => document.querySelector('#sweep-plot').classList.contains('stale')")
    cols = sweep_columns(dash)
    x, line, kept = cols[0], cols[1], cols[4]
    assert len(x) == 7  # the same tip masses: one x axis
    assert all(v is not None for v in line) and all(v is not None for v in kept)
    assert kept == first[1]  # the kept curve is the first sweep's, unchanged
    assert any(a is not None and b is not None and abs(a - b) > 1e-9 * max(abs(a), 1e-12)
               for a, b in zip(line, kept, strict=True))
    legend = pg.inner_text("[data-sweep-legend]")
    assert "this sweep" in legend and "kept sweep" in legend and "controller.outer_pole" in legend
    assert "kept sweep" in pg.inner_text("#sweep-plot .u-legend")
    assert dash.errors == []


def status(p: Page) -> dict[str, str]:
    return p.page.evaluate(
        "() => { const s = document.querySelector('[data-status]');"
        " return {kind: s.dataset.status, conn: s.dataset.conn,"
        " text: s.querySelector('[data-status-text]').textContent,"
        " dot: getComputedStyle(s.querySelector('.dot')).backgroundColor}; }")


GREEN = "rgb(26, 127, 55)"  # --good


def test_server_restart_reconnects_stream_and_3d_view(browser: Any) -> None:
    port = free_port()
    srv = ServerProcess(port=port)
    srv2: ServerProcess | None = None
    ctx = None
    try:
        srv.wait_healthy()
        ctx, p, frame = open_live(browser, srv.url)
        run = p.page.evaluate(RUN)
        c = hover_at(p, 1.0)
        wait_arm_at(frame, c["t"], run["dt"] / 2 + 5e-4)
        assert status(p)["conn"] == "connected"
        srv.stop()
        # the status says what is true, in words, and never with a green dot
        p.page.wait_for_function(
            "() => ['reconnecting', 'offline']"
            ".includes(document.querySelector('[data-status]').dataset.conn)",
            timeout=WAIT_MS)
        s = status(p)
        assert ("reconnecting" in s["text"] or "offline" in s["text"]) and s["dot"] != GREEN, s
        p.page.wait_for_function(
            "() => document.querySelector('[data-status]').dataset.conn === 'offline'", timeout=WAIT_MS)
        s = status(p)
        assert s["text"].startswith("offline") and s["dot"] != GREEN, s
        # the plots and the metrics say they show the last run received
        p.page.wait_for_function("() => window.__marks?.mark === 'offline'", timeout=WAIT_MS)
        marks = p.page.evaluate("() => [...document.querySelectorAll('[data-plot-mark]')]"
                                ".map(e => e.hidden ? '' : e.textContent)")
        assert marks and all(m.startswith("Offline") for m in marks), marks
        assert "Offline" in p.page.inner_text("[data-metrics-note]")
        assert p.page.locator("[data-viewer-offline]").is_visible()  # the frozen 3D view says so
        # Replay while offline does not pretend to play
        p.page.click('[data-action="replay"]')
        p.page.wait_for_function(
            "() => { const t = document.querySelector('[data-toast]');"
            " return !t.hidden && t.textContent === 'Not connected'; }",
            timeout=WAIT_MS)
        prev = p.last_id()
        srv2 = ServerProcess(port=port)
        srv2.wait_healthy()
        # the stream reconnects, the controls' run is asked again and rendered
        p.page.wait_for_function(
            "() => document.querySelector('[data-status]').dataset.conn === 'connected'", timeout=WAIT_MS)
        p.wait_run(prev)
        p.page.wait_for_function("() => window.__marks?.mark === null", timeout=WAIT_MS)
        s = status(p)
        assert s["text"].startswith("connected"), s
        assert p.page.locator("[data-viewer-offline]").is_hidden()
        # the 3D client reconnected by itself to the new server's viser (a client of this tab)
        tab = p.page.evaluate("window.__tabId")
        url = srv2.url
        wait_until(lambda: (httpx.get(f"{url}/healthz").json().get("viewer") or {}).get("clients", 0) >= 1,
                   WAIT_MS / 1000, "the 3D view's client on the restarted server")
        # the new server played the re-asked run to its end on the new arm
        end = run["t"][-1]
        wait_arm_at(frame, end, 1e-3)
        # Replay plays it again: the clock goes back, then ends at the end again
        p.page.evaluate("() => { window.__lastReplay = null; }")
        p.page.click('[data-action="replay"]')
        p.page.wait_for_function("() => window.__lastReplay !== null", timeout=WAIT_MS)
        frame.wait_for_function(
            "end => { const c = window.__viserSceneTree.getState()['/clock']?.message.props.text;"
            " const m = c && /t = (-?[0-9.]+) s/.exec(c); return !!m && Number(m[1]) < end - 0.2; }",
            arg=end, timeout=WAIT_MS)
        wait_arm_at(frame, end, 1e-3)
        # and the cursor drives the new server's arm
        c2 = hover_at(p, 1.3)
        st = wait_arm_at(frame, c2["t"], run["dt"] / 2 + 5e-4)
        check_pose(st, p.page.evaluate(RUN), c2["idx"], 1.0)
        assert tab == p.page.evaluate("window.__tabId")
    finally:
        if ctx is not None:
            ctx.close()
        srv.stop()
        if srv2 is not None:
            srv2.stop()
