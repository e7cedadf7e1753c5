"""The Disturbances section and the truer arm in a real browser (SPEC 8): loads added and
removed, sent with the run, marked as bands on the plots; the modes listed in Analysis."""

from __future__ import annotations

from typing import Any

BAND_PIXELS = (
    "() => { const c = document.querySelector('#plots canvas');"
    " const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
    " let n = 0; for (let i = 0; i < d.length; i += 4)"
    "   if (Math.abs(d[i] - 191) < 8 && Math.abs(d[i+1] - 135) < 8 && d[i+2] < 8 && d[i+3] > 0)"
    "     n++;"
    " return n; }"
)  # the tip-torque band: amber (191, 135, 0) at low alpha on the transparent canvas


def test_tip_load_preset_rows_run_and_bands(dash: Any) -> None:
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "tip_load")
    upd = dash.wait_run(prev)
    assert upd.get("error") is None
    rows = dash.page.locator(".dist-row")
    assert rows.count() == 2
    sc = dash.scenario()
    assert sc["reference"]["moves"] == []  # held at 0: the move controls add no move
    assert [d["kind"] for d in sc["disturbances"]] == ["tip_torque", "hub_torque"]
    # the outer loop's steady error under the tip load, 2.78 rad per N m
    err = dash.page.evaluate(
        "() => { const b = window.__flexarm.run.current; const t = b.data.t, e = b.data.error;"
        " let k = 0; while (t[k] < 3.9) k++; return e[k]; }")
    assert abs(err + 0.0278) < 0.0278 * 0.02
    assert dash.page.evaluate(BAND_PIXELS) > 500
    # add a load: a row, and the next run carries it
    prev = dash.last_id()
    dash.page.click('[data-action="add-disturbance"]')
    dash.wait_run(prev)
    assert rows.count() == 3 and len(dash.scenario()["disturbances"]) == 3
    # an impulse has no stop field
    prev = dash.last_id()
    dash.page.locator(".dist-row").nth(2).locator('[name="dist-kind"]').select_option("tip_impulse")
    dash.wait_run(prev)
    assert dash.page.locator(".dist-row").nth(2).locator('[name="dist-stop"]').count() == 0
    assert "stop" not in dash.scenario()["disturbances"][2]
    # remove both torques: the bands go
    for _ in range(2):
        prev = dash.last_id()
        dash.page.locator('.dist-row [data-action="remove-disturbance"]').first.click()
        dash.wait_run(prev)
    assert [d["kind"] for d in dash.scenario()["disturbances"]] == ["tip_impulse"]
    assert dash.page.evaluate(BAND_PIXELS) < 50
    assert dash.errors == []


def test_realistic_rod_lists_its_modes_in_analysis(dash: Any) -> None:
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "realistic_rod")
    dash.wait_run(prev)
    dash.page.click('[data-view="analysis"]')
    dash.page.wait_for_function(  # a function, not a string: the page's CSP forbids eval
        "() => document.querySelector('[data-analysis=clamped_frequencies]')"
        ".textContent.includes(',')")
    clamped = dash.page.locator('[data-analysis="clamped_frequencies"]').inner_text()
    assert clamped.split(", ")[:2] == ["14.02", "234.24"]
    assert dash.page.locator('[data-analysis="design_omega0"]').inner_text() == "14.54"
    assert len(dash.page.locator('[data-analysis="free_frequencies"]').inner_text().split(", ")) == 3
    assert dash.errors == []
