"""The dashboard's lab parts in a real chromium against the real server: an exercise's checks
turn ✓ as a slider reaches the target, locked fields say why, a hand-in is graded by the server
and shows on the instructor's page; projector mode, the one-page print report, saved designs
and JSON import."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from .browser import (  # noqa: F401
    MARKUP_GOAL,
    MARKUP_TITLE,
    TOKEN,
    chromium,
    lab_server,
    page_factory,
    shot,
)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]


def wait_run(page: Any, previous: str | None = None) -> dict[str, Any]:
    page.wait_for_function(
        "prev => window.__lastUpdate && window.__lastSent && window.__lastUpdate.id !== prev"
        " && window.__lastUpdate.id === window.__lastSent.id && !window.__lastUpdate.error",
        arg=previous, timeout=30_000)
    return page.evaluate("window.__lastUpdate")


def set_slider(page: Any, path: str, value: float) -> None:
    page.evaluate("""([path, value]) => {
        const r = document.querySelector(`input[type=range][name="${path}"]`);
        r.value = String(value);
        r.dispatchEvent(new Event('input', {bubbles: true}));
    }""", [path, value])


def checks(page: Any) -> dict[str, str]:
    return page.evaluate("() => Object.fromEntries([...document.querySelectorAll('.ex-check')]"
                         ".map(li => [li.dataset.check, li.dataset.passed]))")


def open_exercise(page_factory: Any, url: str, query: str = "") -> Any:  # noqa: F811
    page = page_factory()
    page.goto(f"{url}/?exercise=paper_figures{query}", wait_until="load")
    wait_run(page)
    page.wait_for_function("() => window.__lab && window.__lab.exercise === 'paper_figures'"
                           " && window.__lab.checks.every(c => c.passed !== null)")
    return page


def test_checks_turn_green_as_the_slider_reaches_the_target_then_hand_in(
        page_factory: Any, lab_server: Any) -> None:  # noqa: F811
    page = open_exercise(page_factory, lab_server.url)
    # the base (a = 6) misses the error bound: that criterion is ✗, the others ✓
    c = checks(page)
    assert c["max_abs_error"] == "false" and c["stable"] == "true", c
    assert page.inner_text("[data-ex-goal]").startswith("The arm starts with a slow outer loop")
    # locked fields: disabled, with the reason beside them; free ones enabled
    tip = page.locator('input[type=range][name="plant.tip_mass"]')
    assert tip.is_disabled()
    row = page.locator('[data-ctl="plant.tip_mass"]')
    assert "fixed by the exercise" in row.locator(".lock-reason").inner_text()
    assert row.locator(".lock-reason").is_visible()
    assert page.locator('[name="controller.anti_windup"]').is_disabled()
    assert page.locator('select[name="preset"]').is_disabled()
    assert not page.locator('input[type=range][name="controller.outer_pole"]').is_disabled()
    # drag a from 6 towards the paper's 12: ✗ until the error bound is met, then every check ✓
    seen = []
    for a in (8.0, 10.0, 12.0):
        prev = page.evaluate("window.__lastUpdate.id")
        set_slider(page, "controller.outer_pole", a)
        wait_run(page, prev)
        page.wait_for_function("a => window.__flexarm.run.current.scenario.controller.outer_pole === a",
                               arg=a)
        seen.append(checks(page)["max_abs_error"])
    assert seen == ["false", "false", "true"], seen
    assert page.get_attribute("[data-ex-checks]", "data-all-passed") == "true"
    page.wait_for_function("() => location.search.startsWith('?exercise=paper_figures&')")  # shareable
    shot(page, "exercise_checks_passed")
    # hand in with a name that carries markup: the server grades it (passed) and keeps the name
    name = "<i>Zoë</i> & <script>x</script>"
    page.fill('[name="student"]', name)
    page.click('[data-action="submit"]')
    page.wait_for_selector("[data-ex-result][data-submission-id]")
    sub_id = page.get_attribute("[data-ex-result]", "data-submission-id")
    assert page.get_attribute("[data-ex-result]", "data-passed") == "true"
    assert "passed ✓" in page.inner_text("[data-ex-result]")
    # the name is remembered by the browser, the key too; "my hand-ins" lists it
    assert page.evaluate("localStorage.getItem('flexarm.student')") == name
    assert len(page.evaluate("localStorage.getItem('flexarm.studentKey')")) >= 16
    page.click(".ex-mine summary")
    page.wait_for_function("id => document.querySelector('[data-ex-mine]').textContent.includes('#' + id)",
                           arg=sub_id)
    # the instructor sees the row (token in the fragment: it leaves the URL at once)
    ins = page_factory()
    ins.goto(f"{lab_server.url}/instructor#token={TOKEN}")
    row = ins.wait_for_selector(f'[data-class-table] tr[data-id="{sub_id}"]')
    assert row.query_selector("td.student").inner_text() == name
    assert row.query_selector("td.student script") is None and row.query_selector("td.student i") is None
    assert row.get_attribute("data-passed") == "true"
    assert "token" not in ins.evaluate("location.href")
    # its link opens that design in the dashboard, in the exercise, with every check ✓
    href = row.query_selector("a").get_attribute("href")
    back = page_factory()
    back.goto(lab_server.url + href)
    wait_run(back)
    back.wait_for_function("() => window.__lab && window.__lab.allPassed === true")
    assert back.evaluate("window.__flexarm.run.current.scenario.controller.outer_pole") == 12.0
    assert page.errors == [], page.errors


def test_a_locked_field_changed_by_hand_is_refused_naming_it(page_factory: Any, lab_server: Any) -> None:  # noqa: F811
    page = open_exercise(page_factory, lab_server.url)
    # a student who edits the page's state behind the locks: the server refuses, naming the field
    page.evaluate("window.__flexarm.state.values['plant.tip_mass'] = 0.2")
    page.fill('[name="student"]', "Eve")
    page.click('[data-action="submit"]')
    page.wait_for_selector(".ex-result.bad")
    text = page.inner_text("[data-ex-result]")
    assert "scenario.plant.tip_mass" in text and "locked" in text, text


def font_px(page: Any, selector: str) -> float:
    js = f"parseFloat(getComputedStyle(document.querySelector({json.dumps(selector)})).fontSize)"
    return float(page.evaluate(js))


def test_projector_mode_enlarges_the_type(page_factory: Any, lab_server: Any) -> None:  # noqa: F811
    page = open_exercise(page_factory, lab_server.url)
    page.evaluate("localStorage.removeItem('flexarm.projector')")
    label = '[data-ctl="controller.outer_pole"] label'
    normal = {s: font_px(page, s) for s in (label, ".ex-goal", ".metric-table td", "h1")}
    widths = page.evaluate("window.__flexarm.plots.plots.map(p => p.u.series[1].width)")
    page.click('[data-action="projector"]')
    big = {s: font_px(page, s) for s in normal}
    for s in normal:
        assert big[s] >= 1.4 * normal[s], (s, normal[s], big[s])
    assert min(big.values()) >= 20
    thick = page.evaluate("window.__flexarm.plots.plots.map(p => p.u.series[1].width)")
    assert all(t >= 2 * w for t, w in zip(thick, widths, strict=True)), (widths, thick)
    shot(page, "dashboard_projector")
    # ?projector=1 alone turns it on (a fresh browser, nothing remembered)
    other = page_factory()
    other.goto(f"{lab_server.url}/?projector=1", wait_until="load")
    wait_run(other)
    assert other.evaluate("document.documentElement.classList.contains('projector')")
    assert font_px(other, label) >= 20


def pdf_pages(data: bytes) -> int:
    return len(re.findall(rb"/Type\s*/Page(?!s)", data))


def test_print_report_fits_one_a4_page(page_factory: Any, lab_server: Any, tmp_path: Path) -> None:  # noqa: F811
    page = open_exercise(page_factory, lab_server.url)
    prev = page.evaluate("window.__lastUpdate.id")  # before the change: its run may be quick
    set_slider(page, "controller.outer_pole", 12.0)
    wait_run(page, prev)
    page.emulate_media(media="print")
    report = page.locator("[data-print-report]")
    assert report.is_visible()
    text = report.inner_text()
    assert "Reproduce Figs. 5–8" in text and "outer pole a" in text and "12 rad/s" in text
    assert "✓ max_abs_error" in text
    assert page.locator(".sidebar").is_hidden() and page.locator("[data-action=submit]").is_hidden()
    # the plots and the metrics are in it
    assert page.locator("[data-plot] canvas").first.is_visible()
    assert page.locator(".metric-table").is_visible()
    pdf = page.pdf(format="A4", print_background=True)
    (tmp_path / "report.pdf").write_bytes(pdf)
    assert pdf_pages(pdf) == 1, pdf_pages(pdf)
    # in projector mode too (print overrides the large type); "null" ends the emulation (a
    # "screen" emulation would make page.pdf print the screen styles)
    page.emulate_media(media="null")
    page.click('[data-action="projector"]')
    assert pdf_pages(page.pdf(format="A4", print_background=True)) == 1
    page.click('[data-action="projector"]')


def test_saved_designs_and_json_import(page_factory: Any, lab_server: Any, tmp_path: Path) -> None:  # noqa: F811
    page = open_exercise(page_factory, lab_server.url)
    prev = page.evaluate("window.__lastUpdate.id")
    set_slider(page, "controller.outer_pole", 12.0)
    wait_run(page, prev)
    page.fill('[name="design_name"]', "paper a=12")
    page.click('[data-action="save-design"]')
    page.wait_for_selector('[data-design="paper a=12"]')
    prev = page.evaluate("window.__lastUpdate.id")
    set_slider(page, "controller.outer_pole", 20.0)
    wait_run(page, prev)
    # load brings a = 12 back; the list survives a reload (localStorage)
    page.reload(wait_until="load")
    wait_run(page)
    page.click('[data-design="paper a=12"] [data-action="load-design"]')
    page.wait_for_function("() => window.__flexarm.state.values['controller.outer_pole'] === 12")
    page.click('[data-design="paper a=12"] [data-action="delete-design"]')
    page.wait_for_function("() => !document.querySelector('[data-design=\"paper a=12\"]')")
    # JSON import of an exported run: inside the exercise only the free fields are taken
    run_file = tmp_path / "run.json"
    run_file.write_text(json.dumps({"exercise": "paper_figures", "scenario": {
        "controller": {"outer_pole": 13.0, "inner_pole": 120.0}, "plant": {"tip_mass": 0.2}}}))
    page.set_input_files('[name="import_json"]', str(run_file))
    page.wait_for_function("() => window.__flexarm.state.values['controller.outer_pole'] === 13")
    vals = page.evaluate("window.__flexarm.state.values")
    assert vals["controller.inner_pole"] == 120.0 and vals["plant.tip_mass"] == 0.03
    # a broken file is refused with a message, nothing changes
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    page.set_input_files('[name="import_json"]', str(bad))
    page.wait_for_function(
        "() => document.querySelector('[data-toast]').textContent.includes('Import: not JSON')")
    assert page.evaluate("window.__flexarm.state.values['controller.outer_pole']") == 13


def test_an_exercise_text_with_markup_is_shown_as_text(page_factory: Any, lab_server: Any) -> None:  # noqa: F811
    page = page_factory()
    page.goto(f"{lab_server.url}/?exercise=markup", wait_until="load")
    wait_run(page)
    page.wait_for_function("() => window.__lab && window.__lab.exercise === 'markup'")
    assert page.inner_text("[data-ex-goal]") == MARKUP_GOAL
    assert page.locator("[data-ex-goal] img, [data-ex-goal] i").count() == 0
    option = page.locator('select[name="exercise"] option[value="markup"]')
    assert option.inner_text() == MARKUP_TITLE
    page.emulate_media(media="print")
    assert MARKUP_GOAL in page.inner_text("[data-print-report]")
    assert page.locator("[data-print-report] img").count() == 0
    assert page.evaluate("window.__pwned") is None
