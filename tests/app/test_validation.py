"""Bad input: a 4xx naming the field, never a 500, and the server stays healthy."""

import json

import pytest

BAD_BODIES = [
    ({"plant": {"tip_mass": -0.03}}, "plant.tip_mass"),
    ({"plant": {"tip_mass": 0}}, "plant.tip_mass"),
    ({"controller": {"design_tip_mass": 0}}, "controller.design_tip_mass"),
    ({"controller": {"outer_pole": 0}}, "controller.outer_pole"),
    ({"controller": {"inner_pole": -110}}, "controller.inner_pole"),
    ({"plant": {"tip_mass": "0.03"}}, "plant.tip_mass"),
    ({"plant": {"tip_mass": True}}, "plant.tip_mass"),
    ({"duration": "3"}, "duration"),
    ({"plant": {"tip_mas": 0.03}}, "plant.tip_mas"),
    ({"gravity": 9.81}, "gravity"),
    ({"controller": {"discretization": "rk4"}}, "controller.discretization"),
    ({"duration": 61.0}, "duration"),
    ({"duration": 60.0, "sample_time": 1e-4}, "sample_time"),
    ({"sample_time": 0.5}, "sample_time"),
    ({"sensors": {"seed": -1}}, "sensors.seed"),
    ({"reference": {"moves": [{}] * 65}}, "reference.moves"),  # (no move at all is allowed)
    (
        {
            "reference": {
                "moves": [{"to": 1, "start": 0, "duration": 1}, {"to": 2, "start": 0.2, "duration": 1}]
            }
        },
        "reference.moves.1.start",
    ),
    ({"reference": {"moves": [{"duration": 0}]}}, "reference.moves.0.duration"),
    ({"plant": 5}, "plant"),
]


@pytest.mark.parametrize("body,field", BAD_BODIES)
def test_bad_field_is_named(client, body, field):
    r = client.post("/api/v1/simulate", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
    assert r.json()["detail"].startswith(field)


@pytest.mark.parametrize(
    "raw,field",
    [
        (b'{"plant": {"tip_mass": NaN}}', "plant.tip_mass"),
        (b'{"plant": {"stiffness": Infinity}}', "plant.stiffness"),
        (b'{"duration": -Infinity}', "duration"),
    ],
)
def test_non_finite_numbers_are_refused(client, raw, field):
    r = client.post("/api/v1/simulate", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["field"] == field


@pytest.mark.parametrize("raw", [b"{", b"not json", b'{"plant": }', b"\xff\xfe"])
def test_malformed_json_is_a_400(client, raw):
    r = client.post("/api/v1/simulate", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 400 and r.json()["field"] == "body"


def test_oversized_body_is_refused(client):
    big = json.dumps({"plant": {}, "pad": "x" * (1 << 20)}).encode()
    r = client.post("/api/v1/simulate", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "body" in r.json()["detail"]


def test_deeply_nested_json_is_refused(client):
    deep = b"[" * 50_000 + b"]" * 50_000
    r = client.post("/api/v1/simulate", content=deep, headers={"content-type": "application/json"})
    assert r.status_code == 400


@pytest.mark.parametrize(
    "body,field",
    [
        ({"sweep": {"plant.tip_mass": [0.03, -1.0]}}, "sweep.plant.tip_mass.1"),
        ({"sweep": {"plant.colour": [1, 2]}}, "sweep.plant.colour"),
        ({"sweep": {"plant.tip_mass": list(range(1, 10002))}}, "sweep"),
        ({"sweep": {"plant.tip_mass": [0.1] * 200, "controller.outer_pole": [1.0] * 200}}, "sweep"),
        ({"sweep": {"plant.tip_mass": [0.1, 0.2], "controller.outer_pole": [1.0]}, "mode": "zip"}, "sweep"),
        ({"sweep": {}}, "sweep"),
        ({"sweep": {"plant.tip_mass": []}}, "sweep.plant.tip_mass"),
        ({"sweep": {"plant.tip_mass": [0.1]}, "mode": "diagonal"}, "mode"),
        ({"base": {"plant": {"tip_mass": -1}}, "sweep": {"plant.tip_mass": [0.1]}}, "base.plant.tip_mass"),
        ({"base": {"duration": 100}, "sweep": {"plant.tip_mass": [0.1]}}, "base.duration"),
        ({"sweep": {"duration": [1.0, 100.0]}}, "sweep.duration.1"),
    ({"sweep": {"plant.tip_mass": [10**400]}}, "sweep.plant.tip_mass.0"),
    ],
)
def test_bad_sweeps_name_the_field(client, body, field):
    r = client.post("/api/v1/batch", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field


def test_server_still_healthy_after_abuse(client):
    for body, _ in BAD_BODIES:
        client.post("/api/v1/simulate", json=body)
    assert client.get("/healthz").json()["status"] == "ok"
    assert client.post("/api/v1/simulate", json={}).status_code == 200
