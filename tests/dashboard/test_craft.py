"""Dashboard craft in a real browser: accessibility (axe-core, keyboard, text alternatives) and
responsive layouts at a phone, a tablet and a laptop size."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.dashboard.conftest import SCREENSHOTS, WAIT_MS, Page
from tests.support.browser import unavailable as _unavailable
from tests.support.servers import ROOT

AXE = ROOT / "frontend" / "node_modules" / "axe-core" / "axe.min.js"
INVALID = ("() => document.querySelector('input[data-num=\"controller.outer_pole\"]')"
           ".getAttribute('aria-invalid')")
LAYOUTS = {"phone": (390, 844), "tablet": (1024, 768), "laptop": (1440, 900)}


def axe_serious(p: Page) -> list[dict[str, Any]]:
    """axe-core's serious and critical violations on the page as it is now.

    axe is evaluated through the devtools protocol (not a <script> tag), so the page's strict CSP
    stays in force while it runs."""
    if not AXE.exists():
        _unavailable("axe-core is not installed (cd frontend && npm ci)")
    if not p.page.evaluate("() => typeof window.axe === 'object'"):
        p.page.evaluate(AXE.read_text(encoding="utf-8"))
    return p.page.evaluate(
        """async () => {
            const r = await window.axe.run(document, {resultTypes: ['violations']});
            return r.violations.filter(v => v.impact === 'serious' || v.impact === 'critical')
              .map(v => ({id: v.id, impact: v.impact, help: v.help,
                          nodes: v.nodes.slice(0, 5)
                            .map(n => n.target.join(' ') + ' :: ' + n.failureSummary)}));
        }"""
    )


def test_axe_time_response_view(dash: Page) -> None:
    bad = axe_serious(dash)
    assert bad == [], bad


def test_axe_analysis_view(dash: Page) -> None:
    dash.page.click('[role="tab"][data-view="analysis"]')
    # the analysis of this run rendered: its stability verdict is filled in
    dash.page.wait_for_function(
        "() => { const e = document.querySelector('[data-actuator=stable]');"
        " return e && e.textContent.trim() !== '—'; }",
        timeout=WAIT_MS,
    )
    bad = axe_serious(dash)
    assert bad == [], bad


def test_tabs_follow_the_aria_tab_pattern(dash: Page) -> None:
    pg = dash.page
    tabs = pg.evaluate(
        "() => [...document.querySelectorAll('[role=tab]')].map(t => ({view: t.dataset.view,"
        " sel: t.getAttribute('aria-selected'), ti: t.tabIndex, controls: t.getAttribute('aria-controls')}))"
    )
    assert [t["sel"] for t in tabs][:2] == ["true", "false"]
    # roving tabindex: only the selected tab is in the tab order
    assert [t["ti"] for t in tabs][:2] == [0, -1]
    for t in tabs:
        panel = pg.locator(f'#{t["controls"]}')
        assert panel.get_attribute("role") == "tabpanel"
        assert panel.get_attribute("data-panel") == t["view"]
    pg.focus('[role=tab][data-view="response"]')
    pg.keyboard.press("ArrowRight")
    pg.wait_for_function("() => document.activeElement.dataset.view === 'analysis'", timeout=WAIT_MS)
    assert pg.get_attribute('[role=tab][data-view="analysis"]', "aria-selected") == "true"
    assert pg.get_attribute('[role=tab][data-view="analysis"]', "tabindex") == "0"
    assert pg.get_attribute('[role=tab][data-view="response"]', "tabindex") == "-1"
    assert pg.locator('[data-panel="analysis"]').is_visible()
    assert not pg.locator('[data-panel="response"]').is_visible()
    pg.keyboard.press("Home")
    pg.wait_for_function("() => document.activeElement.dataset.view === 'response'", timeout=WAIT_MS)
    assert pg.locator('[data-panel="response"]').is_visible()
    pg.keyboard.press("ArrowLeft")  # wraps round to the last tab
    pg.wait_for_function("() => document.activeElement.getAttribute('aria-selected') === 'true'"
                         " && document.activeElement === [...document.querySelectorAll('[role=tab]')].at(-1)",
                         timeout=WAIT_MS)


def test_focus_is_visible_and_3d_frame_is_one_tab_stop(dash: Page) -> None:
    pg = dash.page
    assert pg.get_attribute("iframe#viewer", "tabindex") == "-1"
    # the focusable wrapper of the 3D frame is one stop, named
    wrap = pg.locator("[data-viewer-wrap]")
    assert wrap.get_attribute("tabindex") == "0"
    assert (wrap.get_attribute("aria-label") or "").strip()
    # a keyboard-focused button shows an outline that is really drawn (not 'none', not 0 px)
    pg.focus('[data-action="replay"]')
    pg.keyboard.press("Shift+Tab")
    pg.keyboard.press("Tab")
    style = pg.evaluate(
        "() => { const s = getComputedStyle(document.activeElement);"
        " return [s.outlineStyle, s.outlineWidth]; }"
    )
    assert style[0] != "none" and float(style[1].rstrip("px")) >= 2, style


def test_invalid_value_reason_is_text(dash: Page) -> None:
    pg = dash.page
    box = pg.locator('input[type=number][data-num="controller.outer_pole"]')
    box.fill("-5")
    box.dispatch_event("change")
    pg.wait_for_function(
        INVALID + " === 'true'",
        timeout=WAIT_MS,
    )
    ids = (box.get_attribute("aria-describedby") or "").split()
    texts = [pg.locator(f"#{i}").inner_text() for i in ids]
    reason = " ".join(texts)
    # the reason names the bound (outer pole must be > 0) and is visible on the page
    assert "must be" in reason and "0" in reason, reason
    assert any(pg.locator(f"#{i}").is_visible() for i in ids)
    box.fill("12")
    box.dispatch_event("change")
    pg.wait_for_function(
        INVALID + " !== 'true'",
        timeout=WAIT_MS,
    )


def test_plots_have_text_alternatives(dash: Page) -> None:
    pg = dash.page
    alts = pg.evaluate(
        "() => [...document.querySelectorAll('[data-plot]')].map(p => {"
        " const id = p.getAttribute('aria-describedby'); const d = id && document.getElementById(id);"
        " return {role: p.getAttribute('role'), label: p.getAttribute('aria-label'),"
        " desc: d ? d.textContent : ''}; })"
    )
    assert len(alts) >= 3
    for a in alts:
        assert a["role"] == "img" and a["label"], a
        assert any(ch.isdigit() for ch in a["desc"]), a  # key values, with numbers
    first = alts[0]["desc"]
    prev = dash.last_id()
    dash.set_slider("reference.moves.0.to", 0.5)
    dash.wait_run(prev)
    pg.wait_for_function(
        "prev => { const p = document.querySelector('[data-plot]');"
        " const d = document.getElementById(p.getAttribute('aria-describedby'));"
        " return d.textContent !== prev; }", arg=first, timeout=WAIT_MS,
    )


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_layouts(browser: Any, server_url: str, name: str) -> None:
    w, h = LAYOUTS[name]
    ctx = browser.new_context(viewport={"width": w, "height": h})
    ctx.set_default_timeout(WAIT_MS)
    ctx.route("**/viser/**", lambda route: route.fulfill(
        status=200, content_type="text/html", body="<!doctype html><title>3D view stub</title>"))
    try:
        p = Page(ctx.new_page(), server_url)
        p.goto("/")
        p.wait_run()
        geo = p.page.evaluate(
            "() => ({sw: document.scrollingElement.scrollWidth, iw: innerWidth,"
            " plots: [...document.querySelectorAll('[data-plot] canvas')]"
            ".map(c => c.getBoundingClientRect().height),"
            " sidebar: document.querySelector('.sidebar').getBoundingClientRect().width,"
            " main: document.querySelector('main').getBoundingClientRect().width})"
        )
        assert geo["sw"] <= geo["iw"], geo  # no sideways scroll
        assert geo["plots"] and min(geo["plots"]) >= 140, geo  # plots of a usable height
        if name == "phone":
            # stacked: controls and plots each take the full width
            assert geo["sidebar"] >= w - 20 and geo["main"] >= w - 20, geo
        else:
            assert geo["main"] >= 0.55 * w, geo
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        shot = SCREENSHOTS / f"layout_{name}_{w}x{h}.png"
        p.page.screenshot(path=str(shot), full_page=False)
        assert Path(shot).stat().st_size > 10_000
        assert p.errors == [], p.errors
    finally:
        ctx.close()
