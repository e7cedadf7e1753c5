"""The dashboard in a real browser against the real server."""

from __future__ import annotations

import json
import math
import time
import urllib.request
from typing import Any

from tests.support.browser import viser_frame

SIGNALS = ["t", "theta_t_ref", "theta_t", "theta_m_ref", "theta_mr", "theta_m", "error", "u", "gamma"]
CONTROL_PATHS = [
    "controller.outer_pole", "controller.inner_pole", "controller.design_tip_mass", "plant.tip_mass",
    "plant.coulomb_friction", "sensors.torque_noise", "sensors.encoder_resolution", "reference.moves.0.to",
    "reference.moves.0.duration", "duration", "sample_time", "plant.voltage_limit",
]
METRICS = ["max_abs_error", "rms_error", "final_error", "overshoot", "settling_time", "peak_voltage",
           "saturated_fraction", "peak_torque", "stable", "spectral_radius"]


def metric_values(page: Any) -> dict[str, str]:
    return page.evaluate(
        "() => Object.fromEntries([...document.querySelectorAll('[data-metric]')]"
        ".map(e => [e.dataset.metric, e.dataset.value]))"
    )


def canvas_fingerprints(page: Any) -> list[str]:
    return page.evaluate(
        "() => [...document.querySelectorAll('[data-plot] canvas')].map(c => c.toDataURL().slice(-200))"
    )


def test_loads_without_console_errors(new_page: Any) -> None:
    p = new_page()
    p.goto("/")
    upd = p.wait_run()
    assert upd["n"] == 1501  # the paper's 3 s at 2 ms
    # every control is there, slider named after its field path, with a number box in sync
    for path in CONTROL_PATHS:
        slider = p.page.locator(f'input[type=range][name="{path}"]')
        assert slider.count() == 1, path
        box = p.page.locator(f'input[type=number][data-num="{path}"]')
        assert math.isclose(float(box.input_value()), float(slider.input_value()), rel_tol=1e-6), path
    for sel in ['[name="lock_mass"]', 'select[name="preset"]', '[data-action="reset"]',
                'select[name="controller.discretization"]', '[name="controller.anti_windup"]']:
        assert p.page.locator(sel).count() == 1, sel
    # presets from the API, each with its description
    opts = p.page.evaluate(
        "() => [...document.querySelectorAll('select[name=preset] option')].map(o => [o.value, o.title])"
    )
    names = [o[0] for o in opts]
    for want in ("paper", "heavy_payload", "high_friction", "noisy_sensors", "aggressive_poles"):
        assert want in names
    assert all(o[1] for o in opts)
    assert p.page.locator("[data-preset-desc]").inner_text().strip()
    # metrics with units, the controllers as in the paper's (29) and (31)
    vals = metric_values(p.page)
    for m in METRICS:
        assert vals[m] not in (None, ""), m
    assert "rad" in p.page.locator('[data-metric="max_abs_error"]').inner_text()
    assert p.page.locator('[data-controller="outer"]').inner_text() == "(1.044 s \u2212 27.82)/(s + 36)"
    inner = p.page.locator('[data-controller="inner"]').inner_text()
    assert inner.startswith("(1.08e3 s² + 8.71e4 s + 2.39e6)/(s (s + 424.85))"), inner
    assert p.page.locator('[data-warning="unstable"]').is_hidden()
    assert p.page.locator('[data-warning="saturating"]').is_hidden()
    # five uPlot plots filled with the whole run
    assert p.page.locator("[data-plot] .uplot").count() == 5
    filled = p.page.evaluate("window.__flexarm.run.current.filled")
    assert filled == 1501
    # the ideal overlay arrived (POST /simulate)
    p.page.wait_for_function("() => document.querySelector('[data-ideal=max_abs_error]').textContent !== '—'")
    time.sleep(1.0)  # let the 3D frame settle and anything late be logged
    p.shot("dashboard_load")
    assert p.errors == [], p.errors
    assert p.bad_responses == [], p.bad_responses


def test_tip_mass_slider_starts_a_run(dash: Any) -> None:
    before_metrics = metric_values(dash.page)
    before_plots = canvas_fingerprints(dash.page)
    prev = dash.last_id()
    dash.set_slider("plant.tip_mass", 0.07)
    upd = dash.wait_run(prev)
    assert dash.scenario()["plant"]["tip_mass"] == 0.07
    assert dash.scenario()["controller"]["design_tip_mass"] == 0.03  # not locked
    assert dash.page.locator('input[data-num="plant.tip_mass"]').input_value() == "0.070"
    after = metric_values(dash.page)
    assert after["max_abs_error"] != before_metrics["max_abs_error"]
    assert float(after["max_abs_error"]) == upd["metrics"]["max_abs_error"]
    assert float(after["max_abs_error"]) > float(before_metrics["max_abs_error"])
    dash.page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    after_plots = canvas_fingerprints(dash.page)
    assert sum(a != b for a, b in zip(before_plots, after_plots, strict=True)) >= 3
    assert dash.errors == []


def test_drag_latest_wins(dash: Any) -> None:
    """A burst of input events: no queue, the page ends on the last value."""
    prev = dash.last_id()
    dash.page.evaluate(
        """() => {
            const r = document.querySelector('input[type=range][name="controller.outer_pole"]');
            for (let i = 0; i < 40; i++) {
                r.value = String(10 + i * 0.5);
                r.dispatchEvent(new Event('input', {bubbles: true}));
            }
        }"""
    )
    dash.wait_run(prev)
    time.sleep(0.3)
    assert dash.scenario()["controller"]["outer_pole"] == 29.5
    sent = dash.page.evaluate("window.__flexarm.run.seq")
    assert sent <= 3  # one run per animation frame at most, not 40


def test_number_box_and_lock(dash: Any) -> None:
    box = dash.page.locator('input[data-num="controller.inner_pole"]')
    prev = dash.last_id()
    box.fill("150")
    dash.wait_run(prev)
    assert dash.scenario()["controller"]["inner_pole"] == 150
    assert dash.page.locator('input[type=range][name="controller.inner_pole"]').input_value() == "150"
    # out of the API bounds: flagged, not sent
    seq = dash.page.evaluate("window.__flexarm.run.seq")
    dash.page.locator('input[data-num="plant.tip_mass"]').fill("-1")
    time.sleep(0.2)
    assert dash.page.locator('[data-ctl="plant.tip_mass"]').get_attribute("class").count("invalid") == 1
    assert dash.page.evaluate("window.__flexarm.run.seq") == seq
    # lock: the design mass follows the true one
    prev = dash.last_id()
    dash.page.check('[name="lock_mass"]')
    dash.wait_run(prev)
    prev = dash.last_id()
    dash.set_slider("plant.tip_mass", 0.05)
    dash.wait_run(prev)
    sc = dash.scenario()
    assert sc["plant"]["tip_mass"] == 0.05 and sc["controller"]["design_tip_mass"] == 0.05
    assert dash.page.locator('input[type=range][name="controller.design_tip_mass"]').is_disabled()


def test_preset_changes_the_controls(dash: Any) -> None:
    presets = json.load(urllib.request.urlopen(f"{dash.base}/api/v1/presets", timeout=10))["presets"]
    heavy = next(p for p in presets if p["name"] == "heavy_payload")
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "heavy_payload")
    dash.wait_run(prev)
    want_m = heavy["scenario"]["plant"]["tip_mass"]
    assert float(dash.page.locator('input[type=range][name="plant.tip_mass"]').input_value()) == want_m
    assert float(dash.page.locator('input[data-num="plant.tip_mass"]').input_value()) == want_m
    duration = float(dash.page.locator('input[data-num="duration"]').input_value())
    assert duration == heavy["scenario"]["duration"]
    assert dash.page.locator("[data-preset-desc]").inner_text() == heavy["description"]
    assert dash.scenario()["plant"]["tip_mass"] == want_m
    # aggressive poles saturate: the warning shows
    prev = dash.last_id()
    dash.page.select_option('select[name="preset"]', "aggressive_poles")
    upd = dash.wait_run(prev)
    assert upd["metrics"]["saturated_fraction"] > 0
    assert dash.page.locator('[data-warning="saturating"]').is_visible()
    dash.shot("dashboard_saturating")
    # reset to paper
    prev = dash.last_id()
    dash.page.click('[data-action="reset"]')
    dash.wait_run(prev)
    assert dash.page.locator('select[name="preset"]').input_value() == "paper"
    assert float(dash.page.locator('input[data-num="controller.outer_pole"]').input_value()) == 12
    assert dash.page.locator('[data-warning="saturating"]').is_hidden()


def test_unstable_warning(dash: Any) -> None:
    prev = dash.last_id()
    dash.set_slider("plant.tip_mass", 0.2)  # far heavier than designed for: see the sweep
    dash.set_slider("controller.outer_pole", 3)
    upd = dash.wait_run(prev)
    warn = dash.page.locator('[data-warning="unstable"]')
    assert warn.is_visible() == (upd["metrics"]["stable"] is False)


def test_csv_download(dash: Any, tmp_path: Any) -> None:
    prev = dash.last_id()
    dash.set_slider("duration", 2.0)
    upd = dash.wait_run(prev)
    with dash.page.expect_download(timeout=120_000) as dl:
        dash.page.click('[data-action="csv"]')
    path = tmp_path / "run.csv"
    dl.value.save_as(path)
    # the commented metadata header (tests/dashboard/test_craft_data.py checks it) is skipped,
    # the header row's units dropped: name [unit] -> name
    lines = [ln for ln in path.read_text().strip().split("\n") if not ln.startswith("#")]
    lines[0] = ",".join(h.split(" [")[0] for h in lines[0].split(","))
    assert lines[0] == ",".join(SIGNALS)
    assert len(lines) == upd["n"] + 1 == 1001 + 1
    first, last = (list(map(float, row.split(","))) for row in (lines[1], lines[-1]))
    assert first[0] == 0.0 and math.isclose(last[0], 2.0)
    # same numbers as the server's own CSV of this scenario
    body = json.dumps(dash.scenario()).encode()
    req = urllib.request.Request(f"{dash.base}/api/v1/simulate?format=csv", data=body,
                                 headers={"Content-Type": "application/json"})
    server = urllib.request.urlopen(req, timeout=20).read().decode().strip().split("\n")
    assert len(server) == len(lines)
    # the server's CSV carries every signal (also the measured ones); the page's the plotted ones
    scol = {name: float(v) if v else math.nan
            for name, v in zip(server[0].split(","), server[-1].split(","), strict=True)}
    assert set(lines[0].split(",")) <= set(scol)
    assert all(math.isclose(scol[name], b, rel_tol=5.000001e-9, abs_tol=1e-12)  # 9 digits
               for name, b in zip(lines[0].split(","), last, strict=True))
    # and the scenario as JSON
    with dash.page.expect_download(timeout=120_000) as dj:
        dash.page.click('[data-action="json"]')
    jpath = tmp_path / "scenario.json"
    dj.value.save_as(jpath)
    assert json.loads(jpath.read_text())["scenario"]["duration"] == 2.0


def test_pin_and_compare(dash: Any) -> None:
    assert dash.page.locator('[data-delta="max_abs_error"]').inner_text() == ""
    dash.page.click('[data-action="pin"]')
    assert dash.page.locator("[data-baseline-chip]").is_visible()
    assert dash.page.locator('[data-delta="max_abs_error"]').inner_text() == "="
    prev = dash.last_id()
    dash.set_slider("plant.tip_mass", 0.06)
    dash.wait_run(prev)
    delta = dash.page.locator('[data-delta="max_abs_error"]')
    assert delta.is_visible()
    assert delta.inner_text().startswith("+")
    assert "worse" in (delta.get_attribute("class") or "")
    assert delta.inner_text().endswith(" worse")  # in words too, not by colour alone
    for m in METRICS:
        assert dash.page.locator(f'[data-delta="{m}"]').count() == 1
    # the baseline is drawn: its series are shown in the legends
    shown = dash.page.evaluate(
        "() => [...document.querySelectorAll('[data-plot] .u-legend .u-series')]"
        ".filter(e => e.textContent.includes('baseline') && !e.classList.contains('u-off')).length"
    )
    assert shown == 5
    dash.shot("dashboard_compare")
    dash.page.click('[data-action="clear-baseline"]')
    assert dash.page.locator('[data-delta="max_abs_error"]').inner_text() == ""
    assert dash.page.locator("[data-baseline-chip]").is_hidden()


def test_share_url_restores_the_state(dash: Any, new_page: Any) -> None:
    prev = dash.last_id()  # before the change: its run may be done before the next call
    dash.page.select_option('select[name="preset"]', "high_friction")
    dash.wait_run(prev)
    prev = dash.last_id()
    dash.set_slider("controller.outer_pole", 15.5)
    dash.set_slider("reference.moves.0.to", -0.75)
    dash.page.select_option('select[name="controller.discretization"]', "zoh")
    dash.page.check('[name="controller.anti_windup"]')
    dash.page.locator('input[data-num="sensors.torque_noise"]').fill("0.0025")
    dash.wait_run(prev)
    time.sleep(0.3)
    want = dash.scenario()
    dash.page.click('[data-action="share"]')
    url = dash.page.locator('[data-action="share"]').get_attribute("data-share-url")
    assert url and url.startswith(dash.base)
    other = new_page(viewer=False)
    other.page.goto(url)
    other.wait_run()
    assert other.scenario() == want
    assert other.page.locator('select[name="preset"]').input_value() == "high_friction"
    assert other.page.locator('select[name="controller.discretization"]').input_value() == "zoh"
    assert other.page.locator('[name="controller.anti_windup"]').is_checked()
    assert float(other.page.locator('input[data-num="controller.outer_pole"]').input_value()) == 15.5
    assert float(other.page.locator('input[type=range][name="reference.moves.0.to"]').input_value()) == -0.75
    assert other.errors == []


def test_viser_iframe_per_tab(new_page: Any) -> None:
    a, b = new_page(), new_page()
    a.goto("/")
    b.goto("/")
    a.wait_run()
    b.wait_run()
    ids = [p.page.evaluate("window.__tabId") for p in (a, b)]
    assert ids[0] != ids[1]
    for p, tab in zip((a, b), ids, strict=True):
        src = p.page.locator("iframe#viewer").get_attribute("src")
        assert src == f"/viser/?tab={tab}"
        frame = viser_frame(p.page)
        frame.wait_for_function("() => window.__viserMutable !== undefined", timeout=120_000)
    # a reload keeps the tab's id (sessionStorage), so its 3D scene follows it
    a.page.reload()
    a.wait_run()
    assert a.page.evaluate("window.__tabId") == ids[0]
    # replay: the server answers with a replay frame and the time cursor restarts
    a.page.click('[data-action="replay"]')
    a.page.wait_for_function("() => window.__lastReplay", timeout=120_000)
    assert a.errors == [] and b.errors == []


def test_analysis_view(dash: Any) -> None:
    dash.page.click('[data-view="analysis"]')
    sr = dash.page.locator('[data-analysis="spectral_radius"]')
    dash.page.wait_for_function(
        "() => document.querySelector('[data-analysis=spectral_radius]').textContent !== '—'")
    first = float(sr.inner_text())
    assert 0 < first < 1
    pm = dash.page.locator('#margin-table tr[data-margins="inner"] [data-margin="phase_margin"]')
    assert pm.inner_text().endswith("°")
    # poles follow the sliders
    old = sr.inner_text()
    dash.set_slider("controller.outer_pole", 30)
    dash.page.wait_for_function(
        "old => document.querySelector('[data-analysis=spectral_radius]').textContent !== old",
        arg=old)
    dash.page.check('[name="pole_plane"][value="z"]')
    # robustness sweep over the tip mass through the batch API
    dash.page.fill('[name="sweep_n"]', "9")
    dash.page.click('[data-action="sweep"]')
    dash.page.wait_for_function(
        "() => document.querySelector('[data-sweep-status]').textContent.startsWith('done')", timeout=120_000)
    prog = dash.page.evaluate(
        "() => { const p = document.querySelector('#sweep-progress'); return [p.value, p.max]; }")
    assert prog == [9, 9]
    assert dash.page.evaluate("window.__flexarm.run.latestScenario.controller.outer_pole") == 30
    dash.shot("dashboard_analysis")
    assert dash.errors == []
