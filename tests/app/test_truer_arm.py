"""SPEC 8 over REST: the new fields' bad values named, loads and frequencies served, presets."""

import pytest

from flexarm_core import PlantParams, clamped_frequencies, free_frequencies

BAD = [
    ({"plant": {"beam_mass": -0.01}}, "plant.beam_mass"),
    ({"plant": {"beam_mass": "9 g"}}, "plant.beam_mass"),
    ({"plant": {"beam_mass": 101}}, "plant.beam_mass"),
    ({"plant": {"modes": 0}}, "plant.modes"),
    ({"plant": {"modes": 5, "beam_mass": 0.01}}, "plant.modes"),
    ({"plant": {"modes": 2.5, "beam_mass": 0.01}}, "plant.modes"),
    ({"plant": {"modes": 3}}, "plant.modes"),  # a massless beam has one mode
    ({"plant": {"damping_ratio": -0.1}}, "plant.damping_ratio"),
    ({"plant": {"damping_ratio": 0.7}}, "plant.damping_ratio"),
    ({"disturbances": {"kind": "tip_torque"}}, "disturbances"),
    ({"disturbances": [{"kind": "gust"}]}, "disturbances.0.kind"),
    ({"disturbances": [{"kind": "tip_torque", "value": None}]}, "disturbances.0.value"),
    ({"disturbances": [{"kind": "tip_torque", "value": 500}]}, "disturbances.0.value"),
    ({"disturbances": [{"kind": "hub_torque", "start": -1}]}, "disturbances.0.start"),
    ({"disturbances": [{"kind": "hub_torque", "start": 2, "stop": 1}]}, "disturbances.0.stop"),
    ({"disturbances": [{"kind": "tip_impulse", "start": 1, "stop": 2}]}, "disturbances.0.stop"),
    ({"disturbances": [{"kind": "tip_torque", "where": "tip"}]}, "disturbances.0.where"),
    ({"disturbances": [{"kind": "tip_torque"}] * 17}, "disturbances"),
]


@pytest.mark.parametrize("body,field", BAD)
@pytest.mark.parametrize("route", ["/api/v1/simulate", "/api/v1/analysis", "/api/v1/design"])
def test_bad_truer_arm_fields_are_named(client, route, body, field):
    r = client.post(route, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
    assert client.get("/healthz").status_code == 200


def test_analysis_reports_the_modes_beside_the_design(client):
    body = {"plant": {"beam_mass": 0.0095, "modes": 3, "damping_ratio": 0.01},
            "controller": {"outer_pole": 8}}
    r = client.post("/api/v1/analysis", json=body)
    assert r.status_code == 200
    plant = r.json()["plant"]
    pl = PlantParams(beam_mass=0.0095, modes=3, damping_ratio=0.01)
    assert plant["clamped_frequencies"] == pytest.approx(list(clamped_frequencies(pl)), rel=1e-12)
    assert plant["free_frequencies"] == pytest.approx(list(free_frequencies(pl)), rel=1e-12)
    assert plant["clamped_frequencies"][1] == pytest.approx(234.24, rel=1e-3)
    assert plant["design_omega0"] == pytest.approx(14.5373, rel=1e-4)
    assert r.json()["margins"]["actuator"]["stable"] is True
    # the paper's beam: one mode, the paper's omega_0
    p0 = client.post("/api/v1/analysis", json={}).json()["plant"]
    assert p0["clamped_frequencies"] == pytest.approx([14.5373], rel=1e-4)


def test_a_held_arm_under_a_tip_load_over_rest(client):
    body = {"reference": {"moves": []}, "duration": 6.0,
            "disturbances": [{"kind": "tip_torque", "start": 0.5, "stop": None, "value": 0.01}]}
    r = client.post("/api/v1/simulate", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["metrics"]["final_error"] == pytest.approx(0.0278, rel=0.02)
    assert len(out["modal"]) == 1 and len(out["modal"][0]) == len(out["t"])
    csv = client.post("/api/v1/simulate?format=csv", json=body)
    assert csv.status_code == 200 and csv.text.count("\n") >= 3000


def test_the_truer_arm_presets_teach_their_lessons(client):
    presets = {p["name"]: p for p in client.get("/api/v1/presets").json()["presets"]}
    rod = presets["realistic_rod"]
    assert "mode 2" in rod["description"]
    m = client.post("/api/v1/simulate", json=rod["scenario"]).json()["metrics"]
    assert m["stable"] and 0.5 < m["overshoot"] < 5.0
    # the same rod at the paper's a = 12: the second mode goes unstable (spillover)
    twelve = {**rod["scenario"], "controller": {**rod["scenario"]["controller"], "outer_pole": 12}}
    assert client.post("/api/v1/simulate", json=twelve).json()["metrics"]["stable"] is False
    load = presets["tip_load"]
    out = client.post("/api/v1/simulate", json=load["scenario"]).json()
    t, err = out["t"], out["error"]
    at = {round(ti, 3): e for ti, e in zip(t, err, strict=True)}
    assert at[3.9] == pytest.approx(-0.0278, rel=0.02)  # the outer loop's steady error
    assert abs(at[7.9]) < 1e-3  # the hub load rejected
