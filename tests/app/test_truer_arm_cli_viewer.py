"""SPEC 8 on the command line (a real subprocess) and in the 3D view's poses."""

import csv
import json
import math

import numpy as np
import pytest

from flexarm_core import Scenario, modal_beam, simulate

from .test_cli import cli


def test_modes_prints_the_frequencies_and_names_a_bad_field():
    r = cli("modes", "--beam-mass", "0.0095", "--modes", "3")
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line.strip()[:1].isdigit()]
    assert [float(x[1]) for x in rows] == pytest.approx([14.022, 234.244, 749.847], abs=2e-3)
    bad = cli("modes", "--modes", "3")
    assert bad.returncode == 2 and "plant.modes" in bad.stderr


def test_simulate_a_scenario_file_with_loads(tmp_path):
    sc = {"reference": {"moves": []}, "duration": 5.0,
          "disturbances": [{"kind": "tip_torque", "start": 0.5, "stop": None, "value": 0.01}]}
    f = tmp_path / "load.json"
    f.write_text(json.dumps(sc))
    out = tmp_path / "run.csv"
    r = cli("simulate", str(f), "-o", str(out))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert float(rows[-1]["error"]) == pytest.approx(-0.0278, rel=0.02)
    f.write_text(json.dumps({**sc, "disturbances": [{"kind": "tip_impulse", "stop": 1}]}))
    bad = cli("simulate", str(f))
    assert bad.returncode != 0 and "disturbances.0.stop" in bad.stderr


def test_the_3d_pose_bends_the_beam_by_its_modes():
    from app.viewer.playback import make_run, run_pose
    from app.viewer.scene import BEAM_POINTS

    sc = Scenario().ideal().replace(**{"plant.beam_mass": 0.0095, "plant.modes": 3,
                                       "plant.damping_ratio": 0.01, "controller.outer_pole": 8.0})
    r = simulate(sc)
    shapes = modal_beam(sc.plant).shapes(np.linspace(0, sc.plant.length, BEAM_POINTS))
    run = make_run(r.t, r.theta_m, r.theta_t, r.theta_t_ref, 0.03, 0.5, r.modal, shapes)
    k = int(np.argmax(np.abs(r.theta_t - r.theta_m)))
    pose = run_pose(run, k)
    tip = pose.beam[-1]
    # the tip in the hub frame sits at the relative tip angle theta_t - theta_m
    assert math.atan2(tip[1], tip[0]) == pytest.approx(r.theta_t[k] - r.theta_m[k], abs=1e-4)
    # the higher modes show: the shape differs from the one-mode cubic with the same tip
    cubic = run_pose(make_run(r.t, r.theta_m, r.theta_t, r.theta_t_ref, 0.03, 0.5), k).beam
    assert np.max(np.abs(pose.beam[:, 1] - cubic[:, 1])) > 1e-5
    with pytest.raises(ValueError, match="shapes"):
        make_run(r.t, r.theta_m, r.theta_t, None, 0.03, 0.5, r.modal, shapes[:, :5])
