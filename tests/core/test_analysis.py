"""Loop analysis (typed results, Bode convention, design view), the omega_0 periodogram, and
the beam shape."""

import control
import numpy as np
import pytest

from flexarm_core import (
    Bode,
    LoopAnalysis,
    PlantParams,
    Scenario,
    beam_shape,
    design_loops,
    design_margins,
    estimate_omega0,
    free_oscillation,
    loop_analysis,
    open_loops,
    sampled_poles,
    sampled_poles_fast,
    simulate,
)


@pytest.mark.parametrize("changes", [{}, {"plant.tip_mass": 0.12}, {"controller.inner_pole": 1500.0},
                                     {"controller.discretization": "zoh"}])
def test_sampled_poles_from_python_control_equal_the_fast_ones(changes):
    sc = Scenario().replace(**changes)
    slow, fast = sampled_poles(sc), sampled_poles_fast(sc)
    assert slow.size == fast.size == 7
    np.testing.assert_allclose(np.sort(np.abs(slow)), np.sort(np.abs(fast)), rtol=1e-8)
    assert simulate(sc).metrics["spectral_radius"] == pytest.approx(np.max(np.abs(slow)), rel=1e-8)


def test_sampled_loop_with_the_design_plant_sits_near_the_placed_poles():
    # with the true mass equal to the design mass, the slowest poles are near exp(-a Ts)
    z = sampled_poles(Scenario())
    slowest = np.max(np.abs(z))
    assert abs(slowest - np.exp(-12 * 0.002)) < 5e-3


def test_stability_is_lost_with_too_fast_an_inner_loop():
    assert simulate(Scenario()).metrics["stable"]
    assert not simulate(Scenario().replace(**{"controller.inner_pole": 600.0})).metrics["stable"]


@pytest.mark.parametrize("changes", [{}, {"controller.outer_pole": 40.0},
                                     {"controller.inner_pole": 300.0, "plant.tip_mass": 0.06}])
def test_design_view_margins_equal_python_controls(changes):
    """Where python-control's `margin` is right (one crossover), the closed-form ones agree."""
    sc = Scenario().replace(**changes)
    ours = design_margins(sc)
    for name, loop in open_loops(sc).items():
        _gm, pm, _wpc, wgc = control.margin(loop)
        assert ours[name].phase_margin_deg == pytest.approx(pm, abs=1e-6), name
        assert ours[name].crossover_rad_s == pytest.approx(wgc, rel=1e-8), name
    inner = ours["inner"]
    # the inner loop (a double integrator with PI-like lead) is conditionally stable: only a
    # lower gain margin, at its phase crossover
    assert inner.gain_margin_upper is None
    assert inner.gain_margin_lower == pytest.approx(control.margin(open_loops(sc)["inner"])[0],
                                                    rel=1e-8)


def test_the_outer_design_loop_reads_a_negative_phase_margin_but_is_stable():
    """At the paper's a = 12 the outer loop's crossover lies where the undamped beam has turned
    the phase past -180 deg: PM -24.9 deg for a loop whose closed-loop poles are all at -12."""
    m = design_margins(Scenario())["outer"]
    assert m.stable
    assert m.phase_margin_deg == pytest.approx(-24.88, abs=0.05)
    assert len(m.gain_crossovers) == 2


def test_loop_analysis_is_typed_and_consistent():
    la = loop_analysis(Scenario())
    assert isinstance(la, LoopAnalysis)
    assert la.poles.inner_design.size == 4 and la.poles.sampled_z.size == 7
    assert la.poles.spectral_radius < 1
    assert set(la.bode) == {"actuator", "outer", "outer_true", "inner"}
    inner = la.bode["inner"]
    assert isinstance(inner, Bode)
    assert inner.omega.shape == inner.magnitude_db.shape == inner.phase_deg.shape
    # the inner loop's gain falls through 0 dB at its gain crossover
    wc = la.design_view["inner"].crossover_rad_s
    assert np.interp(np.log(wc), np.log(inner.omega), inner.magnitude_db) == pytest.approx(0.0, abs=0.1)
    # the actuator loop's Bode and Nyquist are the same response
    ny = la.nyquist
    np.testing.assert_allclose(20 * np.log10(np.hypot(ny.real, ny.imag)),
                               la.bode["actuator"].magnitude_db, rtol=1e-12)
    assert la.actuator.stable == (la.poles.spectral_radius < 1)


@pytest.mark.parametrize("a", [3.0, 12.0, 40.0])
def test_bode_phase_follows_the_minus_180_convention(a):
    la = loop_analysis(Scenario().replace(**{"controller.outer_pole": a}))
    for name, b in la.bode.items():
        first = b.phase_deg[np.isfinite(b.phase_deg)][0]
        assert -360.0 < first <= 0.0, (name, first)
    # the inner loop is a double integrator at low frequency: -180 deg, not +180
    assert la.bode["inner"].phase_deg[0] == pytest.approx(-180.0, abs=1.0)
    # python-control's phase of the same loop, unwrapped, differs only by whole turns
    omega = la.bode["inner"].omega
    ref = np.degrees(np.unwrap(np.angle(control.frequency_response(
        open_loops(Scenario().replace(**{"controller.outer_pole": a}))["inner"], omega).complex.ravel())))
    turns = (la.bode["inner"].phase_deg - ref) / 360.0
    np.testing.assert_allclose(turns, np.round(turns[0]), atol=1e-9)


def test_no_spurious_magnitudes_at_omega0():
    """a = 40: the outer loop has poles at +-j omega0; the plot has no -326 dB artefact and the
    phase falls by 180 deg across the undamped pole pair (indented to the right)."""
    sc = Scenario().replace(**{"controller.outer_pole": 40.0})
    la = loop_analysis(sc)
    for name, b in la.bode.items():
        finite = b.magnitude_db[np.isfinite(b.magnitude_db)]
        assert finite.min() > -150, name
    loop = design_loops(sc)["outer"]
    w0 = sc.plant.omega0
    w = np.array([w0 * (1 - 1e-6), w0, w0 * (1 + 1e-6)])
    ph = loop.phase_deg(w)
    assert ph[2] - ph[0] == pytest.approx(-180.0, abs=1e-3)
    mag = np.abs(loop(w))
    assert mag[0] > 1e5 and mag[2] > 1e5
    m = la.design_view["outer"]
    assert m.gain_margin_upper is None or m.gain_margin_upper > 1e-3  # no 4.7e-17 "margin"


@pytest.mark.parametrize("mass", [0.03, 0.1])
def test_periodogram_finds_omega0(mass):
    pl = PlantParams(tip_mass=mass)
    t, gamma = free_oscillation(pl)
    assert estimate_omega0(t, gamma) == pytest.approx(pl.omega0, rel=0.02)


def test_estimate_omega0_refuses_a_signal_without_oscillation():
    t = np.arange(5000) * 0.002
    with pytest.raises(ValueError, match="constant"):
        estimate_omega0(t, np.full(t.size, 0.3))
    with pytest.raises(ValueError, match="drift"):
        estimate_omega0(t, 0.2 * t)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="stands out"):
        estimate_omega0(t, rng.standard_normal(t.size))
    # a ringing in the same noise is still found
    sig = np.sin(14.54 * t) + 0.3 * rng.standard_normal(t.size)
    assert estimate_omega0(t, sig) == pytest.approx(14.54, rel=0.005)


def test_beam_shape_puts_the_tip_at_theta_t():
    pts = beam_shape(0.8, 0.79, 0.5, 41)
    assert pts[0] == pytest.approx([0.0, 0.0])
    tip_angle = np.arctan2(pts[-1, 1], pts[-1, 0])
    assert tip_angle == pytest.approx(0.79, abs=1e-4)
    # the root leaves the hub along the hub's direction (clamped beam: zero slope)
    root = np.arctan2(pts[1, 1], pts[1, 0])
    assert root == pytest.approx(0.8, abs=1e-3)
    straight = beam_shape(0.3, 0.3, 0.5, 5)
    np.testing.assert_allclose(np.hypot(*straight.T), np.linspace(0, 0.5, 5), atol=1e-15)


def test_beam_shape_clamps_a_deflection_past_the_model():
    # 10 rad of deflection would put the tip 5 m off a 0.5 m beam
    wild = beam_shape(0.0, -10.0, 0.5, 9)
    assert np.hypot(*wild[-1]) > 4.0
    clamped = beam_shape(0.0, -10.0, 0.5, 9, max_deflection=0.3)
    np.testing.assert_allclose(clamped, beam_shape(0.0, -0.3, 0.5, 9), atol=1e-15)
    assert np.hypot(*clamped[-1]) < 0.6
    # within the range nothing changes
    np.testing.assert_allclose(beam_shape(0.2, 0.1, 0.5, 9, max_deflection=0.3),
                               beam_shape(0.2, 0.1, 0.5, 9))


@pytest.mark.parametrize("overrides", [{}, {"controller.computation_delay": 1},
                                       {"plant.beam_mass": 0.05, "plant.modes": 3},
                                       {"controller.inner_pole": 700.0}])
def test_a_run_carries_the_poles_its_stable_metric_reads(overrides):
    # the stream's started frame shows r.poles instead of a second eigen-decomposition
    sc = Scenario().replace(**overrides)
    r = simulate(sc)
    z = sampled_poles_fast(sc)
    assert r.poles is not None and np.array_equal(r.poles, z)
    assert r.metrics["spectral_radius"] == float(np.max(np.abs(z)))
    assert r.metrics["stable"] == bool(np.max(np.abs(z)) < 1.0)
