"""Closed-form discretisations equal python-control's c2d, and exact arithmetic where c2d's own
rounding (tf2ss / ss2tf) is the larger error."""

import itertools
from decimal import Decimal, localcontext
from fractions import Fraction

import control
import numpy as np
import pytest

from flexarm_core import DISCRETIZATIONS, ControllerParams, PlantParams, design_gpi
from flexarm_core.design import inner_gains, outer_gains
from flexarm_core.discretize import discretize_inner, discretize_outer

PLANT = PlantParams()
# (a, p, design tip mass, Ts) with p Ts <= 0.6: there c2d's own rounding stays below 1e-13
GRID = list(itertools.product([0.5, 12.0, 40.0, 200.0], [5.0, 110.0, 300.0], [0.005, 0.03, 0.3],
                              [1e-4, 5e-4, 2e-3]))


def _c2d(tf, Ts, method, n):
    d = control.c2d(tf, Ts, method=method)
    num = np.atleast_1d(np.squeeze(d.num[0][0]))
    den = np.atleast_1d(np.squeeze(d.den[0][0]))
    b = np.zeros(n)
    b[n - num.size:] = num
    return b / den[0], den / den[0]


@pytest.mark.parametrize("method", DISCRETIZATIONS)
def test_closed_form_equals_c2d_over_a_grid(method):
    for a, p, m, Ts in GRID:
        w2 = PLANT.stiffness / (m * PLANT.length**2)
        g = outer_gains(a, w2)
        al = inner_gains(p, PLANT.A, PLANT.B)
        bo, ao = discretize_outer(g, Ts, method)
        bi, ai = discretize_inner(al, Ts, method)
        rbo, rao = _c2d(control.tf([g[1], g[2]], [1.0, g[0]]), Ts, method, 2)
        rbi, rai = _c2d(control.tf([al[1], al[2], al[3]], [1.0, al[0], 0.0]), Ts, method, 3)
        for mine, ref in ((bo, rbo), (ao, rao), (bi, rbi), (ai, rai)):
            np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=0,
                                       err_msg=f"{method} a={a} p={p} m={m} Ts={Ts}")


def _gbt_exact(num, den, Ts, alpha):
    """s = (z - 1) / (Ts (alpha z + 1 - alpha)) in exact rational arithmetic."""
    n = len(den) - 1
    T, al = Fraction(Ts), Fraction(alpha)

    def poly(coefs):
        out = [Fraction(0)] * (n + 1)
        for k, c in enumerate(reversed(coefs)):  # c multiplies s^k
            # (z - 1)^k (T (al z + 1 - al))^(n - k), coefficients highest power first
            p = [Fraction(1)]
            for _ in range(k):
                p = np.convolve(p, [Fraction(1), Fraction(-1)]).tolist()
            for _ in range(n - k):
                p = np.convolve(p, [T * al, T * (1 - al)]).tolist()
            p = [Fraction(0)] * (n + 1 - len(p)) + p
            out = [o + Fraction(c) * q for o, q in zip(out, p, strict=True)]
        return out

    nz, dz = poly([0.0] * (len(den) - len(num)) + list(num)), poly(list(den))
    return (np.array([float(v / dz[0]) for v in nz]), np.array([float(v / dz[0]) for v in dz]))


@pytest.mark.parametrize("method,alpha", [("tustin", 0.5), ("euler", 0.0), ("backward_diff", 1.0)])
@pytest.mark.parametrize("p,Ts", [(110.0, 0.002), (700.0, 0.002), (4000.0, 0.05), (5000.0, 1e-5),
                                  (0.01, 0.1)])
def test_bilinear_family_is_exact_where_c2d_rounds(method, alpha, p, Ts):
    # at p = 700, Ts = 2 ms c2d is off by 1.5e-12 (its ss2tf); the closed form is exact to ulps
    al = inner_gains(p, PLANT.A, PLANT.B)
    bi, ai = discretize_inner(al, Ts, method)
    eb, ea = _gbt_exact([al[1], al[2], al[3]], [1.0, al[0], 0.0], Ts, alpha)
    np.testing.assert_allclose(bi, eb, rtol=4e-16 * 8)
    np.testing.assert_allclose(ai, ea, rtol=4e-16 * 8)


def _expm_decimal(M):
    """exp(M) for a small Decimal matrix: scaling and squaring of a 80-digit Taylor series."""
    n = len(M)
    norm = max(sum(abs(v) for v in row) for row in M)
    s = 0
    while norm > Decimal("0.5"):
        norm /= 2
        s += 1
    A = [[v / (2**s) for v in row] for row in M]
    E = [[Decimal(int(i == j)) for j in range(n)] for i in range(n)]
    term = [row[:] for row in E]
    for k in range(1, 80):
        term = [[sum(term[i][m] * A[m][j] for m in range(n)) / k for j in range(n)] for i in range(n)]
        E = [[E[i][j] + term[i][j] for j in range(n)] for i in range(n)]
    for _ in range(s):
        E = [[sum(E[i][m] * E[m][j] for m in range(n)) for j in range(n)] for i in range(n)]
    return E


def _hold_decimal(alpha, Ts, method):
    """scipy's zoh / foh formulas on the inner controller's tf2ss realisation, in 80 digits,
    and ss2tf for the 2x2 case by hand."""
    a3, a2, a1, a0 = (Decimal(v) for v in alpha)
    T = Decimal(Ts)
    A = [[-a3, Decimal(0)], [Decimal(1), Decimal(0)]]  # scipy's controllable canonical form
    C = [a1 - a2 * a3, a0]
    D = a2
    Z = Decimal(0)
    if method == "zoh":
        M = [[A[0][0] * T, A[0][1] * T, T], [A[1][0] * T, A[1][1] * T, Z], [Z, Z, Z]]
        E = _expm_decimal(M)
        Ad = [E[0][:2], E[1][:2]]
        Bd = [E[0][2], E[1][2]]
        Dd = D
    else:
        M = [[A[0][0] * T, A[0][1] * T, T, Z], [A[1][0] * T, A[1][1] * T, Z, Z],
             [Z, Z, Z, Decimal(1)], [Z, Z, Z, Z]]
        E = _expm_decimal(M)
        Ad = [E[0][:2], E[1][:2]]
        m12 = [E[0][2], E[1][2]]
        m13 = [E[0][3], E[1][3]]
        Bd = [m12[i] - m13[i] + Ad[i][0] * m13[0] + Ad[i][1] * m13[1] for i in range(2)]
        Dd = D + C[0] * m13[0] + C[1] * m13[1]
    tr = Ad[0][0] + Ad[1][1]
    det = Ad[0][0] * Ad[1][1] - Ad[0][1] * Ad[1][0]
    # C adj(zI - Ad) Bd: adj = [[z - d, b], [c, z - a]]
    cb = C[0] * Bd[0] + C[1] * Bd[1]
    c0 = (C[0] * (-Ad[1][1] * Bd[0] + Ad[0][1] * Bd[1])
          + C[1] * (Ad[1][0] * Bd[0] - Ad[0][0] * Bd[1]))
    num = [Dd, -Dd * tr + cb, Dd * det + c0]
    return np.array([float(v) for v in num]), np.array([1.0, float(-tr), float(det)])


@pytest.mark.parametrize("method", ["zoh", "foh"])
@pytest.mark.parametrize("p,Ts", [(110.0, 0.002), (700.0, 0.002), (3000.0, 0.01), (5000.0, 1e-5),
                                  (3.7875, 0.002), (0.01, 0.1)])
def test_holds_equal_an_80_digit_evaluation_of_scipys_formulas(method, p, Ts):
    # p = 3.7875 puts alpha_3 = 4p - B at ~0 (a double integrator): no partial fractions blow up
    al = inner_gains(p, PLANT.A, PLANT.B)
    with localcontext() as ctx:
        ctx.prec = 80
        eb, ea = _hold_decimal(al, Ts, method)
    bi, ai = discretize_inner(al, Ts, method)
    scale_b, scale_a = np.max(np.abs(eb)), np.max(np.abs(ea))
    # relative to each polynomial's largest coefficient: a near-cancelled one has no digits
    np.testing.assert_allclose(bi, eb, rtol=0, atol=1e-14 * scale_b)
    np.testing.assert_allclose(ai, ea, rtol=0, atol=1e-14 * scale_a)


def test_design_keeps_c2d_objects_for_analysis_and_builds_them_lazily():
    d = design_gpi(PLANT, ControllerParams(outer_pole=13.5, inner_pole=97.0), 0.002)
    assert "outer_d" not in d.__dict__ and "inner" not in d.__dict__
    ref = control.c2d(d.inner, 0.002, method="tustin")
    np.testing.assert_allclose(np.squeeze(d.inner_d.num[0][0]),
                               np.squeeze(ref.num[0][0]) / ref.den[0][0][0], rtol=1e-12)
    assert d.inner_d.dt == 0.002


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="unknown discretization"):
        discretize_outer((36.0, 1.0, -27.8), 0.002, "matched")
