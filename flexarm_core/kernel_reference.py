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

@njit(cache=True, error_model="numpy")
def reference_at(t, mv_from, mv_to, mv_start, mv_dur, out):
    """theta_t* and its derivatives 0..4 at time t (sum of non-overlapping moves)."""
    for k in range(5):
        out[k] = 0.0
    out[0] = mv_from[0] if mv_from.size > 0 else 0.0
    for i in range(mv_to.size):
        s = (t - mv_start[i]) / mv_dur[i]
        d = mv_to[i] - mv_from[i]
        if s >= 1.0:
            out[0] += d
        elif s > 0.0:
            scale = d
            for k in range(5):
                acc = 0.0
                for j in range(9, -1, -1):
                    acc = acc * s + _SIGMA[k, j]
                out[k] += scale * acc
                scale /= mv_dur[i]


@njit(cache=True, error_model="numpy")
def reference_array(t, mv_from, mv_to, mv_start, mv_dur):
    """Reference derivatives 0..4 on a time grid, shape (5, len(t))."""
    out = np.empty((5, t.size))
    buf = np.empty(5)
    for i in range(t.size):
        reference_at(t[i], mv_from, mv_to, mv_start, mv_dur, buf)
        out[:, i] = buf
    return out
