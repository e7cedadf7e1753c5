"""The beam with mass and N modes (SPEC 8): frequencies against the exact continuum equations,
the one-mode path untouched, exact stick-slip against an independent integrator, energy."""

import itertools
import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from flexarm_core import (
    PlantParams,
    Scenario,
    ScenarioError,
    actuator_loop,
    actuator_margins,
    beam_shape,
    design_gpi,
    free_oscillation_peaks,
    modal_beam_shape,
    plant_frequencies,
    simulate,
    simulate_open_loop,
)
from flexarm_core import kernel as K
from flexarm_core.beam import clamped_frequencies, free_frequencies, modal_beam
from flexarm_core.modal_analysis import modal_actuator_loop
from flexarm_core.modal_plant import modal_plant
from flexarm_core.simulator import pack, pack_plant

from .modal_reference import integrate_modal

ROD = {"plant.beam_mass": 0.0095, "plant.modes": 3, "plant.damping_ratio": 0.01}


def spec_roots(mu: float, n: int) -> np.ndarray:
    """Roots of SPEC 8's 1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x), unscaled,
    found by a sign scan and brentq."""
    def f(x):
        return 1 + math.cos(x) * math.cosh(x) + mu * x * (math.cos(x) * math.sinh(x)
                                                         - math.sin(x) * math.cosh(x))
    xs = np.linspace(1e-3, (n + 1) * math.pi, 4000)
    v = [f(x) for x in xs]
    return np.array([brentq(f, xs[i], xs[i + 1], xtol=1e-15)
                     for i in range(xs.size - 1) if v[i] * v[i + 1] < 0][:n])


def exact_free(pl: PlantParams, n: int) -> np.ndarray:
    """Hub free on its inertia J n^2 (pinned, no friction): the continuum's frequency
    determinant, absolute deflection y = a cosh + b cos + c sinh + d sin (beta x)."""
    L, EI, M = pl.length, pl.flexural_rigidity, pl.tip_mass
    rhoA, Ih = pl.beam_mass / L, pl.motor_inertia * pl.gear_ratio**2

    def det(x):
        b = x / L
        w2 = b**4 * EI / rhoA
        ch, sh, c, s = np.cosh(x), np.sinh(x), np.cos(x), np.sin(x)
        E3 = EI * b**3
        A = np.array([
            [1, 1, 0, 0],  # y(0) = 0
            [EI * b**2, -EI * b**2, Ih * w2 * b, Ih * w2 * b],  # EI y''(0) = -Ih w^2 y'(0)
            [1, -c / ch, sh / ch, -s / ch],  # y''(L) = 0
            [(E3 * sh + M * w2 * ch) / ch, (E3 * s + M * w2 * c) / ch,  # EI y''' = -M w^2 y
             (E3 * ch + M * w2 * sh) / ch, (-E3 * c + M * w2 * s) / ch]])
        return np.linalg.det(A) / E3**2

    xs = np.linspace(0.05, (n + 1) * np.pi, 8000)
    v = [det(x) for x in xs]
    r = [brentq(det, xs[i], xs[i + 1], xtol=1e-14) for i in range(xs.size - 1)
         if v[i] * v[i + 1] < 0][:n]
    return np.array(r) ** 2 / L**2 * np.sqrt(EI / rhoA)


@pytest.mark.parametrize("beam_mass", [0.005, 0.0075, 0.01])
@pytest.mark.parametrize("tip_mass", [0.005, 0.03, 0.09])
def test_hub_locked_frequencies_are_the_roots_of_the_frequency_equation(beam_mass, tip_mass):
    pl = PlantParams(beam_mass=beam_mass, tip_mass=tip_mass, modes=3)
    rhoA = beam_mass / pl.length
    x = spec_roots(tip_mass / beam_mass, 3)
    expected = x**2 / pl.length**2 * math.sqrt(pl.flexural_rigidity / rhoA)
    got = clamped_frequencies(pl)  # from the quadrature of the stiffness and mass integrals
    np.testing.assert_allclose(got, expected, rtol=5e-3)
    np.testing.assert_allclose(got, expected, rtol=1e-9)  # in fact to rounding
    # the shapes are orthogonal: the assembled mass matrix's mode block is diagonal
    b = modal_beam(pl)
    assert b.modal_mass == pytest.approx(beam_mass + tip_mass)


def test_more_modes_converge_to_the_continuum_with_the_hub_free():
    # a light hub, so the hub-free and clamped frequencies differ and truncation shows
    kw = {"beam_mass": 0.0095, "motor_inertia": 1e-7}
    exact = exact_free(PlantParams(modes=4, **kw), 4)
    errs = []
    for n in range(1, 5):
        f = free_frequencies(PlantParams(modes=n, **kw))
        assert np.all(f >= exact[:n] * (1 - 1e-12))  # Rayleigh-Ritz: from above
        errs.append(f[0] / exact[0] - 1)
    assert errs[0] > 5e-3  # one mode is visibly off ...
    assert all(e1 < e0 for e0, e1 in itertools.pairwise(errs))  # ... and it converges
    np.testing.assert_allclose(free_frequencies(PlantParams(modes=4, **kw))[:3], exact[:3],
                               rtol=1e-4)
    # the real hub (J n^2 = 0.17 kg m^2) is nearly a clamp for the rod
    pl = PlantParams(modes=4, beam_mass=0.0095)
    np.testing.assert_allclose(free_frequencies(pl), exact_free(pl, 4), rtol=1e-6)


def test_massless_beam_frequencies_are_the_papers():
    pl = PlantParams()
    assert clamped_frequencies(pl) == pytest.approx([pl.omega0], rel=1e-14)
    Jh = pl.motor_inertia * pl.gear_ratio**2
    assert free_frequencies(pl) == pytest.approx(
        [pl.omega0 * math.sqrt(1 + pl.tip_mass * pl.length**2 / Jh)], rel=1e-12)


def test_root_moment_balances_the_modal_inertia():
    # EI phi_i''(0) = omega_i^2 h_i for an exact eigenfunction (moment balance of the mode)
    b = modal_beam(PlantParams(beam_mass=0.0095, modes=4))
    np.testing.assert_allclose(b.flexural_rigidity * b.phi2_root, b.omega**2 * b.coupling,
                               rtol=1e-9)


def _run_one(sc: Scenario, MP: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, mv = pack(sc)
    _, dist = pack_plant(sc)
    out = np.empty((K.N_SIGNALS, sc.n_samples))
    met = np.empty(K.N_RESULTS)
    F = np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX))
    K.run_one(P, mv, np.empty(0), np.zeros(K.N_TOKEN, dtype=np.int64), out, met, F, MP, dist,
              np.empty((0, 0)))
    return out, met


def test_massless_one_mode_default_is_bit_for_bit_the_one_mode_kernel():
    for sc in (Scenario(), Scenario.from_dict({"plant": {"beam_mass": 0, "modes": 1,
                                                         "damping_ratio": 0},
                                               "disturbances": []})):
        r = simulate(sc)
        assert pack_plant(sc)[0].size == 0  # the one-mode path runs
        out, _ = _run_one(sc, np.empty(0))
        assert np.array_equal(r.signals, out, equal_nan=True)  # omega0_hat: NaN (not adaptive)
        assert r.plant_state is None


@pytest.mark.parametrize("friction", [0.0, 0.02])
def test_the_modal_kernel_with_the_massless_beam_reproduces_the_one_mode_kernel(friction):
    sc = Scenario().replace(**{"plant.coulomb_friction": friction,
                               "sensors.encoder_resolution": 0.0})
    a = simulate(sc)
    MP = modal_plant(sc.plant, sc.sample_time).flat  # the massless beam as a one-mode modal plant
    out, _ = _run_one(sc, MP)
    np.testing.assert_allclose(out, a.signals, rtol=0, atol=1e-9)
    assert np.sum(np.diff(out[K.S_THETA_M]) == 0.0) > (50 if friction else -1)


def test_a_nearly_massless_beam_approaches_the_papers_model():
    sc = Scenario().ideal()
    a = simulate(sc)
    b = simulate(sc.replace(**{"plant.beam_mass": 1e-6}))
    # the beam's inertia is ~1e-4 of the tip's: the run moves by about that share
    assert np.max(np.abs(b.theta_t - a.theta_t)) < 1e-4 * np.max(np.abs(a.theta_t))
    assert np.max(np.abs(b.theta_t - a.theta_t)) > 0


@pytest.mark.parametrize("modes,beam_mass,tip_mass", [(3, 0.0095, 0.03), (4, 0.004, 0.01)])
def test_stick_slip_of_the_modal_plant_matches_a_fine_integrator(modes, beam_mass, tip_mass):
    t = np.arange(301) * 0.002
    u = 0.3 * np.sin(2 * np.pi * 2.3 * t) + 0.08 * np.sign(np.sin(2 * np.pi * 7.1 * t))
    pl = PlantParams(coulomb_friction=0.03, beam_mass=beam_mass, modes=modes, tip_mass=tip_mass,
                     damping_ratio=0.01)
    r = simulate_open_loop(u, pl)
    ref = integrate_modal(pl, u, 0.002)
    scale = np.max(np.abs(ref), axis=0) + 1e-300
    # (the 4th mode rings at 2e-8 m: the reference's atol of 1e-15 sets that column's floor)
    assert np.max(np.abs(ref - r.plant_state.T) / scale) < 1e-7
    assert np.sum(np.diff(r.theta_m) == 0.0) > 10  # it did stick


def test_energy_is_conserved_without_damping_friction_or_control():
    pl = PlantParams(beam_mass=0.0095, modes=3, coulomb_friction=0.0, viscous_friction=0.0)
    n = 5001
    u = np.where(np.arange(n) * 0.002 < 0.05, 2.0, 0.0)  # a pulse, then the arm rings 10 s
    r = simulate_open_loop(u, pl)
    b = modal_beam(pl)
    Mm, Kk = b.mass_matrix(), b.stiffness_matrix()
    nq = Mm.shape[0]
    X = r.plant_state
    z, zd = X[:nq], X[nq:]
    E = 0.5 * np.einsum("in,ij,jn->n", zd, Mm, zd) + 0.5 * np.einsum("in,ij,jn->n", z, Kk, z)
    after = E[30:]
    assert np.max(np.abs(after - after[0])) / after[0] < 1e-6
    assert np.max(np.abs(X[2:nq, 30:])) > 1e-7  # the higher modes do ring
    # and the angular momentum about the hub axis is conserved too
    H = Mm[0] @ zd
    assert np.max(np.abs(H[30:] - H[30])) < 1e-9 * np.max(np.abs(H))


def test_the_loop_matrix_of_the_modal_plant_matches_python_control():
    sc = Scenario().ideal().replace(**ROD)
    pl, Ts = sc.plant, sc.sample_time
    mp = modal_plant(pl, Ts)
    kn = pl.motor_constant * pl.gear_ratio
    nx = mp.A.shape[0]
    P = control.c2d(control.ss(mp.A, mp.Bc[:, :1] * kn, np.vstack([np.eye(nx)[0], mp.ygam]),
                               np.zeros((2, 1))), Ts, "zoh")
    P = control.ss(P.A, P.B, P.C, P.D, Ts, inputs=["u"], outputs=["thm", "gam"])
    d = design_gpi(pl, sc.controller, Ts)
    est = control.ss([], [], [], [[1, -1, 1 / pl.stiffness]], dt=Ts, inputs=["r", "thm", "gam"],
                     outputs=["e_o"])
    Co = control.ss(d.outer_d, inputs=["e_o"], outputs=["thmr"])
    ei = control.summing_junction(inputs=["thmr", "-thm"], output="e_i", dt=Ts)
    Ci = control.ss(d.inner_d, inputs=["e_i"], outputs=["uc"])
    comp = control.ss([], [], [], [[1, 1 / kn]], dt=Ts, inputs=["uc", "gam"], outputs=["u"])
    cl = control.interconnect([P, est, Co, ei, Ci, comp], inplist=["r"], outlist=["e_o"])
    srad = float(np.max(np.abs(cl.poles())))
    r = simulate(sc)
    assert r.metrics["spectral_radius"] == pytest.approx(srad, rel=1e-9)
    # spillover: the root-moment tip estimate reads mode 2 with the opposite sign, and the
    # paper's a = 12 passes it (outer gain 3 a^2 / w0^2 - 1 = 1.04 at high frequency)
    assert not r.metrics["stable"] and srad > 1.1
    # a = 8 ~ w0 / sqrt(3) rolls the outer loop off: the same rod is stable
    assert simulate(sc.replace(**{"controller.outer_pole": 8.0})).metrics["stable"]


def test_modal_coordinates_give_the_tip_angle():
    sc = Scenario().ideal().replace(**ROD, **{"controller.outer_pole": 8.0})
    r = simulate(sc)
    b = modal_beam(sc.plant)
    w_tip = b.phi_tip @ r.modal  # w(L, t) from the modal coordinates
    np.testing.assert_allclose(r.theta_m + w_tip / sc.plant.length, r.theta_t, atol=1e-14)
    # the paper's beam: its one coordinate is the tip deflection
    r0 = simulate(Scenario())
    np.testing.assert_allclose(r0.modal[0], 0.5 * (r0.theta_t - r0.theta_m))


@pytest.mark.parametrize("field,value", [
    ("plant.modes", 5), ("plant.modes", 0), ("plant.modes", 1.5), ("plant.modes", "3"),
    ("plant.beam_mass", -0.001), ("plant.beam_mass", float("nan")), ("plant.beam_mass", 1e3),
    ("plant.damping_ratio", -0.01), ("plant.damping_ratio", 0.9), ("plant.damping_ratio", None),
])
def test_bad_beam_fields_name_the_field(field, value):
    sec, name = field.split(".")
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({sec: {name: value}})
    assert e.value.field == field


def test_higher_modes_need_a_beam_with_mass():
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"plant": {"modes": 2}})
    assert e.value.field == "plant.modes"
    with pytest.raises(ScenarioError) as e:
        Scenario().replace(**{"plant.modes": 3})
    assert e.value.field == "plant.modes"
    assert Scenario().replace(**ROD).plant.modes == 3


def test_the_periodogram_experiment_shows_every_mode():
    # Fig. 4(b) with the undamped rod: the hub sticks after the pulse and each clamped mode
    # rings in the gauge torque; the periodogram's peaks sit on the clamped frequencies
    pl = PlantParams(beam_mass=0.0095, modes=3)
    peaks = free_oscillation_peaks(pl)
    np.testing.assert_allclose(peaks, clamped_frequencies(pl), rtol=1e-3)
    # the paper's model has one
    p0 = free_oscillation_peaks(PlantParams())
    assert p0 == pytest.approx([PlantParams().omega0], rel=1e-3)
    # a little damping and mode 3 (tau = 1 / (zeta w_3) = 0.13 s) is gone in the leakage of
    # mode 1: the periodogram of the real rig "clearly shows one mode", the second faintly
    pd = free_oscillation_peaks(PlantParams(beam_mass=0.0095, modes=3, damping_ratio=0.01))
    np.testing.assert_allclose(pd, clamped_frequencies(pl)[:2], rtol=1e-3)


def test_plant_frequencies_payload_and_the_modal_margins():
    pl = PlantParams(beam_mass=0.0095, modes=3)
    f = plant_frequencies(pl)
    assert f["clamped_frequencies"] == pytest.approx(list(clamped_frequencies(pl)))
    assert len(f["free_frequencies"]) == 3
    assert all(fr >= cl for fr, cl in zip(f["free_frequencies"], f["clamped_frequencies"],
                                          strict=True))
    # the actuator loop through the modal plant: its closed loop is the simulator's
    sc = Scenario().replace(**ROD, **{"controller.outer_pole": 8.0})
    H = actuator_loop(sc)
    assert np.max(np.abs(H.closed_loop_poles())) == pytest.approx(
        simulate(sc).metrics["spectral_radius"], rel=1e-9)
    # and with the massless beam the state-space H equals the block formula of the one-mode
    # loop (both delays)
    w = np.logspace(-1, 3, 40)
    for delay in (0, 1):
        s0 = Scenario().replace(**{"controller.computation_delay": delay})
        np.testing.assert_allclose(modal_actuator_loop(s0).response(w),
                                   actuator_loop(s0).response(w), rtol=1e-9)
    m = actuator_margins(sc, H)
    assert m.stable and m.phase_margin_deg < 30  # the second mode's crossover: little margin


def test_the_modal_beam_shape_bends_to_the_tip_angle():
    sc = Scenario().ideal().replace(**ROD, **{"controller.outer_pole": 8.0})
    r = simulate(sc)
    k = int(np.argmax(np.abs(r.theta_m - r.theta_t)))
    pts = modal_beam_shape(sc.plant, r.theta_m[k], r.modal[:, k], 64)
    assert math.atan2(pts[-1, 1], pts[-1, 0]) == pytest.approx(r.theta_t[k], abs=1e-4)
    assert pts[0] == pytest.approx([0.0, 0.0])
    # the paper's beam: the cubic of SPEC 6
    pl = PlantParams()
    np.testing.assert_allclose(modal_beam_shape(pl, 0.3, [0.5 * (0.25 - 0.3)]),
                               beam_shape(0.3, 0.25, 0.5), atol=1e-15)
