"""Online algebraic identification of omega_0 and the certainty-equivalence redesign, inside the
compiled loop (SPEC 9; one call per sample from `kernel_loop.run_one`).

Source: J. Becedas, J. R. Trapero, V. Feliu, H. Sira-Ramirez, "Adaptive controller for
single-link flexible manipulators based on algebraic identification and generalized
proportional integral control", IEEE Trans. Systems, Man, and Cybernetics B 39(3), 2009; the
algebraic identification method of M. Fliess and H. Sira-Ramirez ("An algebraic framework for
linear identification", ESAIM COCV 9, 2003).

The estimator. The beam: m L^2 theta_t'' = Gamma and theta_t = theta_m - Gamma / c, so with
y = c theta_m - Gamma (= c theta_t, from the measured theta_m and Gamma),

    y'' = w Gamma,      w = omega_0^2 = c / (m L^2)   (unknown).

Laplace: s^2 Y - s y(0) - y'(0) = w G(s). Differentiating twice with respect to s removes the
unknown initial conditions: 2 Y + 4 s Y' + s^2 Y'' = w G''. Multiplying by s^-3 (one
integration more than needed: no term is a raw, noisy sample) and going back to time
(d/ds <-> multiplication by -t, s^-1 <-> integration from 0):

    Int(t^2 y) - 4 Int^2(t y) + 2 Int^3(y) = w Int^3(t^2 Gamma),

t measured from the window's start (the first sample of the first move), Int^k the k-fold
iterated integral over [0, t]. With Int^2 f = t Int f - Int(tau f) and Int^3 f =
(t^2 Int f - 2 t Int(tau f) + Int(tau^2 f)) / 2 this is, with Y_k = Int tau^k y and
G_k = Int tau^k Gamma,

    n(t) = 6 Y_2 - 6 t Y_1 + t^2 Y_0,   d(t) = (t^2 G_2 - 2 t G_3 + G_4) / 2,   w_hat = n / d:

six running integrals (three more of |Gamma| for the scale below), a constant cost per sample.
Quadrature: the trapezoid sum with Gregory's end corrections up to second differences (exact
for cubics, O(h^4)), from the first three and the last three samples.

Declared once (a) the window is at least `min_window` long, (b) |d| is at least `threshold`
times its scale (the same Int^3 of tau^2 |Gamma|: a small ratio means d is mostly cancellation,
e.g. noise only), (c) the encoder's rounding cannot move n by more than 1 %, and (d) w_hat is
finite, positive and inside [c / (m_max L^2), c / (m_min L^2)]; then frozen. Past `max_window`
without a declaration it gives up: the design stays and identified_at is null.

The redesign (bumpless): from the declaration on, `kernel_control.design_for` redesigns the
controller every sample for 1/w moving from the assumed 1/w to 1/w_hat along a C2 smoothstep
over `blend` seconds (outer gains, hub reference theta_m* = theta_t* + theta_t*''/w and
feedforward together; the inner loop does not depend on w), and at every step the outer filter
state is re-initialised so the outer output is the same with the new gains at that sample.
"""

from __future__ import annotations

import math

from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .kernel_control import design_for
from .kernel_slots import (
    D_BO0,
    D_W2,
    M_IDENTIFIED_AT,
    M_OMEGA0_ESTIMATE,
    M_TIP_MASS_ESTIMATE,
    P_ADAPT_BLEND,
    P_ADAPT_ENABLED,
    P_ADAPT_M_MAX,
    P_ADAPT_M_MIN,
    P_ADAPT_MAX_WINDOW,
    P_ADAPT_MIN_WINDOW,
    P_ADAPT_THRESHOLD,
    P_C,
    P_ENC_RES,
    P_L,
    P_TS,
    X_ZO,
)

# --- estimator state (E) ---------------------------------------------------------------------
NI = 9  # integrands: tau^k y (k = 0..2), tau^k Gamma and tau^k |Gamma| (k = 2..4)
(
    E_STATUS,      # 0 waiting for the window, 1 integrating, 2 identified, 3 gave up, -1 off
    E_T0,          # [s] window start (first sample of the first move)
    E_J,           # samples in the window so far
    E_W,           # identified w [rad^2/s^2]
    E_T_ID,        # [s] time of the declaration
    E_INV_OLD,     # 1/w of the design before
    E_INV_NEW,     # 1/w_hat
) = range(7)
E_SUM = 7               # plain sums of the integrands' samples (NI)
E_FF = E_SUM + NI       # their first three samples, row-major (3 x NI)
E_FL = E_FF + 3 * NI    # their last three
N_EST = E_FL + 3 * NI
E_OFF = -1.0


@njit(cache=True, nogil=True, error_model="numpy")
def adapt_init(P, mv, E):
    """Estimator state E (N_EST) for a run: the window opens at the first move that moves."""
    for i in range(N_EST):
        E[i] = 0.0
    E[E_W] = math.nan
    E[E_T_ID] = math.nan
    E[E_T0] = math.inf
    if P[P_ADAPT_ENABLED] == 0.0:
        E[E_STATUS] = E_OFF
        return
    for i in range(mv.shape[0]):
        if mv[i, 1] != mv[i, 0]:
            E[E_T0] = mv[i, 2]
            break


@njit(cache=True, nogil=True, error_model="numpy")
def _integrand(i, tau, y, g):
    """tau^i y for i < 3, then tau^(i-1) Gamma (i = 3..5), then tau^(i-4) |Gamma| (i = 6..8)."""
    if i < 3:
        return tau ** i * y
    if i < 6:
        return tau ** (i - 1) * g
    return tau ** (i - 4) * abs(g)


@njit(cache=True, nogil=True, error_model="numpy")
def _integral(E, i, h):
    """Gregory's rule for integrand i from the plain sum S of its samples: h (S - (f_0 + f_n)/2)
    - h/12 (nabla f_n - delta f_0) - h/24 (nabla^2 f_n + delta^2 f_0) (at least five samples)."""
    f0, f1, f2 = E[E_FF + i], E[E_FF + NI + i], E[E_FF + 2 * NI + i]
    l0, l1, l2 = E[E_FL + i], E[E_FL + NI + i], E[E_FL + 2 * NI + i]
    S = E[E_SUM + i] - 0.5 * (f0 + l2)
    corr = (l2 - l1) - (f1 - f0)
    corr2 = (l2 - 2.0 * l1 + l0) + (f2 - 2.0 * f1 + f0)
    return h * (S - corr / 12.0 - corr2 / 24.0)


@njit(cache=True, nogil=True, error_model="numpy")
def estimate(E, h, t, threshold, q):
    """w_hat = n / d over the window [0, t]: NaN while |d| < threshold * its scale or while
    the encoder's rounding (|error| <= q in y) could change n by more than 1 %."""
    Y0 = _integral(E, 0, h)
    Y1 = _integral(E, 1, h)
    Y2 = _integral(E, 2, h)
    G2 = _integral(E, 3, h)
    G3 = _integral(E, 4, h)
    G4 = _integral(E, 5, h)
    A2 = _integral(E, 6, h)
    A3 = _integral(E, 7, h)
    A4 = _integral(E, 8, h)
    num = 6.0 * Y2 - 6.0 * t * Y1 + t * t * Y0
    den = 0.5 * (t * t * G2 - 2.0 * t * G3 + G4)
    scale = 0.5 * (t * t * A2 - 2.0 * t * A3 + A4)
    if not (scale > 0.0 and abs(den) >= threshold * scale):
        return math.nan
    # |n error| <= q Int_0^t |6 tau^2 - 6 t tau + t^2| dtau = q t^3 2 / (3 sqrt 3)
    if abs(num) < 100.0 * q * t * t * t * 2.0 / (3.0 * math.sqrt(3.0)):
        return math.nan
    return num / den


@njit(cache=True, nogil=True, error_model="numpy")
def _redesign(P, d, xc, r, thm_meas, gam_meas, w):
    """The controller designed for w, its outer output unchanged at this sample (bumpless:
    the outer filter state takes up the change of its direct feedthrough)."""
    e_o = r[0] - (thm_meas - gam_meas / P[P_C])
    yo = d[D_BO0] * e_o + xc[X_ZO]
    design_for(P, w, d)
    xc[X_ZO] = yo - d[D_BO0] * e_o


@njit(cache=True, nogil=True, error_model="numpy")
def adapt_step(P, E, d, xc, r, t, thm_meas, gam_meas):
    """One sample of the estimator (before the controller reads d): accumulate, maybe declare
    and redesign, advance the blend. Returns omega_0_hat [rad/s] (NaN until identified)."""
    st = E[E_STATUS]
    if st == E_OFF:
        return math.nan
    if st == 2.0:
        blend = P[P_ADAPT_BLEND]
        s = 1.0 if blend <= 0.0 else min(1.0, (t - E[E_T_ID]) / blend)
        if d[D_W2] != 1.0 / E[E_INV_NEW]:
            sm = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # C2 smoothstep 0 -> 1
            inv = E[E_INV_NEW] if s >= 1.0 else E[E_INV_OLD] + (E[E_INV_NEW] - E[E_INV_OLD]) * sm
            _redesign(P, d, xc, r, thm_meas, gam_meas, 1.0 / inv)
        return math.sqrt(E[E_W])
    if st == 3.0:
        return math.nan
    h = P[P_TS]
    if st == 0.0:
        if t < E[E_T0] - 1e-9 * h:
            return math.nan
        E[E_T0] = t
        E[E_STATUS] = 1.0
    c = P[P_C]
    tau = t - E[E_T0]
    j = int(E[E_J])
    y = c * thm_meas - gam_meas
    for i in range(NI):
        fi = _integrand(i, tau, y, gam_meas)
        E[E_SUM + i] += fi
        E[E_FL + i] = E[E_FL + NI + i]
        E[E_FL + NI + i] = E[E_FL + 2 * NI + i]
        E[E_FL + 2 * NI + i] = fi
        if j < 3:
            E[E_FF + NI * j + i] = fi
    E[E_J] = j + 1
    if tau > P[P_ADAPT_MAX_WINDOW] + 1e-9 * h:
        E[E_STATUS] = 3.0
        return math.nan
    if j < 4 or tau < P[P_ADAPT_MIN_WINDOW] - 1e-9 * h:
        return math.nan
    w = estimate(E, h, tau, P[P_ADAPT_THRESHOLD], 0.5 * c * P[P_ENC_RES])
    L = P[P_L]
    if not (math.isfinite(w) and c / (P[P_ADAPT_M_MAX] * L * L) <= w <= c / (P[P_ADAPT_M_MIN] * L * L)):
        return math.nan
    E[E_W] = w
    E[E_T_ID] = t
    E[E_INV_OLD] = 1.0 / d[D_W2]
    E[E_INV_NEW] = 1.0 / w
    E[E_STATUS] = 2.0
    if P[P_ADAPT_BLEND] <= 0.0:
        _redesign(P, d, xc, r, thm_meas, gam_meas, w)
    return math.sqrt(w)


@njit(cache=True, nogil=True, error_model="numpy")
def adapt_metrics(P, E, met):
    """omega0_estimate [rad/s], tip_mass_estimate [kg], identified_at [s] (NaN: never)."""
    if E[E_STATUS] == 2.0:
        met[M_OMEGA0_ESTIMATE] = math.sqrt(E[E_W])
        met[M_TIP_MASS_ESTIMATE] = P[P_C] / (E[E_W] * P[P_L] * P[P_L])
        met[M_IDENTIFIED_AT] = E[E_T_ID]


__all__ = ["E_OFF", "E_STATUS", "N_EST", "adapt_init", "adapt_metrics", "adapt_step"]
