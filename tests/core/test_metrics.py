"""SPEC 7's honest metrics, on hand-built signals with hand-computed values and on real runs."""

import math

import numpy as np
import pytest

from flexarm_core import METRIC_DEFINITIONS, METRIC_UNITS, METRICS, Scenario, simulate
from flexarm_core import kernel as K

T = np.round(np.arange(11) * 0.1, 12)
# a move 0 -> 1 from t = 0.2 s lasting 0.4 s (it ends at 0.6 s)
THETA_T = np.array([0.0, 0.0, 0.2, 0.6, 0.9, 1.05, 1.015, 0.995, 1.012, 1.003, 1.0])
REF = np.array([0.0, 0.0, 0.1, 0.5, 0.9, 0.99, 1.0, 1.0, 1.0, 1.0, 1.0])
DEFLECTION = np.array([0.0, 0.0, 0.03, 0.05, -0.12, 0.02, 0.01, 0.0, 0.0, 0.0, 0.0])
MOVES = np.array([[0.0, 1.0, 0.2, 0.4]])


def _metrics(deflection=DEFLECTION, n_ok=11, theta_t=THETA_T):
    out = np.zeros((K.N_SIGNALS, T.size))
    out[K.S_T] = T
    out[K.S_THETA_T] = theta_t
    out[K.S_THETA_T_REF] = REF
    out[K.S_ERROR] = REF - theta_t
    out[K.S_THETA_M] = theta_t + deflection
    out[K.S_U] = np.linspace(-1.0, 1.0, T.size)
    out[K.S_GAMMA] = 1.585 * deflection
    met = np.empty(K.N_RESULTS)
    K.compute_metrics(out, MOVES, 10.0, n_ok, met)
    return dict(zip(METRICS, met[: K.N_METRICS], strict=True))


def test_hand_built_run():
    m = _metrics()
    assert m["max_deflection"] == pytest.approx(0.12, abs=1e-15)
    assert m["model_valid"] == 0.0  # 0.12 rad > the 0.1 rad small-deflection bound
    # from the END of the move (0.6 s), 1 % band = 0.01: outside at 0.6 (0.015) and 0.8
    # (0.012), inside from 0.9 on
    assert m["settle_after_move"] == pytest.approx(0.3, abs=1e-12)
    # after 0.6 s the largest |error| is 0.015 (at 0.6 s itself)
    assert m["residual_vibration"] == pytest.approx(0.015, abs=1e-12)
    # SPEC 4's settling time counts from the START (0.2 s), 2 % band: last outside at 0.5 s
    assert m["settling_time"] == pytest.approx(0.4, abs=1e-12)
    assert m["overshoot"] == pytest.approx(5.0, abs=1e-9)


def test_small_deflection_is_valid_and_a_stopped_run_is_not():
    assert _metrics(DEFLECTION * 0.8)["model_valid"] == 1.0  # 0.096 rad
    stopped = _metrics(DEFLECTION * 0.8, n_ok=8)
    assert stopped["model_valid"] == 0.0
    for name in ("settle_after_move", "residual_vibration", "final_error", "settling_time"):
        assert math.isnan(stopped[name])
    assert stopped["max_deflection"] == pytest.approx(0.096, abs=1e-15)


def test_never_settling_after_the_move_is_undefined():
    theta_t = THETA_T.copy()
    theta_t[-1] = 1.02  # outside the 1 % band at the last sample
    m = _metrics(theta_t=theta_t)
    assert math.isnan(m["settle_after_move"])
    assert m["residual_vibration"] == pytest.approx(0.02, abs=1e-12)


def test_metrics_of_a_real_run_equal_what_its_arrays_give():
    for sc in (Scenario(), Scenario().replace(**{"plant.tip_mass": 0.06}),
               Scenario().replace(**{"sensors.torque_noise": 0.003})):
        r = simulate(sc)
        m = r.metrics
        defl = np.abs(r.theta_m - r.theta_t)
        assert m["max_deflection"] == np.max(defl)
        assert m["model_valid"] is bool(np.max(defl) <= 0.1)
        after = r.t >= 1.5 - 1e-12  # the move ends at 0.5 + 1.0 s
        assert m["residual_vibration"] == np.max(np.abs(r.error[after]))
        outside = np.nonzero(after & (np.abs(r.theta_t - 1.0) > 0.01))[0]
        if outside.size == 0:
            assert m["settle_after_move"] == 0.0
        else:
            assert m["settle_after_move"] == pytest.approx(r.t[outside[-1] + 1] - 1.5, abs=1e-12)
    heavy = simulate(Scenario().replace(**{"plant.tip_mass": 0.06})).metrics
    # the heavy tip rings after the move: it settles well after the reference has stopped
    assert heavy["settle_after_move"] > 0.3 and heavy["residual_vibration"] > 0.05


def test_a_large_fast_saturated_move_leaves_the_model():
    sc = Scenario().replace(**{"reference.moves.0.to": 3.0, "reference.moves.0.duration": 0.3})
    m = simulate(sc).metrics
    assert m["saturated_fraction"] > 0.1
    assert m["max_deflection"] > 0.1 and m["model_valid"] is False
    paper = simulate().metrics
    assert paper["model_valid"] is True and paper["max_deflection"] < 0.05


def test_every_metric_has_a_unit_and_a_definition():
    for name in (*METRICS, "stable", "spectral_radius", "diverged", "aborted"):
        assert name in METRIC_UNITS and METRIC_DEFINITIONS[name].endswith(".")
    assert "linearised sampled loop stable" in METRIC_DEFINITIONS["stable"].lower()
    assert str(K.MODEL_DEFLECTION_LIMIT) in METRIC_DEFINITIONS["model_valid"]


def test_rms_voltage_after_the_move_on_hand_built_signals():
    # u = -1, -0.8, ..., 1 at t = 0, 0.1, ..., 1; the move ends at 0.6 s: u = 0.2, 0.4, ..., 1.0
    m = _metrics()
    assert m["rms_voltage_after_move"] == pytest.approx(math.sqrt(2.2 / 5), rel=1e-15)
    # a stopped run has no "after the move" to judge
    assert math.isnan(_metrics(n_ok=8)["rms_voltage_after_move"])


def test_rms_voltage_after_the_move_is_the_rms_of_the_simulated_voltage_there():
    # numpy on the simulated voltage signal, independent of the kernel's loop
    quiet = Scenario().replace(**{"sensors.encoder_resolution": 0.0, "plant.coulomb_friction": 0.0})
    noisy = Scenario().replace(**{"sensors.torque_noise": 0.003})
    late = Scenario().replace(**{"reference.moves.0.start": 1.0, "reference.moves.0.duration": 1.5})
    values = {}
    for name, sc in (("paper", Scenario()), ("quiet", quiet), ("noisy", noisy), ("late", late)):
        r = simulate(sc)
        move = sc.reference.moves[-1]
        after = r.t >= move.start + move.duration - 1e-12
        expected = float(np.sqrt(np.mean(r.u[after] ** 2)))
        assert r.metrics["rms_voltage_after_move"] == pytest.approx(expected, rel=1e-12)
        values[name] = r.metrics["rms_voltage_after_move"]
    assert METRIC_UNITS["rms_voltage_after_move"] == "V"
    # gauge noise is what it measures: with 3 mN m of noise the voltage after the move is far
    # livelier than the paper's run, which in turn carries the encoder's quantisation
    assert values["noisy"] > 5 * values["paper"]
    assert values["quiet"] < values["paper"]
