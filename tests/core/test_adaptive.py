"""Adaptive GPI (SPEC 9): the algebraic omega_0 estimator and the certainty-equivalence retune.

The estimator is checked against an independent computation: the same identity evaluated with
numpy on the signals of the FIXED controller's run (before its declaration the adaptive run is
that run, sample for sample) and against the true omega_0 of the plant.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_core import Scenario, simulate


def _sc(m: float, adaptive: bool, noisy: bool = False, **extra: object) -> Scenario:
    sensors = {"encoder_resolution": 7e-5, "torque_noise": 5e-4, "seed": 1} if noisy else \
        {"encoder_resolution": 0.0, "torque_noise": 0.0}
    d: dict = {"plant": {"tip_mass": m}, "sensors": sensors,
               "controller": {"adaptive": {"enabled": adaptive}}}
    d.update(extra)
    return Scenario.from_dict(d)


def test_noise_free_estimate_is_exact_to_1e6():
    for m in (0.015, 0.03, 0.09, 0.12):
        sc = _sc(m, True)
        r = simulate(sc)
        est = r.metrics["omega0_estimate"]
        assert est == pytest.approx(sc.plant.omega0, rel=1e-6)
        assert r.metrics["tip_mass_estimate"] == pytest.approx(m, rel=3e-6)
        k = int(round(r.metrics["identified_at"] / sc.sample_time))
        assert np.isnan(r.omega0_hat[:k]).all() and (r.omega0_hat[k:] == est).all()


def _numpy_estimate(r, t_id: float, t0: float = 0.5) -> float:
    """The identity n / d with Simpson's rule (scipy) on the fixed run's measured signals."""
    from scipy.integrate import simpson

    h = r.scenario.sample_time
    c = r.scenario.plant.stiffness
    k0, k1 = int(round(t0 / h)), int(round(t_id / h))
    tau = np.arange(k1 - k0 + 1) * h
    y = c * r.theta_m_meas[k0:k1 + 1] - r.gamma_meas[k0:k1 + 1]
    g = r.gamma_meas[k0:k1 + 1]
    t = tau[-1]
    num = simpson(((t - tau) ** 2 - 4 * (t - tau) * tau + tau ** 2) * y, x=tau)
    # Int^3 f = Int (t - tau)^2 / 2 f; Int^2(tau f) = Int (t - tau) tau f
    den = simpson((t - tau) ** 2 / 2 * tau ** 2 * g, x=tau)
    return float(np.sqrt(num / den))


def test_estimate_equals_an_independent_computation_and_the_cauchy_formulas():
    sc = _sc(0.06, True, noisy=True)
    a = simulate(sc)
    f = simulate(sc.replace(**{"controller.adaptive": {"enabled": False}}))
    k = int(round(a.metrics["identified_at"] / sc.sample_time))
    np.testing.assert_array_equal(a.u[:k + 1], f.u[:k + 1])  # the same run until declared
    assert a.metrics["omega0_estimate"] == pytest.approx(
        _numpy_estimate(f, a.metrics["identified_at"]), rel=1e-3)


@pytest.mark.parametrize("m", [0.015, 0.03, 0.06, 0.09, 0.12])
def test_noisy_estimate_within_2_percent_within_0_3_s(m):
    sc = _sc(m, True, noisy=True)
    r = simulate(sc)
    assert r.metrics["omega0_estimate"] == pytest.approx(sc.plant.omega0, rel=0.02)
    assert 0.0 < r.metrics["identified_at"] - 0.5 <= 0.3  # the move starts at 0.5 s


def test_three_times_the_design_mass_overshoot():
    fixed = simulate(Scenario.from_dict({"plant": {"tip_mass": 0.09}}))
    adapt = simulate(Scenario.from_dict({"plant": {"tip_mass": 0.09},
                                         "controller": {"adaptive": {"enabled": True}}}))
    assert 17.0 < fixed.metrics["overshoot"] < 21.0  # the paper's ~19 %
    assert adapt.metrics["overshoot"] < 2.0
    assert adapt.metrics["identified_at"] is not None


def test_at_the_design_mass_adaptive_changes_little():
    fixed = simulate(Scenario.from_dict({}))
    adapt = simulate(Scenario.from_dict({"controller": {"adaptive": {"enabled": True}}}))
    assert adapt.metrics["identified_at"] is not None
    assert np.abs(adapt.theta_t - fixed.theta_t).max() < 1e-3


@pytest.mark.parametrize("m", [0.015, 0.09, 0.12])
def test_bumpless_switch(m):
    """|delta u| into and at the switch (the first sample on the redesigned controller) is no
    larger than the largest normal sample-to-sample change of the same run before it (a
    redesign without the filter re-initialisation and the blend jumped 6.4 V at 90 g)."""
    r = simulate(_sc(m, True, noisy=False))
    k = int(round(r.metrics["identified_at"] / r.scenario.sample_time))
    du = np.abs(np.diff(r.u))
    assert du[k - 1:k + 1].max() <= du[:k - 1].max()


def _fixed_equals_adaptive(body: dict) -> None:
    fixed = simulate(Scenario.from_dict(body))
    body = {**body, "controller": {"adaptive": {"enabled": True}}}
    adapt = simulate(Scenario.from_dict(body))
    assert adapt.metrics["identified_at"] is None
    assert adapt.metrics["omega0_estimate"] is None and np.isnan(adapt.omega0_hat).all()
    np.testing.assert_array_equal(adapt.signals[:-1], fixed.signals[:-1])  # bit for bit


def test_no_move_no_retune():
    _fixed_equals_adaptive({"reference": {"moves": []}, "plant": {"tip_mass": 0.09}})


def test_tiny_move_no_retune():
    # 2e-5 rad: below one 7e-5 rad encoder step, the hub angle the estimator sees is garbage
    _fixed_equals_adaptive({"reference": {"moves": [{"to": 2e-5}]}, "plant": {"tip_mass": 0.09}})


def test_stuck_hub_no_retune():
    # friction far beyond the motor's torque: the hub never moves, the arm is not excited
    _fixed_equals_adaptive({"plant": {"tip_mass": 0.09, "coulomb_friction": 10.0},
                            "reference": {"moves": [{"to": 0.01}]}})


@pytest.mark.parametrize("field,value", [
    ("threshold", 0.0), ("threshold", 2.0), ("min_window", -1.0), ("max_window", 0.0),
    ("blend", -0.1), ("min_tip_mass", 0.0), ("enabled", 1), ("bogus", 1.0)])
def test_bad_settings_name_the_field(field, value):
    from flexarm_core import ScenarioError

    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"controller": {"adaptive": {field: value}}})
    assert e.value.field == f"controller.adaptive.{field}"


def test_cross_field_settings_name_the_field():
    from flexarm_core import ScenarioError

    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"controller": {"adaptive": {"min_window": 0.5, "max_window": 0.2}}})
    assert e.value.field == "controller.adaptive.max_window"


def test_rest_bad_settings_are_4xx_naming_the_field(client):
    for adaptive, fld in (({"threshold": 5.0}, "controller.adaptive.threshold"),
                          ({"enabled": "yes"}, "controller.adaptive.enabled"),
                          ({"nope": 1}, "controller.adaptive.nope"),
                          ({"min_window": 0.5, "max_window": 0.2},
                           "controller.adaptive.max_window")):
        r = client.post("/api/v1/simulate", json={"controller": {"adaptive": adaptive}})
        assert 400 <= r.status_code < 500, r.text
        assert r.json()["field"] == fld


def test_rest_preset_and_metrics(client):
    presets = {p["name"]: p for p in client.get("/api/v1/presets").json()["presets"]}
    sc = presets["unknown_payload"]["scenario"]
    sc.pop("disturbances", None)  # /simulate takes no loads (SPEC 8 runs go elsewhere)
    fields = {f["path"]: f for f in client.get("/api/v1/fields").json()["fields"]}
    assert fields["controller.adaptive.min_window"]["unit"] == "s"
    assert sc["controller"]["adaptive"]["enabled"] is True
    data = client.post("/api/v1/simulate", json=sc).json()
    m = data["metrics"]
    assert m["omega0_estimate"] == pytest.approx(Scenario.from_dict(sc).plant.omega0, rel=0.02)
    assert m["tip_mass_estimate"] == pytest.approx(0.09, rel=0.04)
    assert m["overshoot"] < 2.0 and 0.5 < m["identified_at"] <= 0.8
    hat = data["omega0_hat"]
    seen = [v for v in hat if v is not None]
    assert hat[0] is None and seen and seen == pytest.approx([m["omega0_estimate"]] * len(seen))
    sc["controller"]["adaptive"]["enabled"] = False
    fixed = client.post("/api/v1/simulate", json=sc).json()["metrics"]
    assert fixed["identified_at"] is None and fixed["overshoot"] > 15.0
