"""Results carry what the controller saw (theta_m_meas, gamma_meas) in the library, REST JSON,
CSV and the stream, so that any run can be replayed through an exported controller."""

from __future__ import annotations

import csv
import io

import numpy as np
from fastapi.testclient import TestClient

from flexarm_core import Scenario, simulate
from flexarm_core.kernel import noise_sequence

SC = {"sensors": {"encoder_resolution": 1e-3, "torque_noise": 0.003, "seed": 9},
      "duration": 1.6}


def test_library_signals_are_the_quantised_angle_and_the_noisy_torque() -> None:
    sc = Scenario.from_dict(SC)
    r = simulate(sc)
    # independent: round to the encoder's step, add the seeded gauge noise
    np.testing.assert_array_equal(r.theta_m_meas, np.floor(r.theta_m / 1e-3 + 0.5) * 1e-3)
    np.testing.assert_array_equal(r.gamma_meas, r.gamma + noise_sequence(9, r.t.size, 0.003))
    assert np.max(np.abs(r.theta_m_meas - r.theta_m)) <= 0.5e-3 + 1e-15
    assert np.std(r.gamma_meas - r.gamma) > 0.002
    ideal = simulate(sc.ideal())  # perfect sensors: the controller sees the truth
    np.testing.assert_array_equal(ideal.theta_m_meas, ideal.theta_m)
    np.testing.assert_array_equal(ideal.gamma_meas, ideal.gamma)


def test_rest_json_and_csv_carry_them_at_full_precision(client: TestClient) -> None:
    r = simulate(SC)
    js = client.post("/api/v1/simulate", json=SC).json()
    np.testing.assert_array_equal(js["theta_m_meas"], r.theta_m_meas)
    np.testing.assert_array_equal(js["gamma_meas"], r.gamma_meas)
    rows = list(csv.DictReader(io.StringIO(client.post("/api/v1/simulate?format=csv", json=SC).text)))
    np.testing.assert_array_equal([float(x["theta_m_meas"]) for x in rows], r.theta_m_meas)
    np.testing.assert_array_equal([float(x["gamma_meas"]) for x in rows], r.gamma_meas)


def test_the_stream_carries_them(client: TestClient) -> None:
    r = simulate(SC)
    got: dict[str, list[float]] = {"theta_m_meas": [], "gamma_meas": []}
    with client.websocket_connect("/api/v1/stream") as ws:
        ws.send_json({"type": "run", "id": "m", "scenario": SC})
        for _ in range(1000):
            msg = ws.receive_json()
            if msg["type"] == "chunk":
                for k in got:
                    got[k].extend(msg[k])
            if msg["type"] in ("done", "error"):
                break
    assert msg["type"] == "done", msg
    np.testing.assert_array_equal(got["theta_m_meas"], r.theta_m_meas)
    np.testing.assert_array_equal(got["gamma_meas"], r.gamma_meas)
