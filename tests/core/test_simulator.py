"""The sampled-data simulator: accuracy, friction, robustness, sensors, metrics."""

import math

import numpy as np
import pytest

from flexarm_core import (
    PlantParams,
    Scenario,
    batch_metrics,
    simulate,
    simulate_batch,
    simulate_open_loop,
)

from .reference_integrator import integrate


@pytest.mark.parametrize("friction", [0.0, 0.02, 0.05])
def test_matches_an_independent_fine_integrator(friction):
    sc = Scenario().replace(**{"plant.coulomb_friction": friction})
    r = simulate(sc)
    ref = integrate(sc.plant, r.u, sc.sample_time)
    assert np.max(np.abs(ref[:, 2] - r.theta_t)) < 1e-6
    assert np.max(np.abs(ref[:, 0] - r.theta_m)) < 1e-6
    if friction:  # the run really did stick and slip
        assert np.sum(np.diff(r.theta_m) == 0.0) > 50


def test_stick_slip_open_loop_matches_the_fine_integrator():
    # a voltage that reverses and dwells near breakaway: many stick and slip events
    t = np.arange(1001) * 0.002
    u = 0.2 * np.sin(2 * np.pi * 1.3 * t) + 0.05 * np.sign(np.sin(2 * np.pi * 4.1 * t))
    pl = PlantParams(coulomb_friction=0.03)
    r = simulate_open_loop(u, pl)
    ref = integrate(pl, u, 0.002)
    assert np.max(np.abs(ref[:, 2] - r.theta_t)) < 1e-6
    assert np.max(np.abs(ref[:, 0] - r.theta_m)) < 1e-6


def test_paper_scenario_tracks_the_reference():
    m = simulate().metrics
    assert m["stable"] and not m["diverged"]
    assert m["max_abs_error"] < 1e-3  # a fraction of a milliradian, as in Fig. 6
    assert m["peak_voltage"] < 10.0  # "never reaches values which saturate the amplifier"
    assert m["saturated_fraction"] == 0.0
    assert m["overshoot"] < 0.1


def test_coulomb_friction_without_compensation_is_rejected_by_the_loop():
    r = simulate(Scenario().replace(**{"plant.coulomb_friction": 0.05}))
    assert r.metrics["final_error"] < 1e-3
    # and the hub really sticks at times (no chattering through zero velocity)
    assert np.sum(np.diff(r.theta_m) == 0.0) > 100


def test_hub_holds_still_below_breakaway():
    pl = PlantParams(coulomb_friction=0.02)
    below = simulate_open_loop(np.full(1000, 0.95 * pl.coulomb_friction / pl.motor_constant), pl)
    assert np.all(below.theta_m == 0.0) and np.all(below.theta_t == 0.0)
    above = simulate_open_loop(np.full(1000, 1.05 * pl.coulomb_friction / pl.motor_constant), pl)
    assert above.theta_m[-1] > 1e-3


@pytest.mark.parametrize("factor", [2.0, 4.0])
def test_heavier_tip_than_designed_is_stable_and_converges(factor):
    sc = Scenario().replace(**{"plant.tip_mass": 0.03 * factor, "duration": 8.0})
    r = simulate(sc)
    assert r.metrics["stable"]
    assert r.metrics["final_error"] < 1e-3
    assert np.max(np.abs(r.u)) <= sc.plant.voltage_limit


def test_voltage_never_exceeds_the_limit_when_saturating():
    sc = Scenario().replace(**{"controller.outer_pole": 40.0, "plant.voltage_limit": 1.0})
    r = simulate(sc)
    assert r.metrics["saturated_fraction"] > 0.0
    assert np.max(np.abs(r.u)) <= 1.0


def test_hub_torque_is_the_spring_torque():
    r = simulate()
    np.testing.assert_allclose(r.gamma, 1.585 * (r.theta_m - r.theta_t), rtol=0, atol=1e-15)


def test_error_is_reference_minus_tip_and_feedforward_is_eq_13():
    r = simulate()
    np.testing.assert_array_equal(r.error, r.theta_t_ref - r.theta_t)
    ref = Scenario().reference.evaluate(r.t)
    np.testing.assert_allclose(r.theta_m_ref, ref[0] + ref[2] / (1.585 / (0.03 * 0.25)), atol=1e-12)
    np.testing.assert_allclose(r.t, np.arange(1501) * 0.002, atol=1e-12)


def test_noise_is_seeded():
    sc = Scenario().replace(**{"sensors.torque_noise": 0.005})
    a, b = simulate(sc), simulate(sc)
    other = simulate(sc.replace(**{"sensors.seed": 1}))
    np.testing.assert_array_equal(a.signals, b.signals)
    assert np.max(np.abs(a.u - other.u)) > 1e-3
    assert np.max(np.abs(a.u - simulate(Scenario()).u)) > 1e-3


def test_encoder_quantisation_is_felt():
    coarse = simulate(Scenario().replace(**{"sensors.encoder_resolution": 5e-3}))
    perfect = simulate(Scenario().replace(**{"sensors.encoder_resolution": 0.0}))
    assert coarse.metrics["rms_error"] > 2 * perfect.metrics["rms_error"]
    # the voltage chatters with the quantised hub angle (about 1700x rougher here)
    assert np.abs(np.diff(coarse.u)).mean() > 100 * np.abs(np.diff(perfect.u)).mean()


def test_metrics_equal_what_the_arrays_give():
    for sc in (Scenario(), Scenario().replace(**{"plant.tip_mass": 0.09, "plant.voltage_limit": 0.5})):
        r = simulate(sc)
        m = r.metrics
        e = r.theta_t_ref - r.theta_t
        assert m["max_abs_error"] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
        assert m["rms_error"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
        assert m["final_error"] == pytest.approx(abs(e[-1]), rel=1e-12)
        assert m["peak_voltage"] == pytest.approx(np.max(np.abs(r.u)), rel=1e-12)
        assert m["peak_torque"] == pytest.approx(np.max(np.abs(r.gamma)), rel=1e-12)
        assert m["saturated_fraction"] == pytest.approx(
            np.mean(np.abs(r.u) >= sc.plant.voltage_limit * (1 - 1e-12)))
        after = r.t >= 0.5
        over = max(0.0, np.max(r.theta_t[after] - 1.0)) * 100
        assert m["overshoot"] == pytest.approx(over, rel=1e-9, abs=1e-12)
        outside = np.nonzero(after & (np.abs(r.theta_t - 1.0) > 0.02))[0]
        if m["settling_time"] is None:
            assert outside.size and outside[-1] == r.t.size - 1
        else:
            expect = r.t[outside[-1] + 1] - 0.5 if outside.size else 0.0
            assert m["settling_time"] == pytest.approx(expect)


def test_settling_and_overshoot_with_a_heavy_tip():
    m = simulate(Scenario().replace(**{"plant.tip_mass": 0.06})).metrics
    assert 5.0 < m["overshoot"] < 20.0
    assert 0.8 < m["settling_time"] < 2.5


def test_unstable_design_is_flagged_and_the_run_stays_finite():
    r = simulate(Scenario().replace(**{"controller.inner_pole": 1500.0}))
    assert not r.metrics["stable"] and r.metrics["spectral_radius"] > 1.0
    assert np.all(np.abs(r.u) <= 10.0)
    assert np.isfinite(r.signals[:-1]).all() and np.isnan(r.omega0_hat).all()  # adaptive off


def test_anti_windup_helps_when_saturating():
    base = {"plant.voltage_limit": 0.4, "reference.moves.0.duration": 0.5, "duration": 4.0}
    plain = simulate(Scenario().replace(**base))
    aw = simulate(Scenario().replace(**base, **{"controller.anti_windup": True}))
    # the paper's law winds up: the tip overshoots by half the move; conditioned, it does not
    assert plain.metrics["saturated_fraction"] > 0.5 and plain.metrics["overshoot"] > 20
    assert aw.metrics["overshoot"] < 1.0 and aw.metrics["settling_time"] is not None
    assert aw.metrics["saturated_fraction"] < 0.3


def test_batch_equals_single_runs():
    scs = [Scenario().replace(**{"plant.tip_mass": m, "sensors.torque_noise": s})
           for m, s in [(0.02, 0.0), (0.05, 0.002), (0.1, 0.0)]]
    scs.append(Scenario().replace(**{"duration": 1.0}))
    batch = simulate_batch(scs)
    metrics = batch_metrics(scs)
    for sc, b, m in zip(scs, batch, metrics, strict=True):
        single = simulate(sc)
        np.testing.assert_array_equal(single.signals, b.signals)
        assert single.metrics == b.metrics == m


def test_last_move_metrics_with_several_moves_and_a_hold():
    moves = [{"to": 1.0, "start": 0.2, "duration": 0.6}, {"to": 0.4, "start": 1.2, "duration": 0.6},
             {"to": 0.4, "start": 2.0, "duration": 0.5}]  # the last one holds: nothing to judge
    sc = Scenario.from_dict({"reference": {"moves": moves}, "plant": {"tip_mass": 0.06}, "duration": 5.0})
    r = simulate(sc)
    m = r.metrics
    after = r.t >= 1.2  # the last move that moves: 1.0 -> 0.4 from t = 1.2 s
    under = max(0.0, np.max(0.4 - r.theta_t[after])) / 0.6 * 100  # beyond the target, downwards
    assert m["overshoot"] == pytest.approx(under, rel=1e-9) and m["overshoot"] > 1.0
    outside = np.nonzero(after & (np.abs(r.theta_t - 0.4) > 0.02 * 0.6))[0]
    assert m["settling_time"] == pytest.approx(r.t[outside[-1] + 1] - 1.2)


def test_a_move_after_the_end_has_no_overshoot():
    sc = Scenario.from_dict({"reference": {"moves": [{"to": 1.0, "start": 5.0, "duration": 1.0}]}})
    m = simulate(sc).metrics
    assert m["overshoot"] is None and m["settling_time"] is None and m["max_abs_error"] == 0.0


@pytest.mark.parametrize("res", [1e-20, 1e-300])
def test_a_tiny_encoder_step_is_a_perfect_encoder(res):
    tiny = simulate(Scenario().replace(**{"sensors.encoder_resolution": res}))
    perfect = simulate(Scenario().replace(**{"sensors.encoder_resolution": 0.0}))
    np.testing.assert_allclose(tiny.theta_t, perfect.theta_t, atol=1e-12)


def test_breakaway_then_reversal_within_one_sample_matches_the_fine_integrator():
    # a voltage that barely breaks away and reverses at the sample rate: velocity zeros start
    # from rest inside a sample
    t = np.arange(2001) * 0.002
    pl = PlantParams(coulomb_friction=0.02)
    u = (0.0955 + 0.002 * np.sin(2 * np.pi * 3 * t)) * np.where((np.arange(t.size) // 3) % 2, 1, -1)
    r = simulate_open_loop(u, pl)
    ref = integrate(pl, u, 0.002)
    assert np.max(np.abs(r.theta_m)) > 5e-7  # it moves (a micro-radian), and it sticks
    assert np.sum(np.diff(r.theta_m) == 0.0) > 100
    # at this scale only an exact event treatment agrees: to 1e-12 rad (seen: 1e-17)
    assert np.max(np.abs(ref[:, 0] - r.theta_m)) < 1e-12
    assert np.max(np.abs(ref[:, 2] - r.theta_t)) < 1e-12
