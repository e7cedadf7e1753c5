"""Work budget and cancel (issue 15): an expensive run stops and says why; a cancel token stops
a batch of them from another thread; sane runs never abort."""

import threading

import numpy as np
import pytest

from flexarm_core import (
    CancelToken,
    Scenario,
    WorkBudget,
    batch_metrics,
    simulate,
    simulate_batch,
)
from flexarm_core import kernel as K
from flexarm_core.simulator import pack, pack_plant

EXPENSIVE = {"controller": {"inner_pole": 5000},
             "plant": {"stiffness": 1e4, "motor_inertia": 1e-8, "viscous_friction": 10,
                       "gear_ratio": 1000},
             "sensors": {"torque_noise": 10}, "sample_time": 1e-5, "duration": 2}


def _presets():
    from app.presets import presets

    return [Scenario.from_dict(p["scenario"]) for p in presets()]


def test_the_expensive_scenario_aborts_early_with_a_reason():
    sc = Scenario.from_dict(EXPENSIVE)
    r = simulate(sc)
    m = r.metrics
    assert m["aborted"] is not None and m["aborted"].startswith("work budget exceeded at t = ")
    assert m["aborted"].endswith("(Newton iterations)")
    assert not m["diverged"]
    t_abort = float(m["aborted"].split("t = ")[1].split(" s")[0])
    # 200,000 + 200 k units against ~1,500 per sample: stopped after ~160 of 200,001 samples
    assert 0.0 < t_abort < 5e-3
    ok = np.isfinite(r.theta_t)
    assert ok.sum() == pytest.approx(t_abort / 1e-5 + 1, abs=1.5)
    assert not ok[-1] and np.all(np.isnan(r.u[~ok]))
    np.testing.assert_allclose(r.t, np.arange(r.t.size) * 1e-5, rtol=1e-12)  # times stay
    assert m["final_error"] is None and m["settle_after_move"] is None
    assert m["max_abs_error"] is not None  # over what ran


def test_sane_runs_never_abort():
    base = Scenario()
    runs = [*_presets(), base,
            base.replace(**{"plant.coulomb_friction": 1.0, "sensors.torque_noise": 0.05}),
            base.replace(**{"sample_time": 1e-5, "plant.coulomb_friction": 0.08,
                            "sensors.torque_noise": 0.003}),
            base.replace(**{"duration": 120.0, "sample_time": 0.001,
                            "plant.coulomb_friction": 0.08, "sensors.torque_noise": 0.003}),
            base.replace(**{"controller.inner_pole": 1500.0}),
            base.replace(**{"reference.moves.0.to": 3.0, "reference.moves.0.duration": 0.3})]
    for m in batch_metrics(runs):
        assert m["aborted"] is None
    # and the budget is far from binding: the heaviest spends < 1/5 of its allowance
    for sc in runs:
        P, mv = pack(sc)
        out = np.empty((K.N_SIGNALS, sc.n_samples))
        met = np.empty(K.N_RESULTS)
        MP, dist = pack_plant(sc)
        K.run_one(P, mv, np.empty(0), np.zeros(K.N_TOKEN, np.int64), out, met,
                  np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX)), MP, dist, np.empty((0, 0)))
        assert met[K.M_WORK] < 0.2 * (P[K.P_WORK_BASE] + P[K.P_WORK_PER_SAMPLE] * sc.n_samples)


def test_a_tighter_budget_stops_a_friction_heavy_run_and_an_unlimited_one_does_not():
    sc = Scenario().replace(**{"plant.coulomb_friction": 1.0, "sensors.torque_noise": 0.05})
    tight = simulate(sc, budget=WorkBudget(base=100.0, per_sample=1.0)).metrics
    assert tight["aborted"] is not None and "work budget exceeded" in tight["aborted"]
    free = simulate(sc, budget=WorkBudget.unlimited()).metrics
    assert free["aborted"] is None and free["final_error"] is not None
    assert free == simulate(sc).metrics  # the default budget does not bind here


def test_a_cancel_token_set_from_another_thread_stops_a_batch_of_expensive_runs():
    # unlimited budget: each of these would run ~15 s of CPU; the token must stop them
    scs = [Scenario.from_dict({**EXPENSIVE, "sensors": {"torque_noise": 10, "seed": s}})
           for s in range(6)]
    token = CancelToken()
    result: list = []
    th = threading.Thread(target=lambda: result.append(
        batch_metrics(scs, budget=WorkBudget.unlimited(), cancel=token)))
    th.start()
    started = threading.Event()
    while th.is_alive() and not started.wait(0.01):
        if token.started >= 1:
            started.set()
    assert started.is_set(), "the batch ended before any run started"
    token.cancel()
    th.join(timeout=600)
    assert not th.is_alive()
    (metrics,) = result
    reasons = [m["aborted"] for m in metrics]
    assert all(r is not None and r.startswith("cancelled at t = ") for r in reasons), reasons
    times = [float(r.split("t = ")[1].split(" s")[0]) for r in reasons]
    assert max(times) < 2.0  # none ran to its end
    assert all(m["final_error"] is None for m in metrics)


def test_a_cancelled_token_stops_single_and_full_batch_runs_before_they_start():
    token = CancelToken()
    token.cancel()
    r = simulate(Scenario(), cancel=token)
    assert r.metrics["aborted"] == "cancelled at t = 0 s" and np.isnan(r.theta_t).all()
    batch = simulate_batch([Scenario(), Scenario()], cancel=token)
    assert all(b.metrics["aborted"] == "cancelled at t = 0 s" for b in batch)
    # a fresh token runs normally
    assert simulate(Scenario(), cancel=CancelToken()).metrics["aborted"] is None
