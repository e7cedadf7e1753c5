"""POST /api/v1/export and `flexarm export`: a zip (or files) of the scenario's controller, and
bad input refused by name."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from flexarm_core import EXPORT_LANGUAGES, Scenario, export_controller

from .util import build_replay, run_replay

SC = {"controller": {"outer_pole": 10, "inner_pole": 120, "anti_windup": True},
      "plant": {"tip_mass": 0.05},
      "sensors": {"torque_noise": 0.001, "seed": 5},
      "reference": {"moves": [{"to": 1.5, "start": 0.2, "duration": 0.6},
                              {"to": 0.5, "start": 1.2, "duration": 0.5}]},
      "duration": 2.5}


def unzip(body: bytes) -> dict[str, str]:
    with zipfile.ZipFile(io.BytesIO(body)) as zf:
        assert zf.testzip() is None
        return {n: zf.read(n).decode() for n in zf.namelist()}


@pytest.mark.parametrize("lang", EXPORT_LANGUAGES)
def test_zip_of_the_scenarios_controller(client: TestClient, lang: str) -> None:
    r = client.post(f"/api/v1/export?lang={lang}", json=SC)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/zip"
    assert r.headers["content-disposition"] == (
        f'attachment; filename="flexarm_controller_{lang}_a10_p120_m0.03_2ms.zip"')
    files = unzip(r.content)
    want = export_controller(SC, lang).files
    assert files == want  # the library's export of the same scenario, file for file
    main = "flexarm_controller.c" if lang == "c" else "flexarm_controller.py"
    assert {main, "flexarm_scenario.json", "README.txt"} <= set(files)
    assert json.loads(files["flexarm_scenario.json"]) == Scenario.from_dict(SC).to_dict()
    # deterministic: the same scenario gives the same bytes
    assert client.post(f"/api/v1/export?lang={lang}", json=SC).content == r.content


def test_zip_replays_the_rest_simulation(client: TestClient, tmp_path: Path) -> None:
    """The whole REST round trip: /simulate's measured signals through the zip's compiled C
    give /simulate's voltages."""
    for name, text in unzip(client.post("/api/v1/export?lang=c", json=SC).content).items():
        (tmp_path / name).write_text(text)
    exe = build_replay(tmp_path, tmp_path / "replay")
    csv = client.post("/api/v1/simulate?format=csv", json=SC).text
    header = csv.split("\n", 1)[0].split(",")
    assert {"theta_m_meas", "gamma_meas", "u"} <= set(header)
    u, err, rc = run_replay([str(exe), "1e-9"], csv)
    assert rc == 0, err
    sim = client.post("/api/v1/simulate", json=SC).json()
    assert np.max(np.abs(u - np.array(sim["u"]))) <= 1e-9


def test_default_language_is_c_and_no_body_is_the_paper(client: TestClient) -> None:
    r = client.post("/api/v1/export")
    assert r.status_code == 200
    assert "flexarm_controller.h" in unzip(r.content)


@pytest.mark.parametrize("lang", ["rust", "C", "", "python3"])
def test_unknown_language_names_lang(client: TestClient, lang: str) -> None:
    r = client.post(f"/api/v1/export?lang={lang}", json={})
    assert r.status_code == 422
    assert r.json()["field"] == "lang"
    assert "c" in r.json()["detail"] and "python" in r.json()["detail"]


@pytest.mark.parametrize(("body", "field"), [
    ({"plant": {"tip_mass": -1}}, "plant.tip_mass"),
    ({"controller": {"inner_pole": "fast"}}, "controller.inner_pole"),
    ({"controller": {"gain": 3}}, "controller.gain"),
    ({"sample_time": 0.5}, "sample_time"),
    ({"reference": {"moves": [{"start": 1.0}, {"start": 1.2}]}}, "reference.moves.1.start"),
    ({"reference": {"moves": [{"to": 1.0, "duration": 0.0}]}}, "reference.moves.0.duration"),
    ({"duration": 1e6}, "duration"),
])
def test_bad_scenario_names_the_field(client: TestClient, body: dict, field: str) -> None:
    r = client.post("/api/v1/export?lang=c", json=body)
    assert 400 <= r.status_code < 500
    assert r.json()["field"] == field, r.json()


def test_malformed_json_is_a_400(client: TestClient) -> None:
    r = client.post("/api/v1/export?lang=c", content=b"{nope", headers={"content-type": "application/json"})
    assert r.status_code == 400 and r.json()["field"] == "body"


def test_openapi_offers_exactly_the_libraries_languages(client: TestClient) -> None:
    op = client.get("/openapi.json").json()["paths"]["/api/v1/export"]["post"]
    lang = next(p for p in op["parameters"] if p["name"] == "lang")
    assert tuple(lang["schema"]["enum"]) == EXPORT_LANGUAGES
    assert "application/zip" in op["responses"]["200"]["content"]


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


@pytest.mark.parametrize("lang", EXPORT_LANGUAGES)
def test_cli_writes_the_files(tmp_path: Path, lang: str) -> None:
    (tmp_path / "s.json").write_text(json.dumps(SC))
    out = tmp_path / "deep" / "out"  # created, parents too
    r = cli("export", str(tmp_path / "s.json"), "--lang", lang, "-o", str(out))
    assert r.returncode == 0, r.stderr
    want = export_controller(SC, lang).files
    assert sorted(p.name for p in out.iterdir()) == sorted(want)
    for name, text in want.items():
        assert (out / name).read_text() == text
    # the default directory is the current one
    r = cli("export", "s.json", "--lang", lang, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert all((tmp_path / n).read_text() == t for n, t in want.items())


@pytest.mark.parametrize(("args", "needle"), [
    (["--lang", "rust"], "--lang"),
    (["-o", "{tmp}/s.json/sub"], "-o"),
    (["-o", "{tmp}/s.json"], "not a directory"),
])
def test_cli_bad_arguments_are_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    (tmp_path / "s.json").write_text(json.dumps(SC))
    r = cli("export", str(tmp_path / "s.json"), *[a.format(tmp=tmp_path) for a in args])
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert json.loads((tmp_path / "s.json").read_text()) == SC  # nothing overwritten


@pytest.mark.parametrize(("content", "needle"), [
    (None, "no such file"),
    ("{nope", "malformed JSON"),
    ('{"plant": {"tip_mass": -1}}', "plant.tip_mass"),
])
def test_cli_bad_scenario_is_one_line(tmp_path: Path, content: str | None, needle: str) -> None:
    path = tmp_path / "s.json"
    if content is not None:
        path.write_text(content)
    r = cli("export", str(path), "-o", str(tmp_path / "out"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not (tmp_path / "out").exists()
