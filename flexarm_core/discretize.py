"""Closed-form discretisations of the two GPI controllers, equal to python-control's ``c2d``.

``control.c2d`` on a transfer function goes through ``scipy.signal.cont2discrete``: tf2ss, then
the method on the state space, then ss2tf. The methods:

- ``tustin``, ``euler``, ``backward_diff``: the generalised bilinear transform with alpha = 1/2,
  0 and 1, i.e. the substitution s = (z - 1) / (Ts (alpha z + 1 - alpha));
- ``zoh``: exact sampling behind a zero-order hold, Ad = e^(A Ts), Bd = int_0^Ts e^(A s) ds B;
- ``foh``: the triangle hold (scipy's block exponential), Bd = M12 - M13 + Ad M13,
  Dd = D + C M13 with M12 = Ts sum (A Ts)^k B / (k+1)!, M13 = Ts sum (A Ts)^k B / (k+2)!.

Both controllers have a pole structure known in closed form (outer: -gamma_2; inner: 0 and
-alpha_3), so every matrix function above reduces to the scalar functions phi_k(x) =
sum_j (-x)^j / (j + k)!, evaluated here without cancellation for every x (also x <= 0: a
negative alpha_3 is a legal, unstable controller pole). Everything is numba-compiled so that
the simulation loop can redesign its controller itself; `discretize_outer` / `discretize_inner`
are the Python entry points.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .params import DISCRETIZATIONS

__all__ = [
    "METHOD_CODES",
    "discretize_inner",
    "discretize_outer",
    "inner_discrete",
    "method_code",
    "outer_discrete",
]

#: integer code of each method inside the compiled loop (the index in DISCRETIZATIONS)
METHOD_CODES = {name: i for i, name in enumerate(DISCRETIZATIONS)}
TUSTIN, ZOH, FOH, BACKWARD_DIFF, EULER = (METHOD_CODES[m] for m in
                                          ("tustin", "zoh", "foh", "backward_diff", "euler"))


def method_code(method: str) -> int:
    """The compiled loop's code of a discretisation method name (ValueError if unknown)."""
    try:
        return METHOD_CODES[method]
    except KeyError:
        raise ValueError(f"unknown discretization {method!r} (known: {', '.join(DISCRETIZATIONS)})") \
            from None


@njit(cache=True, nogil=True, error_model="numpy")
def _phi(k, x):
    """phi_k(x) = sum_j (-x)^j / (j + k)!: phi_0 = e^-x, phi_1 = (1 - e^-x)/x,
    phi_2 = (x - 1 + e^-x)/x^2, phi_3 = (x^2/2 - x + 1 - e^-x)/x^3."""
    if abs(x) < 1.0:
        # series: the closed forms cancel catastrophically near 0
        term = 1.0
        for j in range(1, k + 1):
            term /= j
        acc = term
        for j in range(1, 40):
            term *= -x / (j + k)
            acc += term
            if abs(term) < 1e-17 * abs(acc):
                break
        return acc
    em1 = math.expm1(-x)  # e^-x - 1
    if k == 0:
        return em1 + 1.0
    if k == 1:
        return -em1 / x
    if k == 2:
        return (x + em1) / (x * x)
    return (0.5 * x * x - x - em1) / (x * x * x)


@njit(cache=True, nogil=True, error_model="numpy")
def _alpha_of(code):
    if code == TUSTIN:
        return 0.5
    if code == BACKWARD_DIFF:
        return 1.0
    return 0.0  # euler (forward difference)


@njit(cache=True, nogil=True, error_model="numpy")
def outer_discrete(g1, g0, g2, Ts, code):
    """Discretise (g1 s + g0) / (s + g2): returns (b0, b1, a1) of
    (b0 z + b1) / (z + a1). NaN coefficients when the method is singular for these values."""
    if code in (ZOH, FOH):
        x = g2 * Ts
        E = _phi(0, x)
        K = g0 - g1 * g2  # (g1 s + g0)/(s + g2) = g1 + K / (s + g2)
        p1 = _phi(1, x)
        if code == ZOH:
            return g1, K * Ts * p1 - g1 * E, -E
        p2 = _phi(2, x)
        dd = g1 + K * Ts * p2
        return dd, K * Ts * (p1 - p2) - g1 * E, -E
    al = _alpha_of(code)
    # s = (z - 1) / (Ts (al z + 1 - al)); multiply through by Ts (al z + 1 - al)
    n1 = g1 + g0 * Ts * al
    n0 = -g1 + g0 * Ts * (1.0 - al)
    d1 = 1.0 + g2 * Ts * al
    d0 = -1.0 + g2 * Ts * (1.0 - al)
    if d1 == 0.0:
        return math.nan, math.nan, math.nan
    return n1 / d1, n0 / d1, d0 / d1


@njit(cache=True, nogil=True, error_model="numpy")
def inner_discrete(a2, a1, a0, a3, Ts, code):
    """Discretise (a2 s^2 + a1 s + a0) / (s (s + a3)): returns (b0, b1, b2, a1, a2) of
    (b0 z^2 + b1 z + b2) / (z^2 + a1 z + a2). NaN when the method is singular here."""
    if code in (ZOH, FOH):
        # a2 + (be1 s + be0) / (s (s + a3)); state space x1' = x2, x2' = -a3 x2 + u,
        # y = be0 x1 + be1 x2 (what scipy's tf2ss realises, states swapped)
        be1 = a1 - a2 * a3
        be0 = a0
        x = a3 * Ts
        E = _phi(0, x)
        p1 = _phi(1, x)
        p2 = _phi(2, x)
        ad12 = Ts * p1  # Ad = [[1, Ts phi1], [0, E]]
        # M12 = Ts [Ts phi2, phi1], M13 = Ts [Ts phi3, phi2]
        m12a, m12b = Ts * Ts * p2, Ts * p1
        if code == ZOH:
            bd1, bd2, dd = m12a, m12b, a2
        else:
            p3 = _phi(3, x)
            m13a, m13b = Ts * Ts * p3, Ts * p2
            bd1 = m12a - m13a + (m13a + ad12 * m13b)
            bd2 = m12b - m13b + E * m13b
            dd = a2 + be0 * m13a + be1 * m13b
        # C (zI - Ad)^-1 Bd + Dd over (z - 1)(z - E)
        n0 = dd
        n1 = -dd * (1.0 + E) + be0 * bd1 + be1 * bd2
        n2 = dd * E - be0 * E * bd1 + be0 * ad12 * bd2 - be1 * bd2
        return n0, n1, n2, -(1.0 + E), E
    al = _alpha_of(code)
    # multiply through by (Ts (al z + 1 - al))^2; q(z) = Ts (al z + (1 - al))
    q1 = Ts * al
    q0 = Ts * (1.0 - al)
    # (z - 1)^2 = z^2 - 2 z + 1; (z - 1) q = q1 z^2 + (q0 - q1) z - q0; q^2
    n0 = a2 + a1 * q1 + a0 * q1 * q1
    n1 = -2.0 * a2 + a1 * (q0 - q1) + a0 * 2.0 * q1 * q0
    n2 = a2 - a1 * q0 + a0 * q0 * q0
    d0 = 1.0 + a3 * q1
    d1 = -2.0 + a3 * (q0 - q1)
    d2 = 1.0 - a3 * q0
    if d0 == 0.0:
        return math.nan, math.nan, math.nan, math.nan, math.nan
    return n0 / d0, n1 / d0, n2 / d0, d1 / d0, d2 / d0


def discretize_outer(gamma: tuple[float, float, float], sample_time: float,
                     method: str) -> tuple[np.ndarray, np.ndarray]:
    """The outer controller (gamma_1 s + gamma_0) / (s + gamma_2) in discrete time.

    Parameters
    ----------
    gamma : tuple of float
        (gamma_2 [1/s], gamma_1 [-], gamma_0 [1/s]).
    sample_time : float
        Ts [s].
    method : str
        One of DISCRETIZATIONS, with ``control.c2d``'s meaning.

    Returns
    -------
    b, a : ndarray
        Numerator (2) and denominator (2, a[0] = 1), highest power of z first.
    """
    g2, g1, g0 = gamma
    b0, b1, a1 = outer_discrete(g1, g0, g2, sample_time, method_code(method))
    return np.array([b0, b1]), np.array([1.0, a1])


def discretize_inner(alpha: tuple[float, float, float, float], sample_time: float,
                     method: str) -> tuple[np.ndarray, np.ndarray]:
    """The inner controller (alpha_2 s^2 + alpha_1 s + alpha_0) / (s (s + alpha_3)) in discrete
    time; `alpha` = (alpha_3, alpha_2, alpha_1, alpha_0). Returns numerator (3) and denominator
    (3, a[0] = 1), highest power of z first (see `discretize_outer`)."""
    a3, a2, a1, a0 = alpha
    c = inner_discrete(a2, a1, a0, a3, sample_time, method_code(method))
    return np.array(c[:3]), np.array([1.0, c[3], c[4]])
