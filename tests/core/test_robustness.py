"""The real loop's margins (broken at the actuator) against python-control's own interconnection
of the same sampled loop, evaluated independently."""

from __future__ import annotations

import control
import numpy as np
import pytest

from flexarm_core import (
    Scenario,
    actuator_loop,
    actuator_margins,
    closed_loop_matrix,
    design_gpi,
    sampled_plant,
    simulate,
)

TS = 0.002


def reference_H(sc: Scenario, delay: int = 0) -> control.StateSpace:
    """H from the applied voltage to the computed one, built block by block with python-control
    (ZOH plant by c2d, the controllers from c2d, the estimate, the compensation)."""
    pl, Ts = sc.plant, sc.sample_time
    d = design_gpi(pl, sc.controller, Ts)
    P = sampled_plant(pl, Ts)
    est = control.ss([], [], [], [[-1.0, 1.0 / pl.stiffness]], dt=Ts, inputs=["thm", "gam"],
                     outputs=["e_o"])  # e_o = 0 - (theta_m - Gamma / c)
    Co = control.ss(control.c2d(d.outer, Ts, method=sc.controller.discretization),
                    inputs=["e_o"], outputs=["thmr"])
    ei = control.summing_junction(inputs=["thmr", "-thm"], output="e_i", dt=Ts)
    Ci = control.ss(control.c2d(d.inner, Ts, method=sc.controller.discretization),
                    inputs=["e_i"], outputs=["uc"])
    comp = control.ss([], [], [], [[1.0, 1.0 / (pl.motor_constant * pl.gear_ratio)]], dt=Ts,
                      inputs=["uc", "gam"], outputs=["ucomp"])
    blocks = [P, est, Co, ei, Ci, comp]
    out = "ucomp"
    if delay:
        blocks.append(control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], dt=Ts, inputs=["ucomp"],
                                 outputs=["ud"]))
        out = "ud"
    return control.interconnect(blocks, inplist=["u"], outlist=[out])


def reference_L(H: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    return -np.asarray(control.frequency_response(H, omega).complex).ravel()


def reference_margins(H: control.StateSpace) -> tuple[float, float]:
    """(smallest phase margin [deg], its crossover [rad/s]) from python-control's frequency
    response on a fine grid, crossings by bisection on that response."""
    wn = np.pi / TS
    w = np.logspace(np.log10(wn) - 5, np.log10(wn) - 1e-9, 20000)
    mag = np.abs(reference_L(H, w))
    idx = np.flatnonzero(np.sign(np.log(mag[:-1])) != np.sign(np.log(mag[1:])))
    assert idx.size, "no gain crossover"
    best = (np.inf, np.nan)
    for i in idx:
        lo, hi = w[i], w[i + 1]
        for _ in range(60):
            mid = np.sqrt(lo * hi)
            m = abs(reference_L(H, np.array([mid]))[0])
            if (m > 1) == (mag[i] > 1):
                lo = mid
            else:
                hi = mid
        v = reference_L(H, np.array([lo]))[0]
        pm = (np.degrees(np.angle(v)) + 360.0) % 360.0 - 180.0
        if pm < best[0]:
            best = (pm, lo)
    return best


def closed_loop_radius(H: control.StateSpace, k: float) -> float:
    """Spectral radius of u = v + k H u (python-control's feedback, positive sign)."""
    cl = control.feedback(k * H, 1, sign=1)
    return float(np.max(np.abs(cl.poles())))


CASES = [
    {},
    {"controller.outer_pole": 40.0, "controller.inner_pole": 400.0},
    {"controller.inner_pole": 300.0},
    {"plant.tip_mass": 0.09},
    {"controller.discretization": "zoh", "controller.inner_pole": 150.0},
    {"controller.outer_pole": 5.0, "controller.inner_pole": 50.0},
]


@pytest.mark.parametrize("changes", CASES)
@pytest.mark.parametrize("delay", [0, 1])
def test_actuator_margins_equal_python_controls_interconnection(changes, delay):
    sc = Scenario().replace(**changes)
    H_ref = reference_H(sc, delay)
    loop = actuator_loop(sc, delay=delay)
    m = actuator_margins(sc, loop)
    # the closed-form response is python-control's, point by point
    w = np.logspace(-1, np.log10(np.pi / TS) - 1e-9, 300)
    np.testing.assert_allclose(loop.open_loop(w), reference_L(H_ref, w), rtol=1e-7)
    # stability from python-control's closed loop
    rho = closed_loop_radius(H_ref, 1.0)
    assert m.stable == (rho < 1.0)
    pm_ref, wc_ref = reference_margins(H_ref)
    assert m.phase_margin_deg == pytest.approx(pm_ref, abs=0.5)
    assert m.crossover_rad_s == pytest.approx(wc_ref, rel=1e-3)
    if m.stable:
        assert m.delay_margin_s == pytest.approx(np.radians(pm_ref) / wc_ref, rel=0.02)
        # the gain margins bracket the gains where python-control's closed loop goes unstable
        for gm in (m.gain_margin_upper, m.gain_margin_lower):
            if gm is not None:
                assert closed_loop_radius(H_ref, gm * 0.99) < 1.0 < closed_loop_radius(H_ref, gm * 1.01) \
                    or closed_loop_radius(H_ref, gm * 1.01) < 1.0 < closed_loop_radius(H_ref, gm * 0.99)
        if m.gain_margin_upper is not None:
            assert closed_loop_radius(H_ref, 0.99 * m.gain_margin_upper) < 1.0
        # |1 + L| is never smaller than the reported minimum on python-control's response
        w = np.logspace(0, np.log10(np.pi / TS) - 1e-9, 5000)
        assert np.min(np.abs(1 + reference_L(H_ref, w))) >= m.min_return_difference - 1e-9


def test_paper_design_margins():
    m = actuator_margins(Scenario())
    assert m.stable
    assert m.phase_margin_deg == pytest.approx(36.8, abs=0.3)
    assert m.crossover_rad_s == pytest.approx(151.9, rel=0.01)
    assert m.gain_margin_upper == pytest.approx(5.41, rel=0.01)
    # conditionally stable: the gain may also not fall below ~0.17
    assert 0.1 < m.gain_margin_lower < 0.25
    assert m.delay_margin_s == pytest.approx(4.2e-3, rel=0.03)
    assert 0.5 < m.min_return_difference < 0.7


def test_too_fast_an_inner_loop_is_unstable_with_a_negative_margin():
    sc = Scenario().replace(**{"controller.inner_pole": 700.0})
    m = actuator_margins(sc)
    assert m.stable is False
    assert m.phase_margin_deg <= 0
    assert m.delay_margin_s is None and m.gain_margin_upper is None
    assert closed_loop_radius(reference_H(sc), 1.0) > 1.0


@pytest.mark.parametrize("changes", [{}, {"controller.outer_pole": 30.0, "controller.inner_pole": 150.0},
                                     {"controller.inner_pole": 300.0}])
def test_a_computation_delay_lowers_the_phase_margin(changes):
    sc = Scenario().replace(**changes)
    m0 = actuator_margins(sc, actuator_loop(sc, delay=0))
    m1 = actuator_margins(sc, actuator_loop(sc, delay=1))
    # the scenario's own field gives the same loop
    assert actuator_margins(sc.replace(**{"controller.computation_delay": 1})) == m1
    # one sample at the crossover costs about omega_c Ts rad of phase
    assert m1.phase_margin_deg < m0.phase_margin_deg - 0.5 * np.degrees(m0.crossover_rad_s * TS)
    # on the unit circle a sample of delay is exactly exp(-j omega Ts): the loop survives it
    # exactly when its delay margin exceeds Ts (p = 300: 0.8 ms, so it goes unstable)
    assert m1.stable == (m0.delay_margin_s > TS)
    if m1.stable:
        assert m1.delay_margin_s == pytest.approx(m0.delay_margin_s - TS, rel=0.05)


@pytest.mark.parametrize("delay", [0, 1])
def test_closed_loop_poles_equal_the_kernels_loop_matrix(delay):
    """The margins' loop and the simulator's `stable` metric judge the same loop."""
    for changes in CASES:
        sc = Scenario().replace(**changes, **{"controller.computation_delay": delay})
        got = np.sort_complex(actuator_loop(sc).closed_loop_poles())
        want = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(sc)))
        assert got.size == want.size == 7 + delay
        np.testing.assert_allclose(np.sort(np.abs(got)), np.sort(np.abs(want)), rtol=1e-9, atol=1e-12)
        m = actuator_margins(sc)
        assert m.stable == simulate(sc).metrics["stable"]
