"""Loop analysis, the omega_0 periodogram, and the beam shape."""

import numpy as np
import pytest

from flexarm_core import (
    PlantParams,
    Scenario,
    beam_shape,
    estimate_omega0,
    free_oscillation,
    loop_analysis,
    margins,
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


def test_margins_of_the_inner_loop():
    loops = open_loops(Scenario())
    m = margins(loops["inner"])
    # the crossover lies between the pole location and the Nyquist frequency, with real phase margin
    assert 110 < m.gain_crossover < np.pi / 0.002
    assert 30 < m.phase_margin < 70


def test_loop_analysis_is_json_ready():
    la = loop_analysis(Scenario())
    assert len(la["poles"]["inner_design"]) == 4 and len(la["poles"]["sampled_true_z"]) == 7
    assert la["poles"]["spectral_radius"] < 1
    bode = la["bode"]["inner"]
    assert len(bode["omega"]) == len(bode["mag_db"]) == len(bode["phase_deg"])
    # the inner loop's gain falls through 0 dB at its gain crossover
    wc = la["margins"]["inner"]["gain_crossover"]
    assert np.interp(wc, bode["omega"], bode["mag_db"]) == pytest.approx(0.0, abs=0.5)


@pytest.mark.parametrize("mass", [0.03, 0.1])
def test_periodogram_finds_omega0(mass):
    pl = PlantParams(tip_mass=mass)
    t, gamma = free_oscillation(pl)
    assert estimate_omega0(t, gamma) == pytest.approx(pl.omega0, rel=0.02)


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
