"""The `flexarm` command line, run as a real subprocess."""

import csv
import json
import subprocess
import sys

import httpx
import numpy as np

from flexarm_core import Scenario, simulate
from tests.support.servers import running_server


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


def _one_line_error(r, *words):
    """The contract of every CLI error: a non-zero exit, one line on stderr, no traceback."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0, r.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def test_every_cli_error_is_one_line_and_a_nonzero_exit(tmp_path):
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps({"duration": 1.0}))
    _one_line_error(cli("simulate", str(ok), "-o", "/no/such/dir/x.csv"), "/no/such/dir", "no such directory")
    _one_line_error(cli("simulate", str(tmp_path)), str(tmp_path), "is a directory")
    _one_line_error(cli("simulate", str(tmp_path / "missing.json")), "missing.json", "no such file")
    (tmp_path / "bad.json").write_text('{"duration": ')
    _one_line_error(cli("simulate", str(tmp_path / "bad.json")), "malformed JSON")
    (tmp_path / "field.json").write_text(json.dumps({"plant": {"tip_mas": 0.05}}))
    _one_line_error(cli("simulate", str(tmp_path / "field.json")), "plant.tip_mas", "unknown field")
    (tmp_path / "range.json").write_text(json.dumps({"sample_time": -1}))
    _one_line_error(cli("design", str(tmp_path / "range.json")), "sample_time")
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    _one_line_error(cli("simulate", str(tmp_path / "bin.json")), "not a text")
    # output is a directory
    _one_line_error(cli("simulate", str(ok), "-o", str(tmp_path)), "is a directory")
    # batch: a sweep that is not an object, an unknown mode
    (tmp_path / "sweep.json").write_text(json.dumps([1, 2]))
    _one_line_error(cli("batch", str(tmp_path / "sweep.json")), "sweep file")
    (tmp_path / "mode.json").write_text(json.dumps({"sweep": {"plant.tip_mass": [0.03]}, "mode": "diag"}))
    _one_line_error(cli("batch", str(tmp_path / "mode.json")), "mode")
    # usage errors: a missing argument, an unknown option, a bad number
    assert _one_line_error(cli("simulate"), "SCENARIO.json", "--help").count("error:") == 1
    _one_line_error(cli("simulate", str(ok), "--frobnicate"), "--frobnicate")
    _one_line_error(cli("design", "--outer-pole", "fast"), "--outer-pole", "number")
    _one_line_error(cli("serve", "--port", "99999"), "port")
    _one_line_error(cli("serve", "--log-level", "loud"), "--log-level")


def test_serve_on_a_taken_port_is_one_line(tmp_path):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = cli("serve", "--port", str(port))
    _one_line_error(r, f"127.0.0.1:{port}", "in use")


def test_usage_text_reads_naturally():
    for cmd in ("simulate", "batch", "design", "serve"):
        text = cli(cmd, "--help").stdout
        assert text.startswith(f"Usage: flexarm {cmd} "), text[:80]
        assert "{" not in text.splitlines()[0] and "<bool>" not in text and "<path>" not in text, text
    assert "Usage: flexarm simulate [OPTIONS] SCENARIO.json" in cli("simulate", "--help").stdout
    assert "-o, --output FILE.csv" in cli("simulate", "--help").stdout
    assert "--outer-pole A" in cli("design", "--help").stdout
    r = cli()  # no command: the overview, and a non-zero exit
    assert r.returncode == 2 and "simulate" in r.stderr + r.stdout and "Traceback" not in r.stderr
