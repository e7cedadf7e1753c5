"""Loads on the arm (SPEC 8): steady errors against the analytic ones, exact load edges and
impulses, decay with damping, and validation that names the field."""

import math

import numpy as np
import pytest

from flexarm_core import PlantParams, Scenario, ScenarioError, design_gpi, simulate, simulate_open_loop
from flexarm_core.beam import modal_beam
from flexarm_core.disturbances import MAX_DISTURBANCES

from .modal_reference import integrate_modal

ROD = {"plant.beam_mass": 0.0095, "plant.modes": 3, "plant.damping_ratio": 0.01,
       "controller.outer_pole": 8.0}  # a = 8: the rod's stable design (see test_beam)


def held(disturbances, duration=8.0, **changes):
    """The arm held at 0 (no move) while the loads act."""
    sc = Scenario.from_dict({"reference": {"moves": []}, "duration": duration,
                             "disturbances": disturbances})
    return sc.replace(**changes) if changes else sc


def analytic_tip_error(sc: Scenario, T: float) -> float:
    """T / (c (1 + C_o(0))), C_o(0) = gamma_0 / gamma_2: the outer loop has no integral
    action, the inner one holds theta_m on its reference."""
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    g2, _, g0 = d.gamma
    return T / (sc.plant.stiffness * (1 + g0 / g2))


@pytest.mark.parametrize("changes", [{}, ROD], ids=["paper", "rod"])
@pytest.mark.parametrize("ideal", [True, False], ids=["ideal", "friction+encoder"])
def test_a_constant_tip_torque_leaves_the_analytic_steady_error(changes, ideal):
    T = 0.02
    sc = held([{"kind": "tip_torque", "start": 0.5, "stop": None, "value": T}], **changes)
    sc = sc.ideal() if ideal else sc
    expected = analytic_tip_error(sc, T)
    if not changes:
        assert expected / T == pytest.approx(2.78, abs=0.01)  # the 2.8 rad per N m
    r = simulate(sc)
    assert r.metrics["final_error"] == pytest.approx(expected, rel=0.02)
    assert r.error[-1] < 0  # pushed forward: theta_t > theta_t* = 0
    assert np.all(r.theta_t[r.t < 0.5] == 0.0)  # nothing before the load starts


@pytest.mark.parametrize("changes,ideal", [({}, True), (ROD, True), (ROD, False)],
                         ids=["paper-ideal", "rod-ideal", "rod-friction+encoder"])
def test_a_constant_hub_torque_is_rejected(changes, ideal):
    # (the paper's beam with friction is left out: it has no damping, so once the hub sticks
    # the tip rings about it for ever, ~2.6e-4 rad here; the damped rod settles)
    # 2 N m on the gear output: twice what the Coulomb friction (n Gc = 1 N m) can hold
    sc = held([{"kind": "hub_torque", "start": 0.5, "stop": None, "value": 2.0}], **changes)
    sc = sc.ideal() if ideal else sc
    r = simulate(sc)
    assert r.metrics["max_abs_error"] > 2e-4  # it did push the arm ...
    assert r.metrics["final_error"] < 1e-4  # ... and the inner loop's integral action won
    assert r.metrics["final_error"] < 0.1 * r.metrics["max_abs_error"]


def test_load_edges_between_samples_are_exact():
    t = np.arange(401) * 0.002
    u = 0.3 * np.sin(2 * np.pi * 1.7 * t)
    pl = PlantParams(beam_mass=0.0095, modes=3, damping_ratio=0.02, coulomb_friction=0.02)
    loads = [("tip", 0.1013, 0.3021, 0.05), ("hub", 0.2507, math.inf, -0.8),
             ("tip", 0.6001, 0.6009, -0.3)]  # the last one starts and ends inside a sample
    dist = [{"kind": "tip_torque" if k == "tip" else "hub_torque", "start": s,
             "stop": None if math.isinf(e) else e, "value": v} for k, s, e, v in loads]
    r = simulate_open_loop(u, pl, disturbances=dist)
    ref = integrate_modal(pl, u, 0.002, loads)
    scale = np.max(np.abs(ref), axis=0)
    assert np.max(np.abs(ref - r.plant_state.T) / scale) < 1e-7


def test_the_paper_beam_takes_loads_through_the_exact_one_mode_equations():
    # massless beam: m L^2 theta_t'' = c (theta_m - theta_t) + T, so a tip torque on the
    # clamped (stuck) hub gives theta_t - theta_m = T / c (1 - cos w0 t) exactly
    pl = PlantParams()
    T = 0.01
    r = simulate_open_loop(np.zeros(201), pl, disturbances=[
        {"kind": "tip_torque", "start": 0.0, "stop": None, "value": T}])
    assert np.all(r.theta_m == 0.0)  # friction holds: the drive T is far below n Gc
    np.testing.assert_allclose(r.theta_t, T / pl.stiffness * (1 - np.cos(pl.omega0 * r.t)),
                               rtol=0, atol=1e-14)


def test_an_impulse_jumps_the_momentum_and_the_modes_ring_down_with_their_damping():
    zeta = 0.02
    pl = PlantParams(beam_mass=0.0095, modes=3, damping_ratio=zeta, coulomb_friction=0.0,
                     viscous_friction=0.0)
    P = 1e-3  # [N m s]
    n = 2001
    r = simulate_open_loop(np.zeros(n), pl, disturbances=[
        {"kind": "tip_impulse", "start": 0.1003, "value": P}])
    b = modal_beam(pl)
    Mm = b.mass_matrix()
    nq = Mm.shape[0]
    H = Mm[0] @ r.plant_state[nq:]  # angular momentum about the hub axis
    assert np.all(H[r.t < 0.1] == 0.0)
    # no torque on the free arm: H = P from the impulse on (modal damping is internal)
    np.testing.assert_allclose(H[r.t > 0.1004], P, rtol=1e-9)
    # every mode rings, and mode i decays as exp(-zeta w_i t): fit the log-envelope of q_2
    q = r.modal
    assert np.all(np.max(np.abs(q[:, r.t > 0.1004]), axis=1) > 0)
    w2 = b.omega[1]
    t = r.t
    win1 = (t > 0.2) & (t < 0.3)
    win2 = (t > 1.2) & (t < 1.3)
    a1, a2 = np.max(np.abs(q[1, win1])), np.max(np.abs(q[1, win2]))
    rate = math.log(a1 / a2) / 1.0
    assert rate == pytest.approx(zeta * w2, rel=0.05)
    # no damping: the modes keep ringing at full amplitude
    pl0 = PlantParams(beam_mass=0.0095, modes=3, coulomb_friction=0.0, viscous_friction=0.0)
    r0 = simulate_open_loop(np.zeros(n), pl0, disturbances=[
        {"kind": "tip_impulse", "start": 0.1003, "value": P}])
    q0 = r0.modal[1]
    assert np.max(np.abs(q0[win2])) == pytest.approx(np.max(np.abs(q0[win1])), rel=0.02)


def test_an_impulse_excites_the_closed_loop_arm_which_settles_back():
    sc = held([{"kind": "tip_impulse", "start": 0.5, "value": 2e-3}], duration=6.0, **ROD)
    r = simulate(sc)
    assert r.metrics["stable"]
    assert r.metrics["max_abs_error"] > 1e-2
    assert np.max(np.abs(r.modal[1:, (r.t > 0.5) & (r.t < 0.7)])) > 1e-6  # higher modes rang
    assert r.metrics["final_error"] < 1e-3


def test_no_move_holds_the_arm_at_zero():
    r = simulate(held([], duration=1.0))
    assert np.all(r.theta_t == 0.0) and np.all(r.u == 0.0)
    assert r.metrics["overshoot"] == 0.0
    assert Scenario.from_dict({"reference": {"moves": []}}).to_dict()["reference"] == {"moves": []}


def test_round_trip_and_sweep_paths():
    d = [{"kind": "tip_torque", "start": 1.0, "stop": 2.0, "value": 0.01},
         {"kind": "hub_torque", "start": 0.0, "stop": None, "value": -0.1},
         {"kind": "tip_impulse", "start": 0.3, "value": 1e-3}]
    sc = Scenario.from_dict({"disturbances": d})
    assert sc.to_dict()["disturbances"] == d
    assert Scenario.from_dict(sc.to_dict()) == sc
    assert sc.replace(**{"disturbances.0.value": 0.5}).disturbances[0].value == 0.5
    assert Scenario().to_dict()["disturbances"] == []


@pytest.mark.parametrize("items,field", [
    ("x", "disturbances"),
    ([1], "disturbances.0"),
    ([{"start": 1}], "disturbances.0.kind"),
    ([{"kind": "wind"}], "disturbances.0.kind"),
    ([{"kind": "tip_torque", "value": float("nan")}], "disturbances.0.value"),
    ([{"kind": "tip_torque", "value": "1"}], "disturbances.0.value"),
    ([{"kind": "tip_torque", "value": 1e3}], "disturbances.0.value"),
    ([{"kind": "hub_torque", "start": -1}], "disturbances.0.start"),
    ([{"kind": "hub_torque", "start": 2, "stop": 1}], "disturbances.0.stop"),
    ([{"kind": "hub_torque", "stop": "later"}], "disturbances.0.stop"),
    ([{}, {"kind": "tip_impulse", "start": 1, "stop": 2}], "disturbances.1.stop"),
    ([{"kind": "tip_torque", "force": 1}], "disturbances.0.force"),
    ([{"kind": "tip_torque"}] * (MAX_DISTURBANCES + 1), "disturbances"),
])
def test_bad_disturbances_name_the_field(items, field):
    if items and items[0] == {}:
        items = [{"kind": "tip_torque"}, *items[1:]]
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"disturbances": items})
    assert e.value.field == field


def test_sixteen_loads_run_within_the_bounds():
    d = [{"kind": ("tip_torque", "hub_torque", "tip_impulse")[i % 3], "start": 0.1 * i + 0.0013,
          **({} if i % 3 == 2 else {"stop": 0.1 * i + 0.05}), "value": 1e-3}
         for i in range(MAX_DISTURBANCES)]
    r = simulate(Scenario.from_dict({"disturbances": d, "plant": {"beam_mass": 0.0095,
                                                                 "modes": 4}}))
    assert r.metrics["aborted"] is None and np.isfinite(r.theta_t).all()
