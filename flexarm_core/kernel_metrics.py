"""Metrics of one run from its signal array, inside the compiled loop (SPEC 4 and 7)."""

from __future__ import annotations

import math

from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .kernel_slots import (
    M_FINAL_ERROR,
    M_MAX_ABS_ERROR,
    M_MAX_DEFLECTION,
    M_MODEL_VALID,
    M_OVERSHOOT,
    M_PEAK_TORQUE,
    M_PEAK_VOLTAGE,
    M_RESIDUAL_VIBRATION,
    M_RMS_ERROR,
    M_RMS_VOLTAGE_AFTER_MOVE,
    M_SATURATED,
    M_SETTLE_AFTER_MOVE,
    M_SETTLING,
    MODEL_DEFLECTION_LIMIT,
    N_METRICS,
    S_ERROR,
    S_GAMMA,
    S_T,
    S_THETA_M,
    S_THETA_T,
    S_U,
)

SETTLING_BAND = 0.02  # settling_time: within 2 % of |move| (SPEC 4)
SETTLE_AFTER_MOVE_BAND = 0.01  # settle_after_move: within 1 % of |move| (SPEC 7)


@njit(cache=True, nogil=True, error_model="numpy")
def metrics_move(mv):
    """Index of the move the overshoot and settling metrics judge: the last one that moves (a
    trailing hold waypoint would leave nothing to settle)."""
    for i in range(mv.shape[0] - 1, -1, -1):
        if mv[i, 1] != mv[i, 0]:
            return i
    return mv.shape[0] - 1


@njit(cache=True, nogil=True, error_model="numpy")
def _settled_from(out, n_ok, t_from, target, band):
    """Time from t_from until |theta_t - target| <= band for good, or NaN if the last sample
    is still outside (or no sample lies after t_from)."""
    last_out = -1
    k0 = -1
    for k in range(n_ok):
        if out[S_T, k] < t_from - 1e-12:
            continue
        if k0 < 0:
            k0 = k
        if abs(out[S_THETA_T, k] - target) > band:
            last_out = k
    if k0 < 0 or last_out == n_ok - 1:
        return math.nan
    if last_out < 0:
        return 0.0
    return out[S_T, last_out + 1] - t_from


@njit(cache=True, nogil=True, error_model="numpy")
def compute_metrics(out, mv, umax, n_ok, metrics):
    """Metrics of one run's first n_ok samples into metrics[:N_METRICS] (NaN where undefined).

    Metrics that need the whole run (final error, settling, residual vibration) are NaN when
    the run stopped early (diverged or aborted: n_ok < the run's length).

    - max_deflection = max |theta_m - theta_t| [rad], the beam's bending angle;
    - model_valid = 1 when max_deflection <= MODEL_DEFLECTION_LIMIT (0.1 rad: the tip
      deflection (theta_m - theta_t) L stays within 10 % of L, where the linear
      small-deflection cantilever of SPEC 1 and 6 holds to a few %) over a complete run;
    - settle_after_move: from the END of the judged move until |theta_t - target| stays
      within 1 % of |move| [s] (NaN if it is still outside at the last sample);
    - residual_vibration: max |error| from the end of the judged move on [rad];
    - rms_voltage_after_move: RMS of the applied voltage from the end of the judged move on
      [V]: the reference is still there, so what remains is the controller's answer to the
      encoder's quantisation and the gauges' noise (NaN when no sample lies after the move).
    """
    N = out.shape[1]
    for i in range(N_METRICS):
        metrics[i] = math.nan
    max_err = 0.0
    sq = 0.0
    peak_u = 0.0
    peak_g = 0.0
    max_defl = 0.0
    nsat = 0
    for k in range(n_ok):
        e = out[S_ERROR, k]
        max_err = max(max_err, abs(e))
        sq += e * e
        au = abs(out[S_U, k])
        peak_u = max(peak_u, au)
        if au >= umax * (1.0 - 1e-12):
            nsat += 1
        peak_g = max(peak_g, abs(out[S_GAMMA, k]))
        max_defl = max(max_defl, abs(out[S_THETA_M, k] - out[S_THETA_T, k]))
    if n_ok == 0:
        return
    complete = n_ok == N
    metrics[M_MAX_ABS_ERROR] = max_err
    metrics[M_RMS_ERROR] = math.sqrt(sq / n_ok)
    if complete:
        metrics[M_FINAL_ERROR] = abs(out[S_ERROR, N - 1])
    metrics[M_PEAK_VOLTAGE] = peak_u
    metrics[M_SATURATED] = nsat / n_ok
    metrics[M_PEAK_TORQUE] = peak_g
    metrics[M_MAX_DEFLECTION] = max_defl
    # a run that left the range (or stopped, diverging) is outside the model
    metrics[M_MODEL_VALID] = 1.0 if (max_defl <= MODEL_DEFLECTION_LIMIT and complete) else 0.0
    j = metrics_move(mv)
    move_from, move_to, move_start, move_dur = mv[j, 0], mv[j, 1], mv[j, 2], mv[j, 3]
    move_end = move_start + move_dur
    if complete:
        res = -1.0
        usq = 0.0
        n_after = 0
        for k in range(n_ok):
            if out[S_T, k] >= move_end - 1e-12:
                res = max(res, abs(out[S_ERROR, k]))
                usq += out[S_U, k] * out[S_U, k]
                n_after += 1
        if res >= 0.0:
            metrics[M_RESIDUAL_VIBRATION] = res
        if n_after > 0:
            metrics[M_RMS_VOLTAGE_AFTER_MOVE] = math.sqrt(usq / n_after)
    move = move_to - move_from
    if move == 0.0:
        metrics[M_OVERSHOOT] = 0.0
        return
    sgn = 1.0 if move > 0 else -1.0
    exc = 0.0
    seen = False
    for k in range(n_ok):
        if out[S_T, k] < move_start - 1e-12:
            continue
        seen = True
        exc = max(exc, sgn * (out[S_THETA_T, k] - move_to))
    if not seen:  # the last move starts after the run ends: nothing to judge
        return
    metrics[M_OVERSHOOT] = max(0.0, exc) / abs(move) * 100.0
    if complete:
        metrics[M_SETTLING] = _settled_from(out, n_ok, move_start, move_to,
                                            SETTLING_BAND * abs(move))
        metrics[M_SETTLE_AFTER_MOVE] = _settled_from(out, n_ok, move_end, move_to,
                                                     SETTLE_AFTER_MOVE_BAND * abs(move))
