"""The dashboard's "Export controller" button in a real Chromium against the real server: it
downloads the zip of the scenario the controls show."""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from flexarm_core import Scenario, export_controller
from tests.support.browser import chromium_path, in_ci, launch_chromium
from tests.support.servers import STATIC_INDEX, running_server

pytestmark = pytest.mark.browser


def _unavailable(reason: str) -> None:
    if in_ci():
        pytest.fail(f"{reason} (CI=true: browser tests must run)", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str]]:
    if not STATIC_INDEX.exists():
        _unavailable("the dashboard is not built (cd frontend && npm run build)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright package is not installed")
    if chromium_path() is None:
        _unavailable("chromium is not installed (apt-get install chromium)")
    log = tmp_path_factory.mktemp("server") / "server.log"
    with running_server(log_path=log) as url, sync_playwright() as p:
        browser = launch_chromium(p)
        ctx = browser.new_context(viewport={"width": 1500, "height": 1000}, accept_downloads=True)
        ctx.set_default_timeout(20_000)
        # the WebGL viewer costs a core under swiftshader and has nothing to do with this
        ctx.route("**/viser/**", lambda route: route.fulfill(
            status=200, content_type="text/html", body="<!doctype html><title>3D view stub</title>"))
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(url + "/", wait_until="load")
        pg.wait_for_function("() => window.__flexarm && window.__lastUpdate && window.__lastUpdate.id")
        try:
            yield pg, url
        finally:
            assert errors == [], errors
            browser.close()


def _set_slider(pg: Any, path: str, value: float) -> None:
    pg.evaluate(
        """([path, value]) => {
            const r = document.querySelector(`input[type=range][name="${path}"]`);
            r.value = String(value);
            r.dispatchEvent(new Event('input', {bubbles: true}));
        }""", [path, value])


@pytest.mark.parametrize("lang", ["c", "python"])
def test_button_downloads_the_current_scenarios_controller(page: Any, lang: str, tmp_path: Path) -> None:
    pg, _ = page
    _set_slider(pg, "controller.outer_pole", 15)
    _set_slider(pg, "plant.tip_mass", 0.06)
    pg.wait_for_function("() => window.__flexarm.scenario().plant.tip_mass === 0.06")
    scenario = pg.evaluate("() => window.__flexarm.scenario()")
    assert scenario["controller"]["outer_pole"] == 15
    pg.select_option('select[name="export_lang"]', lang)
    with pg.expect_download(timeout=20_000) as dl:
        pg.click('[data-action="export-controller"]')
    assert dl.value.suggested_filename == f"flexarm_controller_{lang}_a15_p110_m0.03_2ms.zip"
    path = tmp_path / "x.zip"
    dl.value.save_as(path)
    with zipfile.ZipFile(io.BytesIO(path.read_bytes())) as zf:
        files = {n: zf.read(n).decode() for n in zf.namelist()}
    assert files == export_controller(scenario, lang).files
    assert json.loads(files["flexarm_scenario.json"]) == Scenario.from_dict(scenario).to_dict()


def test_a_refused_export_names_the_field(page: Any) -> None:
    pg, _ = page
    # the controls' bounds never produce a scenario the server refuses: send one on the way
    pg.route("**/api/v1/export**", lambda route: route.continue_(
        post_data=json.dumps({"plant": {"tip_mass": -1}})))
    try:
        pg.click('[data-action="export-controller"]')
        pg.wait_for_function("() => !document.querySelector('[data-toast]').hidden")
        text = pg.inner_text("[data-toast]")
        assert text.startswith("Export failed") and "plant.tip_mass" in text, text
        assert not pg.is_disabled('[data-action="export-controller"]')
    finally:
        pg.unroute("**/api/v1/export**")
