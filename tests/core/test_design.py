"""The GPI design reproduces the paper's equations (29)-(32) and places the poles."""

import control
import numpy as np
import pytest

from flexarm_core import (
    DISCRETIZATIONS,
    ControllerParams,
    PlantParams,
    design_gpi,
    ideal_closed_loops,
    ideal_poles,
)


@pytest.fixture(scope="module")
def paper():
    return design_gpi()


def test_platform_constants_match_section_4_1():
    pl = PlantParams()
    assert pytest.approx(61.14, abs=0.005) == pl.A
    assert pytest.approx(15.15, abs=0.005) == pl.B
    assert pl.omega0 == pytest.approx(14.54, abs=0.005)
    # the paper's inconsistency: EI = c L / 3 from c = 1.585 is 0.264, not the printed 0.260
    assert pl.flexural_rigidity == pytest.approx(0.26417, abs=1e-5)


def test_outer_controller_is_equation_29(paper):
    g2, g1, g0 = paper.gamma
    num = paper.outer.num[0][0]
    den = paper.outer.den[0][0]
    assert round(num[0], 3) == 1.044 and round(num[1], 2) == -27.82
    assert list(den) == [1.0, 36.0] and g2 == 36.0
    assert (g1, g0) == (num[0], num[1])


def test_theta_m_feedforward_is_equation_30(paper):
    assert round(1 / paper.w2, 4) == 0.0047
    assert list(paper.theta_m_ff.num[0][0]) == pytest.approx([1 / paper.w2, 0.0, 1.0])


def test_inner_controller_is_equation_31(paper):
    num = paper.inner.num[0][0]
    den = paper.inner.den[0][0]
    assert f"{num[0]:.2e}" == "1.08e+03"
    assert f"{num[1]:.2e}" == "8.71e+04"
    # alpha_0 = p^4 / A = 2.3948e6: the paper prints 2.40e6, a rounding 0.2 % off (it rounds
    # to 2.4e6 at the two digits that rounding supports); we follow the formula
    assert round(num[2] / 1e6, 1) == 2.4
    assert num[2] == pytest.approx(110.0**4 / PlantParams().A, rel=1e-12)
    assert round(den[1], 2) == 424.85 and den[2] == 0.0


def test_uc_feedforward_is_equation_32(paper):
    acc, vel, _ = paper.uc_ff.num[0][0]
    assert round(acc * 1e3, 1) == 16.4
    assert round(vel, 2) == 0.25


def test_ideal_loops_have_poles_where_placed(paper):
    poles = ideal_poles(paper)
    # repeated roots are ill-conditioned: check the characteristic polynomials exactly and the
    # roots to the accuracy a triple / quadruple root allows
    outer, inner = ideal_closed_loops(paper)
    np.testing.assert_allclose(outer.den[0][0], np.poly([-12.0] * 3), rtol=1e-12)
    np.testing.assert_allclose(inner.den[0][0], np.poly([-110.0] * 4), rtol=1e-12)
    np.testing.assert_allclose(poles["outer"], -12.0, atol=1e-2)
    np.testing.assert_allclose(poles["inner"], -110.0, atol=1e-1)


@pytest.mark.parametrize("a,p,m", [(5.0, 60.0, 0.05), (20.0, 200.0, 0.01), (12.0, 110.0, 0.12)])
def test_poles_placed_for_other_designs(a, p, m):
    d = design_gpi(PlantParams(), ControllerParams(outer_pole=a, inner_pole=p, design_tip_mass=m))
    outer, inner = ideal_closed_loops(d)
    np.testing.assert_allclose(outer.den[0][0], np.poly([-a] * 3), rtol=1e-10)
    np.testing.assert_allclose(inner.den[0][0], np.poly([-p] * 4), rtol=1e-10)


@pytest.mark.parametrize("method", DISCRETIZATIONS)
def test_discrete_controllers_come_from_c2d(method):
    d = design_gpi(controller=ControllerParams(discretization=method))
    ref = control.c2d(d.inner, 0.002, method=method)
    _, ao, bi, ai = d.discrete_coefficients()
    np.testing.assert_allclose(bi * ref.den[0][0][0], np.atleast_1d(ref.num[0][0])[-3:], rtol=1e-12)
    assert ao[0] == ai[0] == 1.0
    # the inner controller keeps its integrator: a pole at z = 1
    assert np.min(np.abs(np.roots(ai) - 1.0)) < 1e-9


def test_tustin_is_the_bilinear_map(paper):
    # H(z) = C((2/Ts)(z-1)/(z+1)); check one frequency point against the continuous TF
    Ts = 0.002
    z = np.exp(1j * 30.0 * Ts)
    s = 2 / Ts * (z - 1) / (z + 1)
    np.testing.assert_allclose(paper.inner_d(z), paper.inner(s), rtol=1e-10)
    np.testing.assert_allclose(paper.outer_d(z), paper.outer(s), rtol=1e-10)


@pytest.mark.parametrize("a,p,m", [(12, 110, 0.03), (7.5, 95.25, 0.061), (20, 300, 0.12)])
def test_design_reads_the_plant_as_its_properties_do(a, p, m):
    # design_gpi writes design_w2 / A / B out for speed: the very same numbers, ints or floats
    pl = PlantParams()
    co = ControllerParams(outer_pole=a, inner_pole=p, design_tip_mass=m)
    d = design_gpi(pl, co, 0.002)
    assert (d.w2, d.A, d.B) == (co.design_w2(pl), pl.A, pl.B)
    again = design_gpi(pl, ControllerParams(outer_pole=float(a), inner_pole=float(p),
                                            design_tip_mass=m), 0.002)
    assert np.array_equal(d.vector, again.vector) and d.gamma == again.gamma
