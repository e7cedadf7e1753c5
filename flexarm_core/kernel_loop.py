"""The compiled sampled-data loop: one run (`run_one`: signals, metrics, closed-loop matrix) and
many in parallel (`run_batch`), both through the same code, so they agree bit for bit.

Extending it (names, not positions: every array's slots are in `kernel_slots`):

- a parameter: add a ``P_*`` slot (bump N_PARAMS) and fill it in `simulator.pack_params`;
- a plant model: add its matrices / step functions beside `kernel_plant.step_plant`, select
  it with a ``P_*`` code, and advance it in `run_one` where the plant is stepped (the
  controller only sees theta_m and Gamma through the sensor lines above that);
- a controller redesign mid-run (adaptive GPI): call `kernel_control.design_into` on ``d``
  between two samples; the controller memory ``xc`` (``X_*``) carries over;
- a signal: add an ``S_*`` row (bump N_SIGNALS) and its name to `simulator.SIGNALS`;
- a metric: add an ``M_*`` slot before the status slots, compute it in
  `kernel_metrics.compute_metrics`, and name it in `simulator.METRICS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .kernel_adaptive import E_OFF, E_STATUS, N_EST, adapt_init, adapt_metrics, adapt_step
from .kernel_control import design_from_params, gpi_output, gpi_update
from .kernel_metrics import compute_metrics
from .kernel_modal import fast_sample, loop_matrices_modal, step_sample, tip_coefficient, unpack
from .kernel_plant import _expm_aug, plant_matrices, step_plant
from .kernel_reference import reference_at
from .kernel_slots import (
    ABORT_BUDGET_EVENTS,
    ABORT_CANCELLED,
    ABORT_NONE,
    D_AI1,
    D_AI2,
    D_AO1,
    D_BI0,
    D_BI1,
    D_BI2,
    D_BO0,
    D_BO1,
    DIVERGED_LIMIT,
    M_ABORT,
    M_ABORT_T,
    M_DIVERGED,
    M_LOOP_N,
    M_N_OK,
    M_WORK,
    N_DESIGN,
    N_LOOP,
    N_LOOP_MAX,
    N_RESULTS,
    N_SIGNALS,
    N_WORK,
    P_C,
    P_CANCEL_EVERY,
    P_DELAY,
    P_ENC_RES,
    P_GC,
    P_J,
    P_KMOT,
    P_L,
    P_M,
    P_N,
    P_NOISE_STD,
    P_NU,
    P_OPEN_LOOP,
    P_SEED,
    P_TS,
    P_UMAX,
    P_WORK_BASE,
    P_WORK_PER_SAMPLE,
    S_ERROR,
    S_GAMMA,
    S_GAMMA_MEAS,
    S_OMEGA0_HAT,
    S_T,
    S_THETA_M,
    S_THETA_M_MEAS,
    S_THETA_M_REF,
    S_THETA_MR,
    S_THETA_T,
    S_THETA_T_REF,
    S_U,
    T_CANCEL,
    T_STARTED,
    X_U_DELAYED,
)


@njit(cache=True, nogil=True, error_model="numpy")
def noise_sequence(seed, n, std):
    """Gauge noise N(0, std^2), reproducible from the seed (the same in single and batch runs)."""
    if std <= 0.0:
        return np.empty(0)
    np.random.seed(seed)
    return np.random.standard_normal(n) * std


@njit(cache=True, nogil=True, error_model="numpy")
def _stop(out, k, h):
    """Samples k.. of a run that stopped: NaN, with their times."""
    N = out.shape[1]
    for kk in range(k, N):
        for i in range(N_SIGNALS):
            out[i, kk] = math.nan
        out[S_T, kk] = kk * h


@njit(cache=True, nogil=True, error_model="numpy")
def run_one(P, mv, u_open, cancel, out, met, F, MP, dist, XS):
    """Simulate one run: signals into out (N_SIGNALS, n), results into met (N_RESULTS: the
    metrics, then M_DIVERGED, M_ABORT, M_ABORT_T, M_WORK, M_N_OK, M_LOOP_N), the linearised sampled
    closed-loop matrix into F (N_LOOP_MAX square, zero-padded).

    The plant: the paper's one-mode arm (4 states, below) when MP is empty, else the modal
    plant of SPEC 8 (`kernel_modal`; MP from `modal_plant.ModalPlant.flat`) with the loads
    dist ((n, 4) [kind, start, stop, value], `disturbances.disturbances_array`); its state
    goes into XS (nx, n) when XS has rows.

    P: parameters (P_* slots); mv: moves (n_moves, 4) [from, to, start, duration]; u_open: the
    applied voltages when P[P_OPEN_LOOP] is set (else unused, may be empty); cancel: the caller's
    token (T_* slots), looked at every P[P_CANCEL_EVERY] samples.

    Timing (SPEC 1, 7): at t_k the controller reads the sensors and computes u_k; with
    P[P_DELAY] = 0 it is applied over [t_k, t_k+1), with 1 over [t_k+1, t_k+2) (0 V before).
    Signal S_U is the voltage applied over [t_k, t_k+1).
    """
    N = out.shape[1]
    h = P[P_TS]
    for i in range(N_RESULTS):
        met[i] = math.nan
    met[M_DIVERGED] = 0.0
    met[M_ABORT] = ABORT_NONE
    d = np.empty(N_DESIGN)
    design_from_params(P, d)
    met[M_LOOP_N] = sampled_loop_matrix(P, d, F, MP)
    E = np.empty(N_EST)  # the adaptive estimator (SPEC 9); inert unless enabled
    adapt_init(P, mv, E)
    adaptive = E[E_STATUS] != E_OFF
    if cancel[T_CANCEL] != 0:
        _stop(out, 0, h)
        met[M_ABORT] = ABORT_CANCELLED
        met[M_ABORT_T] = 0.0
        met[M_WORK] = 0.0
        met[M_N_OK] = 0.0
        compute_metrics(out, mv, P[P_UMAX], 0, met)
        return
    J, nu, kmot, n, L, c, m, Gc = (P[P_J], P[P_NU], P[P_KMOT], P[P_N], P[P_L], P[P_C], P[P_M],
                                   P[P_GC])
    res = P[P_ENC_RES]
    open_loop = P[P_OPEN_LOOP] != 0.0
    delay = P[P_DELAY] != 0.0 and not open_loop
    work_base = P[P_WORK_BASE]
    work_rate = P[P_WORK_PER_SAMPLE]
    every = max(1, int(P[P_CANCEL_EVERY]))
    noise = noise_sequence(np.int64(P[P_SEED]), N, P[P_NOISE_STD])
    has_noise = noise.size == N
    M, bvec, W2 = plant_matrices(J, nu, c, m, L, n, kmot)
    Eh = np.empty((5, 5))
    _expm_aug(M, bvec, h, Eh)
    x = np.zeros(4)
    # without Coulomb friction the hub never sticks: start "moving" so the first samples at rest
    # take the fast path rather than the stuck-hub event search (same numbers, 0 = 0)
    mode = 0 if Gc > 0.0 else 1
    xc = np.zeros(4)
    r = np.empty(5)
    xe = np.empty(4)
    tmp = np.empty(4)
    work = np.zeros(N_WORK, dtype=np.int64)
    W = math.sqrt(W2)
    cwh = math.cos(W * h)  # the stuck hub's tip rotation over one whole sample
    swh = math.sin(W * h)
    # contiguous copies: strided column views make the per-sample reference far slower
    mf = np.ascontiguousarray(mv[:, 0])
    mt = np.ascontiguousarray(mv[:, 1])
    ms = np.ascontiguousarray(mv[:, 2])
    md = np.ascontiguousarray(mv[:, 3])
    n_ok = N
    # the modal plant (SPEC 8): X = [theta, q.., theta', q'..]
    modal = MP.size > 0
    nx, nsub, hs, wmax, Am, Bcm, Esub, _, mdm, jimp, ytht, ygam = unpack(MP)
    X = np.zeros(nx)
    Wm = np.empty((8, max(nx, 1)))
    brk = np.empty(2 * dist.shape[0] + 2)
    tipcoef = tip_coefficient(mdm)
    keep_x = XS.shape[0] > 0
    no_loads = dist.shape[0] == 0
    B1 = np.empty(nx)
    B2 = np.empty(nx)
    next_look = every  # the next sample that looks at the token (no integer division per sample)
    for k in range(N):
        if k == next_look:
            next_look += every
            stop = cancel[T_CANCEL] != 0
        else:
            stop = False
        if stop:
            _stop(out, k, h)
            met[M_ABORT] = ABORT_CANCELLED
            met[M_ABORT_T] = k * h
            n_ok = k
            break
        t = k * h
        reference_at(t, mf, mt, ms, md, r)
        if modal:
            gam = 0.0
            tht = 0.0
            for i in range(nx):
                gam += ygam[i] * X[i]
                tht += ytht[i] * X[i]
            x[0] = X[0]
            x[2] = tht
        else:
            gam = c * (x[0] - x[2])
        # sensors: in floating point (an integer rounding would overflow for a tiny resolution)
        thm_meas = x[0] if res <= 0.0 else np.floor(x[0] / res + 0.5) * res
        gam_meas = gam + noise[k] if has_noise else gam
        # called only when on: a call with five array arguments costs ~60 ns a sample, more
        # than the rest of the controller
        out[S_OMEGA0_HAT, k] = adapt_step(P, E, d, xc, r, t, thm_meas, gam_meas) \
            if adaptive else math.nan
        u_raw, thm_ref, thmr, e_o, yo, e_i, v = gpi_output(P, d, xc, r, thm_meas, gam_meas)
        if open_loop:
            u_raw = u_open[k]
        if not (math.isfinite(u_raw) and abs(x[0]) < DIVERGED_LIMIT and abs(x[2]) < DIVERGED_LIMIT):
            met[M_DIVERGED] = 1.0
            _stop(out, k, h)
            n_ok = k
            break
        u_cmd = gpi_update(P, d, xc, e_o, yo, e_i, v, u_raw)
        if delay:
            u = xc[X_U_DELAYED]
            xc[X_U_DELAYED] = u_cmd
        else:
            u = u_cmd
        out[S_T, k] = t
        out[S_THETA_T_REF, k] = r[0]
        out[S_THETA_T, k] = x[2]
        out[S_THETA_M_REF, k] = thm_ref
        out[S_THETA_MR, k] = thmr
        out[S_THETA_M, k] = x[0]
        out[S_ERROR, k] = r[0] - x[2]
        out[S_U, k] = u
        out[S_GAMMA, k] = gam
        out[S_THETA_M_MEAS, k] = thm_meas
        out[S_GAMMA_MEAS, k] = gam_meas
        if modal and keep_x:
            for i in range(nx):
                XS[i, k] = X[i]
        if k == N - 1:
            break
        if modal:
            if no_loads and fast_sample(X, mode, u, Esub, nsub, kmot * n, n * Gc, mdm, B1, B2,
                                        Wm):
                continue
            mode = step_sample(X, mode, u, t, h, dist, Am, Bcm, Esub, hs, nsub, wmax, mdm,
                               kmot * n, n * Gc, tipcoef, jimp, Wm, brk, work)
        # fast paths (no friction event in this sample); anything else goes to step_plant
        elif mode != 0:
            tin = (kmot * u - Gc * mode) / n
            y0 = Eh[0, 0] * x[0] + Eh[0, 1] * x[1] + Eh[0, 2] * x[2] + Eh[0, 3] * x[3] + Eh[0, 4] * tin
            y1 = Eh[1, 0] * x[0] + Eh[1, 1] * x[1] + Eh[1, 2] * x[2] + Eh[1, 3] * x[3] + Eh[1, 4] * tin
            if y1 * mode > 0.0 or Gc == 0.0:
                y2 = Eh[2, 0] * x[0] + Eh[2, 1] * x[1] + Eh[2, 2] * x[2] + Eh[2, 3] * x[3] \
                    + Eh[2, 4] * tin
                y3 = Eh[3, 0] * x[0] + Eh[3, 1] * x[1] + Eh[3, 2] * x[2] + Eh[3, 3] * x[3] \
                    + Eh[3, 4] * tin
                x[0] = y0
                x[1] = y1
                x[2] = y2
                x[3] = y3
                continue
        else:
            drive = kmot * u - gam / n
            if abs(drive) <= Gc:
                d0 = x[2] - x[0]
                v0 = x[3]
                hi = (Gc - kmot * u) * n / c
                lo = (-Gc - kmot * u) * n / c
                if math.hypot(d0, v0 / W) < min(hi, -lo):  # the tip cannot reach breakaway
                    x[2] = x[0] + d0 * cwh + v0 / W * swh
                    x[3] = -d0 * W * swh + v0 * cwh
                    continue
        if not modal:
            mode = step_plant(x, mode, u, h, Eh, M, bvec, W2, c, kmot, n, Gc, xe, tmp, work)
        total = work[0] + work[1] + work[2]
        if total > work_base + work_rate * (k + 1):
            # the plant's event handling costs more than any sane run: stop and say why
            kind = 0
            for i in range(1, N_WORK):
                if work[i] > work[kind]:
                    kind = i
            met[M_ABORT] = ABORT_BUDGET_EVENTS + kind
            met[M_ABORT_T] = t
            _stop(out, k + 1, h)
            n_ok = k + 1
            break
    met[M_WORK] = float(work[0] + work[1] + work[2])
    met[M_N_OK] = n_ok
    compute_metrics(out, mv, P[P_UMAX], n_ok, met)
    adapt_metrics(P, E, met)


@njit(cache=True, nogil=True, error_model="numpy")
def loop_matrices(P, d):
    """The linearised sampled loop cut at the actuator (no friction or saturation, perfect
    sensors, references zero), true plant and designed controller:

        s_{k+1} = Phi s_k + Gam u_applied_k,   u_computed_k = K . s_k,

    state s = [x (4), outer filter state, inner filter states (2)]. With no computation delay
    u_applied = u_computed; with one, u_applied_k = u_computed_{k-1}.
    """
    J, nu, kmot, n, L, c, m, h = (P[P_J], P[P_NU], P[P_KMOT], P[P_N], P[P_L], P[P_C], P[P_M],
                                  P[P_TS])
    M, bvec, _ = plant_matrices(J, nu, c, m, L, n, kmot)
    E = np.empty((5, 5))
    _expm_aug(M, bvec, h, E)
    # every signal as a row vector over s
    e_o = np.zeros(N_LOOP)
    e_o[2] = -1.0  # linearised theta_t_hat = theta_m - Gamma/c = theta_t
    yo = d[D_BO0] * e_o
    yo[4] += 1.0
    e_i = yo.copy()
    e_i[0] -= 1.0
    v = d[D_BI0] * e_i
    v[5] += 1.0
    K = v.copy()
    K[0] += c / (kmot * n)  # the torque compensation Gamma / (k n)
    K[2] -= c / (kmot * n)
    Phi = np.zeros((N_LOOP, N_LOOP))
    Gam = np.zeros(N_LOOP)
    for i in range(4):
        Phi[i, :4] = E[i, :4]
        Gam[i] = E[i, 4] * (kmot / n)
    Phi[4, :] = d[D_BO1] * e_o - d[D_AO1] * yo
    Phi[5, :] = d[D_BI1] * e_i - d[D_AI1] * v
    Phi[5, 6] += 1.0
    Phi[6, :] = d[D_BI2] * e_i - d[D_AI2] * v
    return Phi, Gam, K


@njit(cache=True, nogil=True, error_model="numpy")
def sampled_loop_matrix(P, d, F, MP):
    """Closed-loop matrix of `loop_matrices` (or `kernel_modal.loop_matrices_modal` when MP
    holds a modal plant) into F (zero-padded to N_LOOP_MAX); returns its size: the loop's
    states, plus one with a computation delay (the delayed voltage is a state)."""
    if MP.size > 0:
        Phi, Gam, K = loop_matrices_modal(P, d, MP)
    else:
        Phi, Gam, K = loop_matrices(P, d)
    nl = Phi.shape[0]
    F[:, :] = 0.0
    if P[P_DELAY] != 0.0:
        F[:nl, :nl] = Phi
        F[:nl, nl] = Gam
        F[nl, :nl] = K
        return nl + 1
    for i in range(nl):
        for j in range(nl):
            F[i, j] = Phi[i, j] + Gam[i] * K[j]
    return nl


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def run_batch(P, MV, NMV, NS, cancel, keep, OUT, MET, FM, MPS, NMP, DIST, ND):
    """Many runs in parallel through `run_one`. P: (runs, N_PARAMS); MV: (runs, max_moves, 4)
    with NMV moves each; NS: samples per run; OUT: (runs, N_SIGNALS, max samples) when keep,
    else unused (scratch per run); MET: (runs, N_RESULTS); FM: (runs, N_LOOP_MAX, N_LOOP_MAX);
    MPS: (runs, max len) modal plants with NMP floats each (0: the one-mode arm); DIST: (runs,
    max loads, 4) with ND loads each."""
    R = P.shape[0]
    for i in prange(R):
        ns = NS[i]
        out = OUT[i, :, :ns] if keep else np.empty((N_SIGNALS, ns))
        cancel[T_STARTED] += 1  # approximate: increments from several threads may collide
        run_one(P[i], MV[i, :NMV[i], :], np.empty(0), cancel, out, MET[i], FM[i],
                MPS[i, :NMP[i]].copy(), DIST[i, :ND[i], :].copy(), np.empty((0, 0)))
    return R


__all__ = ["N_LOOP_MAX", "loop_matrices", "noise_sequence", "run_batch", "run_one",
           "sampled_loop_matrix"]
