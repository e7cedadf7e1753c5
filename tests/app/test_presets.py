"""The presets teach what they say: the windup preset winds up, anti-windup cures it; the
aggressive preset saturates from encoder chatter, which anti-windup does not cure."""

from __future__ import annotations

import copy

import numpy as np


def preset(client, name):
    presets = {p["name"]: p for p in client.get("/api/v1/presets").json()["presets"]}
    return presets[name]


def run(client, scenario):
    r = client.post("/api/v1/simulate", json=scenario)
    assert r.status_code == 200, r.text
    return r.json()


def test_windup_preset_winds_up_and_anti_windup_cures_it(client):
    p = preset(client, "windup")
    sc = p["scenario"]
    assert sc["reference"]["moves"][0]["to"] == 3.0 and sc["reference"]["moves"][0]["duration"] == 0.3
    assert sc["controller"]["anti_windup"] is False
    off = run(client, sc)
    theta = np.array([v for v in off["theta_t"] if v is not None])
    # without anti-windup the run diverges or the tip swings far past 10 rad
    assert off["metrics"]["diverged"] or np.max(np.abs(theta)) > 10.0
    assert off["metrics"]["max_abs_error"] > 10.0
    assert off["metrics"]["saturated_fraction"] > 0.5
    on_sc = copy.deepcopy(sc)
    on_sc["controller"]["anti_windup"] = True
    on = run(client, on_sc)
    assert not on["metrics"]["diverged"]
    assert on["metrics"]["max_abs_error"] < 1.0
    assert on["metrics"]["final_error"] < 1e-3
    assert "anti-windup" in p["description"]


def test_aggressive_preset_saturates_from_encoder_chatter(client):
    p = preset(client, "aggressive_poles")
    sc = p["scenario"]
    base = run(client, sc)["metrics"]
    assert base["saturated_fraction"] > 0.05
    perfect = copy.deepcopy(sc)
    perfect["sensors"]["encoder_resolution"] = 0.0
    ideal = run(client, perfect)["metrics"]
    assert ideal["saturated_fraction"] == 0.0 and ideal["peak_voltage"] < 8.0  # chatter, not the move
    aw = copy.deepcopy(sc)
    aw["controller"]["anti_windup"] = True
    assert run(client, aw)["metrics"]["max_abs_error"] >= base["max_abs_error"]  # no help
    assert "chatter" in p["description"] and "encoder" in p["description"]
