"""Adaptive GPI in the dashboard (issue 10), in a real Chromium against the real app: the toggle,
the estimate plotted against the true omega_0 with the identification marked, the design kept when
nothing excites the arm, the fixed-vs-adaptive compare view of the unknown_payload preset, the
settings' errors, the share link and the export's reason. Every number read from the page is
checked against REST for the same scenario, and the true omega_0 against sqrt(c / (m L^2))."""

from __future__ import annotations

import math
from typing import Any

import httpx
import pytest

from tests.dashboard.conftest import WAIT_MS, Page
from tests.dashboard.test_craft import axe_serious

ENABLED = 'input[name="controller.adaptive.enabled"]'
ESTIMATE_DONE = ("() => { const e = window.__adaptive && window.__adaptive.estimate;"
                 " return !!(e && e.done && window.__lastUpdate && e.id === window.__lastUpdate.id); }")
COMPARE_READY = ("() => { const c = window.__adaptive && window.__adaptive.compare;"
                 " return !!(c && window.__lastUpdate && c.adaptive.id === window.__lastUpdate.id"
                 " || c && c.fixed.id === (window.__lastUpdate && window.__lastUpdate.id)); }")


def post(p: Page, path: str, body: dict[str, Any]) -> httpx.Response:
    return httpx.post(p.base + path, json=body, timeout=120)


def simulate(p: Page, sc: dict[str, Any]) -> dict[str, Any]:
    r = post(p, "/api/v1/simulate", sc)
    assert r.status_code == 200, r.text
    return dict(r.json())


def true_omega0(sc: dict[str, Any]) -> float:
    """The clamped beam's omega_0 = sqrt(c / (m L^2)) (SPEC 1), independent of the page and core."""
    pl = sc["plant"]
    return math.sqrt(pl["stiffness"] / (pl["tip_mass"] * pl["length"] ** 2))


def turn_on(p: Page) -> dict[str, Any]:
    prev = p.last_id()
    p.page.check(ENABLED)
    p.wait_run(prev)
    p.page.wait_for_function(ESTIMATE_DONE, timeout=WAIT_MS)
    return dict(p.page.evaluate("() => window.__adaptive.estimate"))


def metric_cell(p: Page, key: str) -> dict[str, str]:
    return dict(p.page.evaluate(
        """k => { const e = document.querySelector(`[data-metric="${k}"]`);
                  return {value: e.dataset.value, text: e.textContent.trim()}; }""", key))


def test_toggle_on_plots_the_estimate_against_the_true_omega0(dash: Page) -> None:
    prev = dash.last_id()
    dash.set_slider("plant.tip_mass", 0.06)  # twice the design's 30 g: the estimate must move
    dash.wait_run(prev)
    assert dash.page.locator('[data-card="adaptive-estimate"]').is_hidden()  # fixed: no card
    est = turn_on(dash)
    sc = dash.scenario()
    assert sc["controller"]["adaptive"]["enabled"] is True and sc["plant"]["tip_mass"] == 0.06
    rest = simulate(dash, sc)
    m = rest["metrics"]
    w0 = true_omega0(sc)

    # the plotted estimate is the run's omega0_hat, within 2 % of the true arm's omega_0
    assert est["kind"] == "identified"
    assert est["omega0_hat"] == pytest.approx(m["omega0_estimate"], rel=1e-12)
    assert est["omega0_hat"] == pytest.approx(w0, rel=0.02)
    assert est["true_omega0"] == pytest.approx(w0, rel=1e-12)
    design_w0 = math.sqrt(sc["plant"]["stiffness"] / (0.03 * sc["plant"]["length"] ** 2))
    assert est["design_omega0"] == pytest.approx(design_w0, rel=1e-12)
    # it appears at the sample REST's omega0_hat does, which is identified_at
    first = next(i for i, v in enumerate(rest["omega0_hat"]) if v is not None)
    assert est["first_index"] == first
    assert est["first_t"] == pytest.approx(m["identified_at"], abs=1e-12)
    assert est["identified_at"] == pytest.approx(m["identified_at"], abs=1e-12)
    assert 0.5 < m["identified_at"] <= 0.8  # within 0.3 s of the move's start

    # the marker stands at identified_at on the plot's time axis (0 .. duration) and says so
    marker = dash.page.locator("[data-identified-marker]")
    assert marker.is_visible()
    assert marker.inner_text() == f"identified at {m['identified_at']:.4g} s"
    geo = dash.page.evaluate(
        """() => { const box = (s) => document.querySelector(s).getBoundingClientRect();
                   const m = box('[data-identified-marker]');
                   const o = box('[data-card="adaptive-estimate"] .u-over');
                   return {x: m.left - o.left, w: o.width}; }""")
    t_px = geo["x"] / geo["w"] * sc["duration"]  # the x axis spans the run, 0 .. duration
    assert t_px == pytest.approx(m["identified_at"], abs=2 * sc["duration"] / geo["w"])
    caption = dash.page.inner_text("[data-adaptive-caption]")
    assert f"Identified at t = {m['identified_at']:.4g} s" in caption
    assert f"ω̂0 = {m['omega0_estimate']:.5g} rad/s against the true {w0:.5g} rad/s" in caption

    # the metrics panel: the three estimates with their units, the numbers REST gives
    for key, unit in (("omega0_estimate", "rad/s"), ("tip_mass_estimate", "kg"), ("identified_at", "s")):
        cell = metric_cell(dash, key)
        assert float(cell["value"]) == pytest.approx(m[key], rel=1e-12), key
        assert cell["text"].endswith(unit), cell
    assert m["tip_mass_estimate"] == pytest.approx(0.06, rel=0.04)
    assert dash.errors == []


def test_no_move_keeps_the_design_and_says_why(dash: Page) -> None:
    prev = dash.last_id()
    dash.set_slider("reference.moves.0.to", 0.0)
    dash.wait_run(prev)
    est = turn_on(dash)
    sc = dash.scenario()
    assert sc["reference"]["moves"][0]["to"] == 0.0 and sc["controller"]["adaptive"]["enabled"] is True
    m = simulate(dash, sc)["metrics"]
    assert m["identified_at"] is None and m["omega0_estimate"] is None
    assert est["kind"] == "kept" and est["omega0_hat"] is None and est["identified_at"] is None
    caption = dash.page.inner_text("[data-adaptive-caption]")
    assert "The controller kept its design (ω0 = 14.54 rad/s for 0.03 kg)" in caption
    assert "no excitation" in caption and "the move goes nowhere" in caption
    assert dash.page.locator("[data-identified-marker]").is_hidden()
    cell = metric_cell(dash, "identified_at")
    assert cell["value"] == "null" and cell["text"].startswith("—")  # never identified
    assert dash.errors == []


def test_unknown_payload_preset_opens_the_compare_view(dash: Page) -> None:
    presets = httpx.get(dash.base + "/api/v1/presets", timeout=60).json()["presets"]
    base = next(p["scenario"] for p in presets if p["name"] == "unknown_payload")
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "unknown_payload")
    dash.wait_run(prev)
    dash.page.wait_for_function(COMPARE_READY, timeout=WAIT_MS)
    card = dash.page.locator('[data-card="adaptive-compare"]')
    assert card.is_visible()
    cmp = dash.page.evaluate("() => window.__adaptive.compare")
    # the two runs are the preset with the toggle on and off: same plant, same everything else
    fixed_sc = {**base, "controller": {**base["controller"],
                                       "adaptive": {**base["controller"]["adaptive"], "enabled": False}}}
    assert base["controller"]["adaptive"]["enabled"] is True
    rest = {"adaptive": simulate(dash, base)["metrics"], "fixed": simulate(dash, fixed_sc)["metrics"]}
    for side in ("adaptive", "fixed"):
        got = simulate(dash, cmp[side]["scenario"])["metrics"]
        assert got == rest[side], side  # the page's scenario of each side runs the same as ours
    assert cmp["n"] == 3001

    cells = dash.page.evaluate(
        "() => Object.fromEntries([...document.querySelectorAll('[data-compare]')]"
        ".map(e => [e.dataset.compare + '.' + e.dataset.key, {v: e.dataset.value, text: e.textContent}]))")
    for side in ("fixed", "adaptive"):
        for key in ("overshoot", "settling_time"):
            page_v = float(cells[f"{side}.{key}"]["v"])
            assert page_v == pytest.approx(rest[side][key], rel=1e-12), (side, key)
        assert rest[side]["aborted"] is None  # whole runs: the server's work budget lets both finish
    over_a = float(cells["adaptive.overshoot"]["v"])
    over_f = float(cells["fixed.overshoot"]["v"])
    assert over_a < 2.0 and over_f > 10.0, (over_a, over_f)
    assert float(cells["adaptive.tip_mass_estimate"]["v"]) == pytest.approx(0.09, rel=0.04)
    assert cells["fixed.tip_mass_estimate"]["text"] == "—"  # the fixed design estimates nothing
    assert float(cells["adaptive.settling_time"]["v"]) < float(cells["fixed.settling_time"]["v"])
    summary = dash.page.inner_text("[data-compare-summary]")
    assert f"Overshoot {over_f:.3g} % with the fixed design against {over_a:.3g} % adaptive" in summary

    # another preset closes it; the button opens it again for any scenario
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "paper")
    dash.wait_run(prev)
    assert card.is_hidden()
    dash.page.click('[data-action="adaptive-compare"]')
    dash.page.wait_for_function(
        "() => { const c = window.__adaptive.compare;"
        " return !!(c && c.fixed.id === window.__lastUpdate.id); }",
        timeout=WAIT_MS)
    paper = dash.page.evaluate("() => window.__adaptive.compare")
    assert paper["fixed"]["scenario"]["plant"]["tip_mass"] == 0.03
    # at the design mass adaptive changes the result by little: the overshoots agree closely
    assert paper["adaptive"]["metrics"]["overshoot"] == pytest.approx(
        paper["fixed"]["metrics"]["overshoot"], abs=0.1)
    assert dash.errors == []


def test_invalid_settings_show_the_fields_error(dash: Page) -> None:
    turn_on(dash)
    pg = dash.page
    pg.click('[data-adaptive-settings] summary')
    box = pg.locator('input[data-num="controller.adaptive.min_window"]')
    box.fill("0")  # below the API's bound (ge 0.01)
    why = pg.locator("#ctl-controller-adaptive-min_window-why")
    assert why.inner_text() == ("Shortest window (controller.adaptive.min_window) must be ≥ 0.01 and ≤ 10 s; "
                                "the last valid value (0.25 s) is used")
    assert box.get_attribute("aria-invalid") == "true"
    assert pg.evaluate("() => window.__flexarm.state.values['controller.adaptive.min_window']") == 0.25
    bounds = next(f for f in httpx.get(dash.base + "/api/v1/fields", timeout=60).json()["fields"]
                  if f["path"] == "controller.adaptive.min_window")
    assert bounds["ge"] == 0.01 and bounds["le"] == 10

    # each value in bounds, the pair not: the server's reason, at the field it names
    prev = dash.last_id()
    box.fill("0.3")
    dash.wait_run(prev)
    assert why.inner_text() == ""
    prev = dash.last_id()
    pg.locator('input[data-num="controller.adaptive.max_window"]').fill("0.2")
    upd = dash.wait_run(prev)
    assert upd.get("error"), upd
    bad = pg.evaluate("() => window.__flexarm.scenario()")
    r = post(dash, "/api/v1/simulate", bad)
    assert r.status_code == 422 and r.json()["field"] == "controller.adaptive.max_window", r.text
    max_why = pg.locator("#ctl-controller-adaptive-max_window-why")
    assert max_why.inner_text() == r.json()["detail"]
    assert "must be >= min_window (0.3 s), got 0.2" in max_why.inner_text()
    row_class = pg.locator('[data-ctl="controller.adaptive.max_window"]').get_attribute("class") or ""
    assert "invalid" in row_class.split()
    # fixed: the reason goes with the next accepted run
    prev = dash.last_id()
    pg.locator('input[data-num="controller.adaptive.max_window"]').fill("1")
    dash.wait_run(prev)
    assert max_why.inner_text() == ""


def test_share_link_round_trips_the_toggle(dash: Page, new_page: Any) -> None:
    turn_on(dash)
    pg = dash.page
    pg.click('[data-adaptive-settings] summary')
    prev = dash.last_id()
    pg.locator('input[data-num="controller.adaptive.blend"]').fill("0.2")
    dash.wait_run(prev)
    want = dash.scenario()
    ad = want["controller"]["adaptive"]
    assert ad["enabled"] is True and ad["blend"] == 0.2
    url = pg.evaluate("() => window.__flexarm.shareUrl()")
    assert "controller.adaptive.enabled=1" in url
    other = new_page(viewer=False)
    other.page.goto(url)
    other.wait_run()
    assert other.scenario() == want
    assert other.page.locator(ENABLED).is_checked()
    assert float(other.page.locator('input[data-num="controller.adaptive.blend"]').input_value()) == 0.2
    other.page.wait_for_function(ESTIMATE_DONE, timeout=WAIT_MS)
    assert other.page.locator('[data-card="adaptive-estimate"]').is_visible()
    assert other.errors == []


def test_export_explains_why_an_adaptive_controller_is_not_exported(dash: Page) -> None:
    turn_on(dash)
    pg = dash.page
    pg.click('[data-action="export-controller"]')
    note = pg.locator("[data-export-why]")
    note.wait_for(state="visible", timeout=WAIT_MS)
    r = httpx.post(dash.base + "/api/v1/export?lang=c", json=dash.scenario(), timeout=60)
    assert r.status_code == 422 and r.json()["field"] == "controller.adaptive.enabled"
    assert note.inner_text() == (f"The controller cannot be exported: {r.json()['detail']} "
                                 "(field controller.adaptive.enabled)")
    assert "turn adaptive off to export" in note.inner_text()
    prev = dash.last_id()
    pg.uncheck(ENABLED)
    dash.wait_run(prev)
    assert note.is_hidden()


def test_axe_on_the_adaptive_views(new_page: Any) -> None:
    p = new_page(viewer=False)
    p.goto("/?preset=unknown_payload")
    p.wait_run()
    p.page.wait_for_function(ESTIMATE_DONE, timeout=WAIT_MS)
    p.page.wait_for_function(COMPARE_READY, timeout=WAIT_MS)
    p.page.click('[data-adaptive-settings] summary')
    assert p.page.locator('[data-card="adaptive-compare"]').is_visible()
    assert p.page.locator('[data-card="adaptive-estimate"]').is_visible()
    bad = axe_serious(p)
    assert bad == [], bad
    assert p.errors == []


def test_compare_view_fits_a_phone(browser: Any, server_url: str) -> None:
    ctx = browser.new_context(viewport={"width": 390, "height": 844})
    ctx.set_default_timeout(WAIT_MS)
    ctx.route("**/viser/**", lambda route: route.fulfill(
        status=200, content_type="text/html", body="<!doctype html><title>3D view stub</title>"))
    try:
        p = Page(ctx.new_page(), server_url)
        p.goto("/?preset=unknown_payload")
        p.wait_run()
        p.page.wait_for_function(COMPARE_READY, timeout=WAIT_MS)
        geo = p.page.evaluate(
            "() => ({sw: document.scrollingElement.scrollWidth, iw: innerWidth,"
            " card: document.querySelector('[data-card=\"adaptive-compare\"]').getBoundingClientRect().width,"
            " plot: document.querySelector('[data-card=\"adaptive-compare\"] canvas')"
            ".getBoundingClientRect().width})")
        assert geo["sw"] <= geo["iw"], geo  # no sideways scroll with the comparison open
        assert geo["plot"] >= 200 and geo["plot"] <= geo["card"], geo
        assert p.errors == [], p.errors
    finally:
        ctx.close()


def test_an_exercise_locks_the_toggle_unless_it_is_free(new_page: Any) -> None:
    p = new_page(viewer=False)
    ex = next(e for e in httpx.get(p.base + "/api/v1/exercises", timeout=60).json()
              if e["id"] == "heavy_payload")
    assert "controller.adaptive.enabled" not in ex["free"]  # the lesson is the fixed design
    p.goto("/?exercise=heavy_payload&controller.adaptive.enabled=1")
    p.wait_run()
    assert p.page.locator(ENABLED).is_disabled()
    assert not p.page.locator(ENABLED).is_checked()  # a link cannot switch a locked field on
    assert p.scenario()["controller"]["adaptive"]["enabled"] is False
    assert p.page.locator('input[data-num="controller.adaptive.blend"]').is_disabled()
    assert p.errors == []
