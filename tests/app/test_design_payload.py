"""The design a stream's `started` frame carries: closed form, no python-control per run."""

from __future__ import annotations

import control
import numpy as np
import pytest

from app.payloads import design_payload, stream_design_payload
from flexarm_core import Scenario


def test_a_fresh_design_for_a_stream_never_calls_python_control(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("python-control called on the stream path")

    sc = Scenario().replace(**{"controller.outer_pole": 13.37, "controller.inner_pole": 123.45})
    for name in ("tf", "c2d", "ss", "margin", "interconnect", "feedback"):
        monkeypatch.setattr(control, name, refuse)
    out = stream_design_payload(sc)
    assert "margins" not in out
    assert out["gains"]["gamma_2"] == pytest.approx(3 * 13.37)


def test_the_stream_design_equals_design_without_the_margins_and_matches_c2d():
    sc = Scenario()
    full, light = design_payload(sc), stream_design_payload(sc)
    assert {k: v for k, v in full.items() if k != "margins"} == light
    g2, g1, g0 = (light["gains"][k] for k in ("gamma_2", "gamma_1", "gamma_0"))
    ref = control.c2d(control.tf([g1, g0], [1.0, g2]), sc.sample_time, method="tustin")
    np.testing.assert_allclose(light["discrete"]["outer"]["num"], np.squeeze(ref.num[0][0]), rtol=1e-12)
    np.testing.assert_allclose(light["discrete"]["outer"]["den"], np.squeeze(ref.den[0][0]), rtol=1e-12)
    # the paper's (29) and (31)
    assert light["outer"]["num"] == pytest.approx([1.044, -27.82], rel=1e-3)
    assert light["inner"]["den"] == pytest.approx([1.0, 424.85, 0.0], rel=1e-4)
