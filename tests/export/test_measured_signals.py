"""Results carry what the controller saw (theta_m_meas, gamma_meas) in the library, REST JSON,
CSV and the stream, so that any run can be replayed through an exported controller."""

from __future__ import annotations

import asyncio
import csv
import io
import json
from typing import Any

import numpy as np
import websockets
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


def test_the_stream_carries_them(server: Any) -> None:
    """The real websocket on a loopback uvicorn, JSON chunks."""
    r = simulate(SC)

    async def go() -> dict[str, list[float]]:
        got: dict[str, list[float]] = {"theta_m_meas": [], "gamma_meas": []}
        async with websockets.connect(f"{server.ws_url}/api/v1/stream?tab=export-test") as ws:
            await ws.send(json.dumps({"type": "run", "id": "m", "scenario": SC, "pace": "fast"}))
            async with asyncio.timeout(60):
                while True:
                    msg = json.loads(await ws.recv())
                    if msg.get("id") != "m":
                        continue
                    if msg["type"] == "chunk":
                        for k in got:
                            got[k].extend(msg[k])
                    if msg["type"] in ("done", "error"):
                        assert msg["type"] == "done", msg
                        return got

    got = asyncio.run(go())
    np.testing.assert_array_equal(got["theta_m_meas"], r.theta_m_meas)
    np.testing.assert_array_equal(got["gamma_meas"], r.gamma_meas)
