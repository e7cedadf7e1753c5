"""The Analysis view in a real browser: the real loop's margins, the Nyquist curve, the pole
map heatmap (rendered, and a click sets the sliders and runs that cell), the labelled design
view and repeated poles."""

from __future__ import annotations

import math
from typing import Any


def open_analysis(dash: Any) -> None:
    dash.page.click('[data-view="analysis"]')
    dash.page.wait_for_function(
        "() => document.querySelector('[data-actuator=phase_margin_deg]').textContent.endsWith('°')")


def test_real_loop_margins_and_design_view(dash: Any) -> None:
    open_analysis(dash)
    pm = float(dash.page.locator('[data-actuator="phase_margin_deg"]').get_attribute("data-value"))
    assert 36 < pm < 38  # the paper's design, sampled loop broken at the actuator
    gm = float(dash.page.locator('[data-actuator="gain_margin_upper"]').get_attribute("data-value"))
    assert 5.2 < gm < 5.6
    assert dash.page.locator('[data-actuator="stable"]').inner_text() == "yes"
    assert dash.page.locator('[data-actuator="delay_margin_s"]').inner_text().endswith("ms")
    note = dash.page.locator("[data-design-view-note]").inner_text()
    assert note.startswith("Design view") and "imaginary axis" in note
    # the outer design loop's negative phase margin is shown, inside the labelled design view
    outer = dash.page.locator('#margin-table tr[data-margins="outer"] [data-margin="phase_margin"]')
    assert outer.inner_text().startswith("\u2212")
    poles = dash.page.locator("#pole-table [data-pole]").all_inner_texts()
    assert "\u221212 (×3)" in poles and "\u2212110 (×4)" in poles
    # the Nyquist canvas drew something
    assert dash.page.evaluate(
        "() => { const c = document.querySelector('#nyquist-canvas');"
        " const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        " let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0) n++; return n; }") > 1000
    # an unstable inner pole: the real loop says so
    prev = dash.page.locator('[data-actuator="phase_margin_deg"]').inner_text()
    dash.set_slider("controller.inner_pole", 700)
    dash.page.wait_for_function(
        "p => document.querySelector('[data-actuator=phase_margin_deg]').textContent !== p", arg=prev)
    assert dash.page.locator('[data-actuator="stable"]').inner_text() == "no"
    assert "bad" in (dash.page.locator('[data-actuator="stable"]').get_attribute("class") or "")
    assert dash.errors == []


def test_heatmap_renders_and_a_click_sets_the_sliders_and_runs(dash: Any) -> None:
    open_analysis(dash)
    # functions, not expressions: the page's CSP forbids the eval that polls an expression
    dash.page.wait_for_function("() => window.__flexarm.analysis.mapsDone >= 1", timeout=60_000)
    status = dash.page.locator("[data-map-status]").inner_text()
    assert status.startswith("1600 runs") and "stable" in status
    # the canvas shows many colours (a real map, not a blank)
    colours = dash.page.evaluate(
        "() => { const c = document.querySelector('#heatmap-canvas');"
        " const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        " const s = new Set();"
        " for (let i = 0; i < d.length; i += 16) s.add(d[i] << 16 | d[i+1] << 8 | d[i+2]);"
        " return s.size; }")
    assert colours > 50
    data = dash.page.evaluate("window.__flexarm.analysis.map.data")
    assert len(data["x"]) == len(data["y"]) == 40
    # both stable and unstable cells: the boundary is drawn between them
    flat = [v for row in data["stable"] for v in row]
    assert any(flat) and not all(flat)
    # click a stable cell away from the current design
    i, j = next((i, j) for i in range(10, 30) for j in range(5, 35) if data["stable"][i][j]
                and abs(data["x"][j] - 12) > 3)
    centre = dash.page.evaluate(f"window.__flexarm.analysis.heatmap.cellCenter({i}, {j})")
    prev = dash.last_id()
    # a real mouse click at the cell's centre (playwright scrolls the canvas into view)
    dash.page.locator("#heatmap-canvas").click(position={"x": centre["x"], "y": centre["y"]})
    upd = dash.wait_run(prev)
    sc = dash.scenario()
    assert sc["controller"]["outer_pole"] == data["x"][j]
    assert sc["controller"]["inner_pole"] == data["y"][i]
    for path, want in (("controller.outer_pole", data["x"][j]), ("controller.inner_pole", data["y"][i])):
        shown = float(dash.page.locator(f'input[data-num="{path}"]').input_value())
        assert math.isclose(shown, want, rel_tol=1e-6), (path, shown, want)
    # the run is the cell: its metric equals the map's
    assert upd["metrics"]["max_abs_error"] == data["metrics"]["max_abs_error"][i][j]
    assert upd["metrics"]["stable"] is True
    # the marker follows the design (the analysis refreshes for the new poles)
    dash.page.wait_for_function(
        "x => { const m = window.__flexarm.analysis.heatmap.marker; return m && m.x === x; }",
        arg=data["x"][j])
    dash.shot("analysis_pole_map")
    assert dash.errors == [], dash.errors
    assert dash.bad_responses == []


def test_honest_metrics_in_the_page(dash: Any) -> None:
    """Definitions on every metric row, the ideal column explained, 'linearised loop stable',
    and the windup preset's run flagged as outside the beam model and (anti-windup off) wild."""
    dash.page.wait_for_function(
        "() => document.querySelector('[data-metric=stable]').closest('tr').title"
        ".startsWith('Linearised')")
    rows = dash.page.evaluate(
        "() => [...document.querySelectorAll('#metric-rows tr')].map(r => [r.querySelector('th')"
        ".textContent, r.title])")
    assert all(title for _, title in rows), rows
    assert "Linearised loop stable" in [label for label, _ in rows]
    assert dash.page.locator("[data-ideal-help]").inner_text().startswith("Ideal: the same controller")
    assert dash.page.locator('[data-warning="model"]').is_hidden()
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "windup")
    upd = dash.wait_run(prev)
    assert upd["metrics"]["model_valid"] is False and upd["metrics"]["max_abs_error"] > 10
    model = dash.page.locator('[data-warning="model"]')
    assert model.is_visible()
    assert "0.1 rad" in model.inner_text() and "clamped" in model.inner_text()
    # anti-windup: the error falls under a radian; the beam still bends past the model
    prev = dash.last_id()
    dash.page.check('[name="controller.anti_windup"]')
    upd = dash.wait_run(prev)
    assert upd["metrics"]["max_abs_error"] < 1.0
    dash.shot("dashboard_windup")
    assert dash.errors == []
