"""/api/v1/analysis (the real loop's margins, Bode, Nyquist, the design view) and
/api/v1/metrics (definitions for the page)."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_core import METRICS, Scenario, actuator_margins


def test_analysis_reports_the_actuator_margins(client):
    a = client.post("/api/v1/analysis", json={}).json()
    act = a["margins"]["actuator"]
    want = actuator_margins(Scenario())
    assert act["phase_margin_deg"] == pytest.approx(want.phase_margin_deg, rel=1e-12)
    assert act["phase_margin_deg"] == pytest.approx(36.8, abs=0.3)
    assert act["gain_margin_upper"] == pytest.approx(5.41, rel=0.01)
    assert act["delay_margin_s"] == pytest.approx(4.2e-3, rel=0.03)
    assert act["stable"] is True and 0 < act["min_return_difference"] < 1
    assert set(a["margins"]["design_view"]) == {"outer", "outer_true", "inner"}
    assert a["margins"]["design_view_note"].startswith("Design view")
    # Bode in the -180 convention, Nyquist of the same loop
    for name, b in a["bode"].items():
        first = next(v for v in b["phase_deg"] if v is not None)
        assert -360 < first <= 0, name
    ny = a["nyquist"]["actuator"]
    assert len(ny["re"]) == len(ny["im"]) == len(ny["omega"]) == len(a["bode"]["actuator"]["omega"])
    assert a["computation_delay"] == 0


def test_analysis_honours_the_computation_delay_and_instability(client):
    pm0 = client.post("/api/v1/analysis", json={}).json()["margins"]["actuator"]["phase_margin_deg"]
    d = client.post("/api/v1/analysis", json={"controller": {"computation_delay": 1}}).json()
    assert d["computation_delay"] == 1 and len(d["poles"]["sampled_true_z"]) == 8
    assert d["margins"]["actuator"]["phase_margin_deg"] < pm0 - 10
    u = client.post("/api/v1/analysis", json={"controller": {"inner_pole": 700}}).json()
    act = u["margins"]["actuator"]
    assert act["stable"] is False and act["phase_margin_deg"] <= 0
    assert act["delay_margin_s"] is None and u["poles"]["spectral_radius"] > 1
    sim = client.post("/api/v1/simulate", json={"controller": {"inner_pole": 700}}).json()
    assert sim["metrics"]["stable"] is False


def test_design_carries_the_design_view_margins(client):
    d = client.post("/api/v1/design", json={}).json()
    assert d["margins"]["outer"]["phase_margin_deg"] == pytest.approx(-24.88, abs=0.05)
    assert d["margins"]["inner"]["phase_margin_deg"] == pytest.approx(45.69, abs=0.05)


def test_every_metric_has_a_definition(client):
    r = client.get("/api/v1/metrics").json()
    names = {m["name"] for m in r["metrics"]}
    assert set(METRICS) | {"stable", "spectral_radius", "diverged"} <= names
    assert all(len(m["definition"]) > 20 for m in r["metrics"])
    stable = next(m for m in r["metrics"] if m["name"] == "stable")
    assert stable["definition"].startswith("Linearised")
    assert r["model_deflection_limit"] == pytest.approx(0.1)


def test_the_responses_match_their_documented_schemas(client):
    from app.schemas import AnalysisResponse, MapResponse

    AnalysisResponse.model_validate(client.post("/api/v1/analysis", json={}).json())
    body = {"x": {"path": "controller.outer_pole", "start": 5, "stop": 20, "num": 3},
            "y": {"path": "controller.inner_pole", "start": 50, "stop": 700, "num": 2},
            "metrics": ["settle_after_move"]}
    MapResponse.model_validate(client.post("/api/v1/map", json=body).json())
    spec = client.get("/openapi.json").json()
    for path in ("/api/v1/analysis", "/api/v1/map"):
        ok = spec["paths"][path]["post"]["responses"]["200"]["content"]["application/json"]
        assert "$ref" in ok["schema"], path


def test_the_3d_view_draws_a_wild_deflection_clamped():
    from app.viewer.scene import make_pose
    from flexarm_core import MODEL_DEFLECTION_LIMIT

    wild = make_pose(0.0, -10.0, None, 0.03, 0.5)  # 10 rad of bending: metres off a 0.5 m beam
    tip = np.hypot(*wild.tip[:2])
    edge = make_pose(0.0, -MODEL_DEFLECTION_LIMIT, None, 0.03, 0.5)
    assert tip == pytest.approx(np.hypot(*edge.tip[:2]), rel=1e-6) and tip < 0.51
    np.testing.assert_allclose(wild.beam, edge.beam)
