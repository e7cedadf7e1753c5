"""The compiled kernel's contract: one run_one for single and batch runs, named slots, and the
measured signals a controller replay needs."""

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from flexarm_core import (
    SIGNALS,
    Scenario,
    batch_metrics,
    design_gpi,
    simulate,
    simulate_batch,
)
from flexarm_core import kernel as K
from flexarm_core.simulator import pack

VARIANTS = [
    {},
    {"sensors.torque_noise": 0.004, "sensors.seed": 7, "plant.tip_mass": 0.05},
    {"controller.discretization": "zoh", "controller.anti_windup": True,
     "plant.voltage_limit": 0.5},
    {"controller.discretization": "foh", "controller.inner_pole": 700.0},  # unstable
    {"controller.discretization": "euler", "duration": 1.0, "sample_time": 0.001},
    {"controller.discretization": "backward_diff", "plant.coulomb_friction": 0.05},
]


def test_simulate_and_the_batch_are_bitwise_identical():
    scs = [Scenario().replace(**v) for v in VARIANTS]
    batch = simulate_batch(scs)
    metrics = batch_metrics(scs)
    for sc, b, m in zip(scs, batch, metrics, strict=True):
        single = simulate(sc)
        assert single.signals.tobytes() == b.signals.tobytes()
        assert single.metrics == b.metrics == m
    assert not batch[3].metrics["stable"] and batch[0].metrics["stable"]


def test_parameters_sit_in_their_named_slots():
    sc = Scenario().replace(**{"plant.stiffness": 2.5, "controller.outer_pole": 9.0,
                               "controller.discretization": "foh", "sensors.seed": 12345})
    P, mv = pack(sc)
    assert P.shape == (K.N_PARAMS,)
    assert P[K.P_C] == 2.5 and P[K.P_OUTER_POLE] == 9.0 and P[K.P_SEED] == 12345
    assert P[K.P_METHOD] == 2 and P[K.P_TS] == 0.002 and P[K.P_DELAY] == 0.0
    np.testing.assert_array_equal(mv, [[0.0, 1.0, 0.5, 1.0]])


def test_kernel_design_equals_the_python_design():
    sc = Scenario().replace(**{"controller.design_tip_mass": 0.07, "controller.inner_pole": 150.0})
    P, _ = pack(sc)
    d = np.empty(K.N_DESIGN)
    K.design_from_params(P, d)
    ref = design_gpi(sc.plant, sc.controller, sc.sample_time)
    bo, ao, bi, ai = ref.discrete_coefficients()
    np.testing.assert_allclose(d[[K.D_GAMMA2, K.D_GAMMA1, K.D_GAMMA0]], ref.gamma, rtol=1e-15)
    np.testing.assert_allclose(d[[K.D_ALPHA3, K.D_ALPHA2, K.D_ALPHA1, K.D_ALPHA0]], ref.alpha,
                               rtol=1e-15)
    np.testing.assert_array_equal(d[[K.D_BO0, K.D_BO1]], bo)
    np.testing.assert_array_equal(d[[K.D_BI0, K.D_BI1, K.D_BI2, K.D_AI1, K.D_AI2]],
                                  np.r_[bi, ai[1:]])
    assert d[K.D_AO1] == ao[1] and d[K.D_W2] == pytest.approx(ref.w2, rel=1e-15)


def test_result_fields_are_the_signal_rows():
    r = simulate()
    assert r.signals.shape == (len(SIGNALS), 1501)
    for i, name in enumerate(SIGNALS):
        assert np.shares_memory(getattr(r, name), r.signals) and np.array_equal(
            getattr(r, name), r.signals[i], equal_nan=True)
    assert "__getattr__" not in type(r).__dict__


def test_measured_signals_are_what_the_sensors_give():
    sc = Scenario().replace(**{"sensors.encoder_resolution": 1e-3, "sensors.torque_noise": 0.01,
                               "sensors.seed": 3})
    r = simulate(sc)
    np.testing.assert_array_equal(r.theta_m_meas, np.floor(r.theta_m / 1e-3 + 0.5) * 1e-3)
    noise = r.gamma_meas - r.gamma
    # the gauge noise: zero-mean, the configured spread, and the seed's sequence
    assert abs(noise.mean()) < 4 * 0.01 / np.sqrt(noise.size)
    assert noise.std() == pytest.approx(0.01, rel=0.1)
    np.testing.assert_allclose(noise, np.random.RandomState(3).standard_normal(noise.size) * 0.01,
                               atol=1e-15)


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_replaying_the_measurements_through_an_independent_controller_gives_u(method):
    # the controller rebuilt from python-control's c2d and scipy's lfilter, fed what the
    # simulated controller saw, must compute the applied voltage (no saturation here)
    sc = Scenario().replace(**{"sensors.torque_noise": 0.002, "sensors.encoder_resolution": 5e-4,
                               "controller.discretization": method})
    r = simulate(sc)
    assert r.metrics["saturated_fraction"] == 0.0
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    outer = control.c2d(control.tf([d.gamma[1], d.gamma[2]], [1, d.gamma[0]]), 0.002, method)
    inner = control.c2d(control.tf(list(d.alpha[1:]), [1, d.alpha[0], 0]), 0.002, method)
    ref = sc.reference.evaluate(r.t)
    thm_ref = ref[0] + ref[2] / d.w2
    uc_ff = (ref[2] + ref[4] / d.w2 + d.B * (ref[1] + ref[3] / d.w2)) / d.A
    c, k, n = sc.plant.stiffness, sc.plant.motor_constant, sc.plant.gear_ratio
    e_o = ref[0] - (r.theta_m_meas - r.gamma_meas / c)
    yo = lfilter(np.squeeze(outer.num[0][0]), np.squeeze(outer.den[0][0]), e_o)
    e_i = thm_ref + yo - r.theta_m_meas
    v = lfilter(np.squeeze(inner.num[0][0]), np.squeeze(inner.den[0][0]), e_i)
    u = uc_ff + v + r.gamma_meas / (k * n)
    np.testing.assert_allclose(r.theta_mr, thm_ref + yo, atol=1e-9)
    np.testing.assert_allclose(r.u, u, atol=1e-8 * np.max(np.abs(u)))
