"""The instructor's page in a real chromium: the row of a hand-in appears live, a name with
HTML in it is shown as text, the designs are drawn, projector mode enlarges the type."""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from .browser import TOKEN, chromium, lab_server, page_factory, shot  # noqa: F401

pytestmark = [pytest.mark.browser, pytest.mark.timeout(180)]

EVIL = '<img src=x onerror="window.__pwned=1"><b>Mallory</b> & co'


def _hand_in(url: str, student: str, outer: float) -> dict[str, Any]:
    ex = httpx.get(f"{url}/api/v1/exercises").json()[0]
    sc = ex["base"]
    sc["controller"]["outer_pole"] = outer
    r = httpx.post(f"{url}/api/v1/submissions", json={"exercise": ex["id"], "student": student,
                                                      "scenario": sc}, timeout=60)
    assert r.status_code == 201, r.text
    return r.json()


def test_class_table_live_and_html_shown_as_text(page_factory: Any, lab_server: Any) -> None:  # noqa: F811
    page = page_factory()
    page.goto(f"{lab_server.url}/instructor")
    page.wait_for_selector("[data-login]:not([hidden])")
    page.fill('[name="token"]', "wrong-token")
    page.click('[data-login] button[type="submit"]')
    page.wait_for_selector("[data-login-error]:not([hidden])")
    assert "wrong" in page.inner_text("[data-login-error]")
    assert all("403" in e for e in page.errors)  # the refused sign-in, logged by the browser
    page.errors.clear()
    page.fill('[name="token"]', TOKEN)
    page.click('[data-login] button[type="submit"]')
    page.wait_for_selector("[data-login]", state="hidden")
    # a hand-in made now shows up without a reload (the page polls)
    first = _hand_in(lab_server.url, EVIL, 12.0)
    row = page.wait_for_selector(f'[data-class-table] tr[data-id="{first["id"]}"]', timeout=30_000)
    cell = row.query_selector("td.student")
    assert cell is not None
    assert cell.inner_text() == EVIL  # the markup is text
    assert cell.query_selector("img") is None and cell.query_selector("b") is None
    assert page.evaluate("window.__pwned") is None
    assert row.get_attribute("data-passed") == "true"
    second = _hand_in(lab_server.url, "Bob", 6.0)
    row2 = page.wait_for_selector(f'[data-class-table] tr[data-id="{second["id"]}"]')
    assert row2.get_attribute("data-passed") == "false"
    assert page.inner_text('[data-stat="submissions"]') == "2"
    assert page.get_attribute("[data-plane]", "data-points") == "2"
    # the link opens the hand-in's design in the dashboard
    href = row.query_selector("a").get_attribute("href")
    assert href.startswith("/?exercise=paper_figures&") and "controller.outer_pole=12" in href
    shot(page, "instructor_class_view")
    # projector mode: one click, the table's type grows (computed font size)
    before = page.evaluate("parseFloat(getComputedStyle(document.querySelector('td.student')).fontSize)")
    page.click('[data-action="projector"]')
    after = page.evaluate("parseFloat(getComputedStyle(document.querySelector('td.student')).fontSize)")
    assert before <= 14 and after >= 1.4 * before, (before, after)
    page.click('[data-action="projector"]')
    assert page.errors == [], page.errors
