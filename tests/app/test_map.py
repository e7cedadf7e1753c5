"""POST /api/v1/map: every cell is what /simulate gives for that scenario; bad axes get a 4xx
naming the field."""

from __future__ import annotations

import json
import math

import pytest

BASE = {"duration": 2.0, "plant": {"tip_mass": 0.05}}
X = {"path": "controller.outer_pole", "start": 4.0, "stop": 30.0, "num": 5}
Y = {"path": "controller.inner_pole", "start": 60.0, "stop": 700.0, "num": 4}
METRICS = ["max_abs_error", "rms_error", "settling_time", "peak_voltage", "saturated_fraction",
           "overshoot"]


@pytest.fixture(scope="module")
def grid(client):
    r = client.post("/api/v1/map", json={"base": BASE, "x": X, "y": Y, "metrics": METRICS})
    assert r.status_code == 200, r.text
    return r.json()


def test_map_shape_and_axes(grid):
    assert grid["x"] == pytest.approx([4.0, 10.5, 17.0, 23.5, 30.0])
    assert grid["y"] == pytest.approx([60.0, 273.3333333, 486.6666667, 700.0])
    for name in METRICS:
        rows = grid["metrics"][name]
        assert len(rows) == 4 and all(len(r) == 5 for r in rows), name
    assert len(grid["stable"]) == 4 and len(grid["spectral_radius"][0]) == 5
    # the fast inner pole loses stability (p = 700 is past the sampled loop's limit)
    assert grid["stable"][0][2] is True
    assert grid["stable"][3] == [False] * 5
    for i in range(4):
        for j in range(5):
            assert grid["stable"][i][j] == (grid["spectral_radius"][i][j] < 1.0)


@pytest.mark.parametrize("cell", [(0, 0), (1, 3), (2, 1), (3, 4), (0, 4)])
def test_each_cell_equals_simulate(client, grid, cell):
    i, j = cell
    body = {**BASE, "controller": {"outer_pole": grid["x"][j], "inner_pole": grid["y"][i]}}
    sim = client.post("/api/v1/simulate", json=body).json()["metrics"]
    assert grid["stable"][i][j] == sim["stable"]
    assert grid["spectral_radius"][i][j] == sim["spectral_radius"]
    for name in METRICS:
        got, want = grid["metrics"][name][i][j], sim[name]
        if want is None or (isinstance(want, float) and not math.isfinite(want)):
            assert got is None, name
        else:
            assert got == want, (name, got, want)  # the same run: bit for bit


def test_a_map_over_plant_and_reference_fields(client):
    body = {"x": {"path": "plant.tip_mass", "start": 0.02, "stop": 0.1, "num": 3},
            "y": {"path": "reference.moves.0.to", "start": 0.5, "stop": 1.5, "num": 2},
            "metrics": ["max_abs_error"]}
    r = client.post("/api/v1/map", json=body)
    # a list element is not a plain field: refused, by name
    assert r.status_code == 422 and r.json()["field"] == "y.path"
    body["y"] = {"path": "plant.coulomb_friction", "start": 0.0, "stop": 0.04, "num": 2}
    r = client.post("/api/v1/map", json=body)
    assert r.status_code == 200
    m = r.json()
    sim = client.post("/api/v1/simulate", json={"plant": {"tip_mass": 0.06, "coulomb_friction": 0.04}})
    assert m["metrics"]["max_abs_error"][1][1] == sim.json()["metrics"]["max_abs_error"]


BAD = [
    ({"x": {**X, "path": "controller.outer_polez"}}, "x.path"),
    ({"y": {**Y, "path": "plant.gravity"}}, "y.path"),
    ({"x": {**X, "path": "controller.discretization"}}, "x.path"),
    ({"x": {**X, "path": "sensors.seed"}}, "x.path"),
    ({"y": {**Y, "path": X["path"]}}, "y.path"),
    ({"x": {**X, "num": 101}}, "x.num"),
    ({"y": {**Y, "num": 0}}, "y.num"),
    ({"y": {**Y, "num": 2.5}}, "y.num"),
    ({"x": {**X, "start": 40.0, "stop": 4.0}}, "x.start"),
    ({"x": {**X, "start": -1.0}}, "x.start"),
    ({"y": {**Y, "stop": 1e9}}, "y.stop"),
    ({"y": {**Y, "stop": float("nan")}}, "y.stop"),
    ({"metrics": ["max_abs_error", "happiness"]}, "metrics.1"),
    ({"metrics": "max_abs_error"}, "metrics"),
    ({"base": {"plant": {"tip_mass": -1}}}, "base.plant.tip_mass"),
    ({"base": {"duration": 61.0}}, "base.duration"),
    ({"x": {"path": "duration", "start": 1.0, "stop": 70.0, "num": 2}}, "x.stop"),
    ({"x": {**X, "step": 1}}, "x.step"),
]


@pytest.mark.parametrize(("change", "field"), BAD)
def test_bad_axes_get_a_4xx_naming_the_field(client, change, field):
    body = {"base": BASE, "x": X, "y": Y, "metrics": ["max_abs_error"], **change}
    # json.dumps writes NaN as the bare token (invalid JSON the server must still refuse well)
    r = client.post("/api/v1/map", content=json.dumps(body),
                    headers={"content-type": "application/json"})
    assert 400 <= r.status_code < 500, r.text
    assert r.json()["field"] == field, r.json()
    assert field in r.json()["detail"]


def test_too_many_cells_or_samples(client):
    # 100 x 100 cells of a 60-s run: 3e8 samples, far past the server's work bound
    body = {"base": {"duration": 60.0}, "x": {**X, "num": 100}, "y": {**Y, "num": 100}}
    r = client.post("/api/v1/map", json=body)
    assert r.status_code == 422 and r.json()["field"] == "y.num"
    assert "samples" in r.json()["detail"]
    assert client.get("/healthz").status_code == 200


def test_maps_beyond_the_concurrency_bound_are_told_to_retry(client, monkeypatch):
    from app.routers import map as map_router

    # as if that many maps were in flight: the next one gets a 429, nothing is computed
    monkeypatch.setattr(map_router, "_running", client.app.state.settings.max_running_maps)
    r = client.post("/api/v1/map", json={"x": X, "y": Y})
    assert r.status_code == 429 and r.headers["retry-after"] == "1"
    monkeypatch.setattr(map_router, "_running", 0)
    assert client.post("/api/v1/map", json={"x": X, "y": Y}).status_code == 200
