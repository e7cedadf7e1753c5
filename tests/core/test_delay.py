"""controller.computation_delay: u_k computed at t_k is applied over [t_k+1, t_k+2)."""

import control
import numpy as np
import pytest
from scipy.signal import lfilter

from flexarm_core import Scenario, ScenarioError, closed_loop_matrix, design_gpi, simulate
from flexarm_core.analysis import sampled_plant


def _controller_output(sc, r):
    """The voltage an independent controller (python-control c2d + lfilter) computes from
    what the simulated one measured, saturated."""
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    Ts = sc.sample_time
    method = sc.controller.discretization
    outer = control.c2d(control.tf([d.gamma[1], d.gamma[2]], [1, d.gamma[0]]), Ts, method)
    inner = control.c2d(control.tf(list(d.alpha[1:]), [1, d.alpha[0], 0]), Ts, method)
    ref = sc.reference.evaluate(r.t)
    thm_ref = ref[0] + ref[2] / d.w2
    uc_ff = (ref[2] + ref[4] / d.w2 + d.B * (ref[1] + ref[3] / d.w2)) / d.A
    pl = sc.plant
    e_o = ref[0] - (r.theta_m_meas - r.gamma_meas / pl.stiffness)
    yo = lfilter(np.squeeze(outer.num[0][0]), np.squeeze(outer.den[0][0]), e_o)
    v = lfilter(np.squeeze(inner.num[0][0]), np.squeeze(inner.den[0][0]), thm_ref + yo - r.theta_m_meas)
    u = uc_ff + v + r.gamma_meas / (pl.motor_constant * pl.gear_ratio)
    return np.clip(u, -pl.voltage_limit, pl.voltage_limit)


def test_applied_voltage_is_the_controller_output_one_sample_later():
    sc = Scenario().replace(**{"controller.computation_delay": 1, "sensors.torque_noise": 0.002})
    r = simulate(sc)
    assert r.metrics["stable"] and r.metrics["max_abs_error"] < 5e-3
    u_cmd = _controller_output(sc, r)
    assert r.u[0] == 0.0  # nothing computed yet over [0, Ts)
    np.testing.assert_allclose(r.u[1:], u_cmd[:-1], atol=1e-8 * np.max(np.abs(u_cmd)))
    # and without the delay the same construction gives u itself, unshifted
    r0 = simulate(sc.replace(**{"controller.computation_delay": 0}))
    np.testing.assert_allclose(r0.u, _controller_output(sc, r0), atol=1e-8 * np.max(np.abs(r0.u)))
    assert np.max(np.abs(r.u[1:] - _controller_output(sc, r)[1:])) > 1e-3  # the shift matters


def _delayed_loop_poles(sc):
    """The linearised sampled loop with a one-sample delay block, by python-control
    interconnection (independent of the kernel's matrices)."""
    pl, Ts = sc.plant, sc.sample_time
    d = design_gpi(pl, sc.controller, Ts)
    P = sampled_plant(pl, Ts)
    est = control.ss([], [], [], [[1, -1, 1 / pl.stiffness]], dt=Ts,
                     inputs=["r", "thm", "gam"], outputs=["e_o"])
    Co = control.ss(control.c2d(d.outer, Ts, sc.controller.discretization), inputs=["e_o"],
                    outputs=["thmr"])
    ei = control.summing_junction(inputs=["thmr", "-thm"], output="e_i", dt=Ts)
    Ci = control.ss(control.c2d(d.inner, Ts, sc.controller.discretization), inputs=["e_i"],
                    outputs=["uc"])
    comp = control.ss([], [], [], [[1, 1 / (pl.motor_constant * pl.gear_ratio)]], dt=Ts,
                      inputs=["uc", "gam"], outputs=["u_cmd"])
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], dt=Ts, inputs=["u_cmd"], outputs=["u"])
    sys = control.interconnect([P, est, Co, ei, Ci, comp, delay], inplist=["r"], outlist=["e_o"])
    return sys.poles()


@pytest.mark.parametrize("changes", [{}, {"plant.tip_mass": 0.09}, {"controller.inner_pole": 60.0},
                                     {"controller.discretization": "zoh", "controller.outer_pole": 8.0}])
def test_delayed_loop_poles_equal_a_python_control_interconnection(changes):
    sc = Scenario().replace(**changes, **{"controller.computation_delay": 1})
    F = closed_loop_matrix(sc)
    assert F.shape == (8, 8)
    ref = _delayed_loop_poles(sc)
    assert ref.size == 8
    mine = np.linalg.eigvals(F)
    np.testing.assert_allclose(np.sort(np.abs(mine)), np.sort(np.abs(ref)), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(mine), np.sort_complex(ref), atol=1e-6)
    assert simulate(sc).metrics["spectral_radius"] == pytest.approx(np.max(np.abs(ref)), rel=1e-8)


def test_the_delay_costs_stability():
    # without a delay the sampled loop stays stable up to p ~ 550 rad/s at Ts = 2 ms; one
    # sample of delay loses it by p = 200 (radius 1.024 there, 0.978 without)
    for p in (200.0, 300.0):
        fast = Scenario().replace(**{"controller.inner_pole": p})
        m0 = simulate(fast).metrics
        m1 = simulate(fast.replace(**{"controller.computation_delay": 1})).metrics
        assert m0["stable"] and not m1["stable"], p
        assert m1["spectral_radius"] > 1.02


def test_delay_is_validated():
    for bad in (2, -1, 0.5, "1"):
        with pytest.raises(ScenarioError) as e:
            Scenario.from_dict({"controller": {"computation_delay": bad}})
        assert e.value.field == "controller.computation_delay"
