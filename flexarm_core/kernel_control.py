"""The two-stage GPI controller inside the compiled loop: closed-form design and one step.

`design_into` fills a design vector (slots ``D_*``) from the poles, the assumed omega_0^2, the
motor constants, Ts and the discretisation code; it costs well under a microsecond, so a loop
may call it again mid-run (an adaptive controller redesigning for a new omega_0 estimate) and
keep the controller memory ``X_*`` (the filter states) across the change.
"""

from __future__ import annotations

from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .discretize import inner_discrete, outer_discrete
from .kernel_slots import (
    D_A,
    D_AI1,
    D_AI2,
    D_ALPHA0,
    D_ALPHA1,
    D_ALPHA2,
    D_ALPHA3,
    D_AO1,
    D_B,
    D_BI0,
    D_BI1,
    D_BI2,
    D_BO0,
    D_BO1,
    D_GAMMA0,
    D_GAMMA1,
    D_GAMMA2,
    D_W2,
    P_ANTI_WINDUP,
    P_C,
    P_DESIGN_M,
    P_INNER_POLE,
    P_J,
    P_KMOT,
    P_L,
    P_METHOD,
    P_N,
    P_NU,
    P_OUTER_POLE,
    P_TS,
    P_UMAX,
    X_Z1,
    X_Z2,
    X_ZO,
)


@njit(cache=True, nogil=True, error_model="numpy")
def design_into(a, p, w2, A, B, Ts, method, d):
    """GPI gains (paper 22, 28) and both discrete controllers into the design vector d.

    a, p: outer / inner poles [rad/s]; w2: assumed omega_0^2 [rad^2/s^2]; A = k/(nJ),
    B = nu/J; Ts [s]; method: a `discretize.METHOD_CODES` code.
    """
    g2 = 3.0 * a
    g1 = 3.0 * a * a / w2 - 1.0
    g0 = a * a * a / w2 - 3.0 * a
    a3 = 4.0 * p - B
    a2 = (6.0 * p * p - a3 * B) / A
    a1 = 4.0 * p * p * p / A
    a0 = p * p * p * p / A
    d[D_W2] = w2
    d[D_A] = A
    d[D_B] = B
    d[D_GAMMA2] = g2
    d[D_GAMMA1] = g1
    d[D_GAMMA0] = g0
    d[D_ALPHA3] = a3
    d[D_ALPHA2] = a2
    d[D_ALPHA1] = a1
    d[D_ALPHA0] = a0
    d[D_BO0], d[D_BO1], d[D_AO1] = outer_discrete(g1, g0, g2, Ts, method)
    d[D_BI0], d[D_BI1], d[D_BI2], d[D_AI1], d[D_AI2] = inner_discrete(a2, a1, a0, a3, Ts, method)


@njit(cache=True, nogil=True, error_model="numpy")
def design_for(P, w2, d):
    """The scenario's controller (poles, Ts, discretisation; the motor constants are known to
    it) designed for an assumed omega_0^2 = w2 [rad^2/s^2], into d."""
    A = P[P_KMOT] / (P[P_N] * P[P_J])
    B = P[P_NU] / P[P_J]
    design_into(P[P_OUTER_POLE], P[P_INNER_POLE], w2, A, B, P[P_TS], int(P[P_METHOD]), d)


@njit(cache=True, nogil=True, error_model="numpy")
def design_from_params(P, d):
    """The scenario's design (slots P_*) into d, for the assumed tip mass."""
    design_for(P, P[P_C] / (P[P_DESIGN_M] * P[P_L] * P[P_L]), d)


@njit(cache=True, nogil=True, error_model="numpy")
def hub_reference(d, r):
    """(theta_m*, theta_m*', u_c*) from the tip reference derivatives r[0..4] (paper 13, 26)."""
    w2 = d[D_W2]
    thm_ref = r[0] + r[2] / w2
    thm_ref_d = r[1] + r[3] / w2
    thm_ref_dd = r[2] + r[4] / w2
    return thm_ref, thm_ref_d, (thm_ref_dd + d[D_B] * thm_ref_d) / d[D_A]


@njit(cache=True, nogil=True, error_model="numpy")
def gpi_output(P, d, xc, r, thm_meas, gam_meas):
    """The voltage the controller computes at t_k, before saturation, from the measurements
    (no state change). Returns (u_raw, theta_m*, theta_mr*, e_outer, e_inner, v_inner)."""
    thm_ref, _, uc_ff = hub_reference(d, r)
    tht_hat = thm_meas - gam_meas / P[P_C]  # paper (20)
    e_o = r[0] - tht_hat
    yo = d[D_BO0] * e_o + xc[X_ZO]
    thmr = thm_ref + yo
    e_i = thmr - thm_meas
    v = d[D_BI0] * e_i + xc[X_Z1]
    u_raw = uc_ff + v + gam_meas / (P[P_KMOT] * P[P_N])  # compensation Gamma / (k n)
    return u_raw, thm_ref, thmr, e_o, yo, e_i, v


@njit(cache=True, nogil=True, error_model="numpy")
def gpi_update(P, d, xc, e_o, yo, e_i, v, u_raw):
    """Advance the controller memory after a step; returns the saturated voltage u_k.

    Anti-windup (conditioning): the inner recursion sees the inner output actually applied,
    v + (u - u_raw), so its integrator cannot run away while the voltage is clipped.
    """
    umax = P[P_UMAX]
    u = min(max(u_raw, -umax), umax)
    xc[X_ZO] = d[D_BO1] * e_o - d[D_AO1] * yo
    v_used = v + (u - u_raw) if P[P_ANTI_WINDUP] != 0.0 else v
    z1n = d[D_BI1] * e_i - d[D_AI1] * v_used + xc[X_Z2]
    xc[X_Z2] = d[D_BI2] * e_i - d[D_AI2] * v_used
    xc[X_Z1] = z1n
    return u
