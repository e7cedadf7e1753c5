"""The reference trajectory inside the compiled loop: sums of rest-to-rest 9th-degree moves."""

from __future__ import annotations

import numpy as np
from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))

# Rest-to-rest polynomial sigma(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 and its
# derivatives up to order 4, ascending powers (row k: d^k sigma / ds^k).
_SIGMA = np.zeros((5, 10))
_SIGMA[0, 5:] = [126.0, -420.0, 540.0, -315.0, 70.0]
for _k in range(1, 5):
    _SIGMA[_k, :-1] = _SIGMA[_k - 1, 1:] * np.arange(1, 10)

@njit(cache=True, nogil=True, error_model="numpy")
def reference_at(t, mv_from, mv_to, mv_start, mv_dur, out):
    """theta_t* and its derivatives 0..4 at time t (sum of non-overlapping moves).

    The derivatives of sigma in factored form, u = s (1 - s), w = 1 - 2 s (u' = w, w^2 = 1 - 4u):
    sigma_1 = 630 u^4, sigma_2 = 2520 u^3 w, sigma_3 = 2520 u^2 (3 - 14 u),
    sigma_4 = 15120 u (1 - 7 u) w (sigma_k = d^k sigma / ds^k); equal to the `_SIGMA` rows
    (tests/core/test_reference.py) at a fraction of the cost of five Horner chains: this runs
    every sample of every run. The exported controllers use the same arithmetic.
    """
    for k in range(5):
        out[k] = 0.0
    out[0] = mv_from[0] if mv_from.size > 0 else 0.0
    for i in range(mv_to.size):
        s = (t - mv_start[i]) / mv_dur[i]
        d = mv_to[i] - mv_from[i]
        if s >= 1.0:
            out[0] += d
        elif s > 0.0:
            u = s * (1.0 - s)
            w = 1.0 - 2.0 * s
            u2 = u * u
            s2 = s * s
            out[0] += d * s2 * s2 * s * (126.0 + s * (-420.0 + s * (540.0 + s * (-315.0 + 70.0 * s))))
            inv = 1.0 / mv_dur[i]
            g = d * inv
            out[1] += g * 630.0 * u2 * u2
            g *= inv
            out[2] += g * 2520.0 * u2 * u * w
            g *= inv
            out[3] += g * 2520.0 * u2 * (3.0 - 14.0 * u)
            g *= inv
            out[4] += g * 15120.0 * u * (1.0 - 7.0 * u) * w


@njit(cache=True, error_model="numpy")
def reference_array(t, mv_from, mv_to, mv_start, mv_dur):
    """Reference derivatives 0..4 on a time grid, shape (5, len(t))."""
    out = np.empty((5, t.size))
    buf = np.empty(5)
    for i in range(t.size):
        reference_at(t[i], mv_from, mv_to, mv_start, mv_dur, buf)
        out[:, i] = buf
    return out
