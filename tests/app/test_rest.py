"""REST endpoints of the real app (TestClient with its lifespan)."""

import csv
import io

import numpy as np
import pytest

from flexarm_core import SIGNALS, Scenario, simulate


def test_healthz(client):
    r = client.get("/healthz")
    assert r.status_code == 200 and r.json()["status"] == "ok"


def test_design_numbers_equal_the_paper(client):
    d = client.post("/api/v1/design", json={}).json()
    assert round(d["omega0"], 2) == 14.54 and round(d["A"], 2) == 61.14 and round(d["B"], 2) == 15.15
    num, den = d["outer"]["num"], d["outer"]["den"]
    assert (round(num[0], 3), round(num[1], 2), den) == (1.044, -27.82, [1.0, 36.0])  # (29)
    assert round(d["theta_m_ff"], 4) == 0.0047  # (30)
    n2, n1, n0 = d["inner"]["num"]
    assert (f"{n2:.2e}", f"{n1:.2e}", round(n0 / 1e6, 1)) == ("1.08e+03", "8.71e+04", 2.4)  # (31)
    assert d["inner"]["den"] == pytest.approx([1.0, 424.85, 0.0], abs=5e-3)
    assert round(d["uc_ff"]["accel"] * 1e3, 1) == 16.4 and round(d["uc_ff"]["vel"], 2) == 0.25  # (32)
    assert d["poles"]["outer"] == [[-12.0, 0.0]] * 3 and d["poles"]["inner"] == [[-110.0, 0.0]] * 4
    assert 0 < d["poles"]["spectral_radius"] < 1 and len(d["poles"]["sampled_true_z"]) == 7
    assert d["discrete"]["method"] == "tustin" and d["discrete"]["dt"] == 0.002
    assert d["margins"]["inner"]["phase_margin_deg"] > 30


def test_design_follows_the_poles(client):
    d = client.post("/api/v1/design", json={"controller": {"outer_pole": 20, "inner_pole": 200}}).json()
    assert d["outer"]["den"] == [1.0, 60.0]
    assert d["inner"]["den"][1] == pytest.approx(4 * 200 - d["B"])


def test_simulate_json_equals_the_library(client):
    body = {"plant": {"tip_mass": 0.06}, "sensors": {"torque_noise": 0.002, "seed": 3}}
    r = client.post("/api/v1/simulate", json=body)
    assert r.status_code == 200
    data = r.json()
    ref = simulate(Scenario.from_dict(body))
    for i, name in enumerate(SIGNALS):
        np.testing.assert_array_equal(np.array(data[name], dtype=float), ref.signals[i])
    assert data["metrics"] == ref.metrics


def test_simulate_csv_equals_json(client):
    body = {"duration": 1.0, "plant": {"coulomb_friction": 0.05}}
    js = client.post("/api/v1/simulate", json=body).json()
    for req in ({"params": {"format": "csv"}}, {"headers": {"accept": "text/csv"}}):
        r = client.post("/api/v1/simulate", json=body, **req)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
        rows = list(csv.reader(io.StringIO(r.text)))
        assert rows[0] == list(SIGNALS)
        assert len(rows) == 1 + 501
        table = np.array([[float(v) if v else np.nan for v in row] for row in rows[1:]])
        for i, name in enumerate(SIGNALS):
            np.testing.assert_array_equal(table[:, i], np.array(js[name], dtype=float))


def test_presets_are_lessons(client):
    presets = {p["name"]: p for p in client.get("/api/v1/presets").json()["presets"]}
    assert {"paper", "heavy_payload", "high_friction", "noisy_sensors", "aggressive_poles"} <= set(presets)
    assert all(len(p["description"]) > 40 for p in presets.values())
    m = {
        name: client.post("/api/v1/simulate", json=p["scenario"]).json()["metrics"]
        for name, p in presets.items()
    }
    assert m["paper"]["max_abs_error"] < 1e-3 and m["paper"]["saturated_fraction"] == 0
    assert m["heavy_payload"]["overshoot"] > 5 and m["heavy_payload"]["final_error"] < 1e-3
    assert m["high_friction"]["final_error"] < 1e-3
    assert m["noisy_sensors"]["peak_voltage"] > 3 * m["paper"]["peak_voltage"]
    assert m["aggressive_poles"]["saturated_fraction"] > 0.05 and m["aggressive_poles"]["stable"]


def test_fields_catalogue_carries_bounds_and_units(client):
    fields = {f["path"]: f for f in client.get("/api/v1/fields").json()["fields"]}
    tm = fields["plant.tip_mass"]
    assert (tm["default"], tm["unit"], tm["ge"], tm["le"]) == (0.03, "kg", 1e-4, 100)
    assert fields["controller.discretization"]["choices"][0] == "tustin"
    assert "reference.moves.0.to" in fields and "duration" in fields


def test_analysis(client):
    a = client.post("/api/v1/analysis", json={"plant": {"tip_mass": 0.09}}).json()
    assert len(a["poles"]["sampled_true_s"]) == 7
    assert set(a["bode"]) == {"actuator", "outer", "inner", "outer_true"}
    assert len(a["bode"]["inner"]["omega"]) == 400


def test_openapi_and_docs(client):
    spec = client.get("/openapi.json").json()
    for path in ("/api/v1/design", "/api/v1/simulate", "/api/v1/batch", "/api/v1/presets"):
        assert path in spec["paths"]
    plant = spec["components"]["schemas"]["Plant"]["properties"]["tip_mass"]
    assert plant["minimum"] == 1e-4 and "[kg]" in plant["description"]
    assert client.get("/docs").status_code == 200
