"""Dashboard data craft in a real browser against the real server: the CSV's metadata, units and
precision; run JSON export and import (and a bad file's error); the share link's view, baseline
and sweep settings; the baseline chip's changes; the first-visit guide; the RMS-voltage metric;
the envelope trace mode."""

from __future__ import annotations

import json
import math
import urllib.request
from datetime import datetime
from pathlib import Path
from typing import Any

from tests.dashboard.conftest import WAIT_MS, Page

SIGNALS = ["t", "theta_t_ref", "theta_t", "theta_m_ref", "theta_mr", "theta_m", "error", "u", "gamma"]
UNITS = {"t": "s", "theta_t_ref": "rad", "theta_t": "rad", "theta_m_ref": "rad", "theta_mr": "rad",
         "theta_m": "rad", "error": "rad", "u": "V", "gamma": "N m"}


def rest(base: str, path: str, body: Any = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read())


def download(p: Page, action: str, dest: Path) -> Path:
    with p.page.expect_download(timeout=WAIT_MS) as dl:
        p.page.click(f'[data-action="{action}"]')
    dl.value.save_as(dest)
    return dest


def same_metrics(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """Names whose values differ (floats to 1e-12 relative)."""
    bad = []
    for k, v in a.items():
        w = b.get(k)
        if isinstance(v, float) and isinstance(w, float):
            if not math.isclose(v, w, rel_tol=1e-12, abs_tol=0.0):
                bad.append(k)
        elif v != w:
            bad.append(k)
    return bad


def change(p: Page, path: str, value: float) -> dict[str, Any]:
    prev = p.last_id()
    p.set_slider(path, value)
    return p.wait_run(prev)


def test_csv_has_metadata_units_and_the_run_to_9_digits(dash: Page, tmp_path: Path) -> None:
    upd = change(dash, "sensors.torque_noise", 0.003)  # noisy: no round numbers anywhere
    sc = dash.scenario()
    text = download(dash, "csv", tmp_path / "run.csv").read_text(encoding="utf-8")
    lines = text.rstrip("\n").split("\n")
    meta = [ln for ln in lines if ln.startswith("#")]
    rows = [ln for ln in lines if not ln.startswith("#")]
    version = rest(dash.base, "/healthz")["version"]
    assert meta[0] == f"# flexarm version {version}"
    assert meta[1].startswith("# scenario ") and json.loads(meta[1][len("# scenario "):]) == sc
    assert meta[2].startswith("# date ")
    stamp = datetime.fromisoformat(meta[2][len("# date "):].replace("Z", "+00:00"))
    assert stamp.tzinfo is not None
    assert lines.index(rows[0]) == len(meta)  # the metadata first, then the header row
    assert rows[0].split(",") == [f"{s} [{UNITS[s]}]" for s in SIGNALS]
    assert len(rows) - 1 == upd["n"] == 1501
    # the server's run of the same scenario, as JSON (full float64)
    ref = rest(dash.base, "/api/v1/simulate", sc)
    worst = 0.0
    for i, row in enumerate(rows[1:]):
        cells = row.split(",")
        for s, cell in zip(SIGNALS, cells, strict=True):
            want = ref[s][i]
            got = float(cell)
            # 9 significant digits: at most half a unit in the 9th digit, and no more written
            assert abs(got - want) <= 5.000001e-9 * abs(want), (s, i, cell, want)
            mant = cell.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
            assert len(mant) <= 9, cell
            if want:
                worst = max(worst, abs(got - want) / abs(want))
    assert worst > 1e-12  # really rounded, not the full 17 digits
    # the metrics of the run are in the metadata too
    metrics_line = next(ln for ln in meta if ln.startswith("# metrics "))
    assert json.loads(metrics_line[len("# metrics "):]) == upd["metrics"]


def test_exported_json_imports_and_reproduces_the_metrics(dash: Page, tmp_path: Path) -> None:
    change(dash, "plant.tip_mass", 0.05)
    upd = change(dash, "controller.outer_pole", 15)
    exported_sc = dash.scenario()
    doc = json.loads(download(dash, "json", tmp_path / "run.json").read_text(encoding="utf-8"))
    assert doc["format"] == "flexarm-run" and doc["scenario"] == exported_sc
    assert doc["metrics"] == upd["metrics"]
    assert len(doc["signals"]["u"]) == upd["n"]
    # back to the paper's scenario, then load the file
    prev = dash.last_id()
    dash.page.click('[data-action="reset"]')
    dash.wait_run(prev)
    assert dash.scenario()["plant"]["tip_mass"] == 0.03
    prev = dash.last_id()
    dash.page.set_input_files('input[name="import_run"]', str(tmp_path / "run.json"))
    again = dash.wait_run(prev)
    assert dash.scenario() == exported_sc
    assert dash.page.input_value('input[data-num="controller.outer_pole"]') == "15.0"
    assert dash.page.input_value('input[data-num="plant.tip_mass"]') == "0.050"
    assert same_metrics(doc["metrics"], again["metrics"]) == []
    dash.page.wait_for_function(
        "() => document.querySelector('[data-import-status]').textContent.includes('reproduces')",
        timeout=WAIT_MS)
    status = dash.page.inner_text("[data-import-status]")
    assert "run.json" in status and f"its {len(doc['metrics'])} metrics" in status


def test_a_bad_json_file_shows_its_error_and_changes_nothing(dash: Page) -> None:
    change(dash, "plant.tip_mass", 0.04)
    before = dash.scenario()
    seq = dash.page.evaluate("() => window.__flexarm.run.seq")
    dash.page.set_input_files('input[name="import_run"]', files=[
        {"name": "broken.json", "mimeType": "application/json", "buffer": b'{"format": "flexarm-run", '}])
    dash.page.wait_for_function(
        "() => !document.querySelector('[data-error]').hidden"
        " && document.querySelector('[data-error]').textContent.includes('broken.json')",
        timeout=WAIT_MS)
    banner = dash.page.inner_text("[data-error]")
    assert "Import failed, nothing changed" in banner and "broken.json is not JSON" in banner
    # a well-formed file whose scenario the server refuses: the field is named
    bad = {"format": "flexarm-run", "format_version": 1, "scenario": {"plant": {"tip_mass": -1}}}
    dash.page.set_input_files('input[name="import_run"]', files=[
        {"name": "negative.json", "mimeType": "application/json", "buffer": json.dumps(bad).encode()}])
    dash.page.wait_for_function(
        "() => document.querySelector('[data-error]').textContent.includes('negative.json')",
        timeout=WAIT_MS)
    banner = dash.page.inner_text("[data-error]")
    assert "plant.tip_mass" in banner, banner
    # nothing was lost: the same controls, no run started
    assert dash.page.evaluate("() => window.__flexarm.run.seq") == seq
    assert dash.page.evaluate("() => window.__flexarm.scenario()") == before
    assert dash.page.input_value('input[data-num="plant.tip_mass"]') == "0.040"


def test_share_link_restores_view_baseline_and_sweep_settings(dash: Page, new_page: Any) -> None:
    pg = dash.page
    pg.click('[data-action="pin"]')
    base_metrics = pg.evaluate("() => window.__flexarm.run.baseline.metrics")
    change(dash, "controller.outer_pole", 15)
    pg.check('input[name="trace_mode"][value="envelope"]')
    pg.click('[role="tab"][data-view="analysis"]')
    pg.fill('input[name="sweep_n"]', "7")
    pg.fill('input[name="sweep_max"]', "0.1")
    pg.select_option('select[name="sweep_metric"]', "overshoot")
    pg.fill('input[name="map_n"]', "12")
    url = pg.evaluate("() => window.__flexarm.shareUrl()")
    fresh = new_page(viewer=False)
    fresh.page.goto(url, wait_until="load", timeout=WAIT_MS)
    fresh.wait_run()
    fp = fresh.page
    # the view
    assert fp.get_attribute('[role="tab"][data-view="analysis"]', "aria-selected") == "true"
    assert fp.locator('[data-panel="analysis"]').is_visible()
    # the sweep settings
    assert fp.input_value('input[name="sweep_n"]') == "7"
    assert fp.input_value('input[name="sweep_max"]') == "0.1"
    assert fp.input_value('select[name="sweep_metric"]') == "overshoot"
    assert fp.input_value('input[name="map_n"]') == "12"
    assert fp.is_checked('input[name="trace_mode"][value="envelope"]')
    # the baseline: the first run, rebuilt and pinned, with the same metrics
    fp.wait_for_function("() => window.__flexarm.run.baseline !== null", timeout=WAIT_MS)
    assert fp.evaluate("() => window.__flexarm.run.baseline.scenario.controller.outer_pole") == 12
    assert fresh.scenario()["controller"]["outer_pole"] == 15
    assert same_metrics(base_metrics, fp.evaluate("() => window.__flexarm.run.baseline.metrics")) == []
    fp.click('[role="tab"][data-view="response"]')
    items = fp.locator("[data-baseline-chip] li").all_inner_texts()
    assert items == ["controller.outer_pole: 12 → 15 rad/s"]
    assert fp.is_enabled('[data-action="clear-baseline"]')


def test_baseline_chip_lists_every_changed_field(dash: Page) -> None:
    pg = dash.page
    pg.click('[data-action="pin"]')
    assert "same scenario" in pg.inner_text("[data-baseline-chip]")
    change(dash, "controller.outer_pole", 15)
    change(dash, "plant.tip_mass", 0.05)
    prev = dash.last_id()
    pg.select_option('select[name="controller.discretization"]', "zoh")
    dash.wait_run(prev)
    change(dash, "reference.moves.0.to", 0.5)
    items = pg.locator("[data-baseline-chip] li").all_inner_texts()
    units = {f["path"]: f.get("unit") for f in rest(dash.base, "/api/v1/fields")["fields"]}
    assert units["controller.outer_pole"] == "rad/s" and units["plant.tip_mass"] == "kg"
    assert sorted(items) == sorted([
        "controller.outer_pole: 12 → 15 rad/s",
        "controller.discretization: tustin → zoh",
        "plant.tip_mass: 0.03 → 0.05 kg",
        f"reference.moves.0.to: 1 → 0.5 {units['reference.moves.0.to']}",
    ])
    assert "4 fields changed" in pg.inner_text("[data-baseline-chip]")


def test_first_visit_guide_shows_once_and_stays_dismissed(new_page: Any) -> None:
    p = new_page(viewer=False)
    p.goto("/")
    p.wait_run()
    guide = p.page.locator("[data-guide]")
    assert guide.is_visible()
    assert guide.get_attribute("role") == "region" and guide.get_attribute("aria-label")
    assert guide.locator("li").count() == 3
    # by keyboard: focus its button, press Enter
    p.page.focus('[data-action="dismiss-guide"]')
    p.page.keyboard.press("Enter")
    p.page.wait_for_function("() => !document.querySelector('[data-guide]')", timeout=WAIT_MS)
    assert p.page.evaluate("() => localStorage.getItem('flexarm.guide.dismissed')") == "1"
    p.page.reload(wait_until="load")
    p.wait_run()
    assert p.page.locator("[data-guide]").count() == 0


def test_rms_voltage_metric_shown_equals_the_rest_metric(dash: Page) -> None:
    change(dash, "sensors.torque_noise", 0.002)
    sc = dash.scenario()
    shown = dash.page.get_attribute('[data-metric="rms_voltage_after_move"]', "data-value")
    text = dash.page.inner_text('[data-metric="rms_voltage_after_move"]')
    ref = rest(dash.base, "/api/v1/simulate", sc)["metrics"]["rms_voltage_after_move"]
    assert shown is not None and float(shown) == ref
    assert ref > 0.1  # 2 mN m of gauge noise moves the voltage by more than 0.1 V RMS
    assert text.endswith("V") and math.isclose(float(text.split()[0]), ref, rel_tol=5e-4)


def test_envelope_mode_draws_the_mean_line_and_keeps_the_raw_band(dash: Page) -> None:
    change(dash, "sensors.torque_noise", 0.003)
    dash.page.click('[data-action="pin"]')
    change(dash, "plant.tip_mass", 0.045)
    tv = """() => {
        const p = window.__flexarm.plots.plots.find(q => q.spec.key === 'voltage');
        const i = p.spec.series.findIndex(s => s.src === 'live') + 1;
        const tv = (y) => {
            let s = 0;
            for (let k = 1; k < y.length; k++) s += Math.abs(y[k] - y[k - 1]);
            return s;
        };
        return {drawn: tv(p.u.data[i]), raw: tv(window.__flexarm.run.current.data.u),
                ymin: p.u.scales.y.min, ymax: p.u.scales.y.max,
                rawmin: Math.min(...window.__flexarm.run.current.data.u),
                rawmax: Math.max(...window.__flexarm.run.current.data.u)};
    }"""
    raw = dash.page.evaluate(tv)
    assert math.isclose(raw["drawn"], raw["raw"], rel_tol=1e-12)  # raw mode draws the samples
    dash.page.check('input[name="trace_mode"][value="envelope"]')
    env = dash.page.evaluate(tv)
    # the line is the 20 ms mean: far less jagged than the noisy samples ...
    assert env["drawn"] < raw["raw"] / 3, env
    # ... and the band of the raw samples still fits the axis
    assert env["ymin"] <= env["rawmin"] and env["ymax"] >= env["rawmax"]
    dash.page.check('input[name="trace_mode"][value="raw"]')
    back = dash.page.evaluate(tv)
    assert math.isclose(back["drawn"], raw["raw"], rel_tol=1e-12)
