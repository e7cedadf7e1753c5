"""The `flexarm` command line, run as a real subprocess."""

import csv
import json
import subprocess
import sys

import httpx
import numpy as np

from flexarm_core import Scenario, simulate

from ..dashboard.server import running_server


def cli(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, timeout=timeout
    )


def test_design_prints_the_paper_form():
    out = cli("design").stdout
    assert "(1.044 s - 27.82) / (s + 36)" in out
    assert "(1.082e+03 s^2 + 8.709e+04 s + 2.395e+06) / (s (s + 424.85))" in out
    assert "4.732e-03 theta_t*''" in out and "1.636e-02 theta_m*''" in out and "0.2479 theta_m*'" in out
    assert "(s + 60)" in cli("design", "--outer-pole", "20").stdout


def test_simulate_writes_csv(tmp_path):
    sc = {"plant": {"tip_mass": 0.06}, "duration": 2.0}
    (tmp_path / "s.json").write_text(json.dumps(sc))
    r = cli("simulate", str(tmp_path / "s.json"), "-o", str(tmp_path / "run.csv"))
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader((tmp_path / "run.csv").open()))
    assert rows[0][:3] == ["t", "theta_t_ref", "theta_t"] and len(rows) == 1002
    ref = simulate(Scenario.from_dict(sc))
    np.testing.assert_array_equal(np.array([float(r[2]) for r in rows[1:]]), ref.theta_t)
    assert json.loads(r.stderr)["max_abs_error"] == ref.metrics["max_abs_error"]


def test_simulate_bad_scenario_names_the_field(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps({"plant": {"tip_mass": -1}}))
    r = cli("simulate", str(tmp_path / "s.json"))
    assert r.returncode == 2 and "plant.tip_mass" in r.stderr
    (tmp_path / "b.json").write_text("{nope")
    r = cli("simulate", str(tmp_path / "b.json"))
    assert r.returncode == 2 and "malformed JSON" in r.stderr


def test_batch_writes_rows_with_a_progress_bar(tmp_path):
    spec = {
        "base": {"duration": 2.0},
        "mode": "grid",
        "sweep": {"plant.tip_mass": [0.03, 0.06, 0.09], "controller.outer_pole": [10, 12]},
    }
    (tmp_path / "sweep.json").write_text(json.dumps(spec))
    r = cli("batch", str(tmp_path / "sweep.json"), "-o", str(tmp_path / "res.csv"))
    assert r.returncode == 0, r.stderr
    assert "simulating" in r.stderr and "100%" in r.stderr
    rows = list(csv.DictReader((tmp_path / "res.csv").open()))
    assert len(rows) == 6 and rows[5]["plant.tip_mass"] == "0.09" and rows[5]["controller.outer_pole"] == "12"


def test_serve_starts_and_answers():
    with running_server() as url:  # `python -m app serve` on a free port, stopped afterwards
        r = httpx.post(f"{url}/api/v1/design", json={})
        assert r.json()["outer"]["den"] == [1.0, 36.0]
