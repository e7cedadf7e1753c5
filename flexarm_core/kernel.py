"""The compiled sampled-data loop: exact plant propagation with stick-slip friction + discrete GPI.

Everything here is numba-compiled and works on plain floats and arrays; `simulator.py` packs a
`Scenario` into these arguments. Between friction events the plant is linear with a constant
input (ZOH), so it is propagated exactly with the matrix exponential of the augmented system;
velocity zero crossings are located by safeguarded Newton on that exact solution, and the
stuck hub's breakaway instant analytically (the tip is then a harmonic oscillator), so friction
events cost no accuracy and there is no chattering.

State x = [theta_m, omega_m, theta_t, omega_t] at the gear output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Rest-to-rest polynomial sigma(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 and its
# derivatives up to order 4, ascending powers (row k: d^k sigma / ds^k).
_SIGMA = np.zeros((5, 10))
_SIGMA[0, 5:] = [126.0, -420.0, 540.0, -315.0, 70.0]
for _k in range(1, 5):
    _SIGMA[_k, :-1] = _SIGMA[_k - 1, 1:] * np.arange(1, 10)

MAX_EVENTS_PER_SAMPLE = 16  # friction events handled in one sample; bounds the work per step
DIVERGED_LIMIT = 1e6  # [rad] a state past this is a diverged run: stop and say so

N_METRICS = 8
(M_MAX_ABS_ERROR, M_RMS_ERROR, M_FINAL_ERROR, M_OVERSHOOT, M_SETTLING, M_PEAK_VOLTAGE,
 M_SATURATED, M_PEAK_TORQUE) = range(N_METRICS)

N_SIGNALS = 9
(S_T, S_THETA_T_REF, S_THETA_T, S_THETA_M_REF, S_THETA_MR, S_THETA_M, S_ERROR, S_U,
 S_GAMMA) = range(N_SIGNALS)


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


@njit(cache=True, error_model="numpy")
def _expm_aug(M, b, tau, E):
    """E = expm([[M, b], [0, 0]] * tau), 5x5, by scaling and squaring of a Taylor series."""
    A = np.zeros((5, 5))
    A[:4, :4] = M * tau
    A[:4, 4] = b * tau
    norm = 0.0
    for i in range(5):
        r = 0.0
        for j in range(5):
            r += abs(A[i, j])
        norm = max(norm, r)
    s = 0
    if norm > 0.25:
        s = int(math.ceil(math.log2(norm / 0.25)))
    A /= 2.0**s
    E[:, :] = 0.0
    term = np.eye(5)
    for i in range(5):
        E[i, i] = 1.0
    for n in range(1, 30):
        term = term @ A / n
        E += term
        if np.max(np.abs(term)) < 1e-18:
            break
    for _ in range(s):
        E[:, :] = E @ E


@njit(cache=True, error_model="numpy")
def _propagate(M, b, tau, tin, x, out):
    """out = state after tau seconds from x under constant input torque tin (no event).

    Short steps (||M|| tau <= 4, the usual case) sum the solution's Taylor series, which needs
    no matrices and no allocation; longer ones take the augmented matrix exponential.
    """
    norm = 0.0
    for i in range(4):
        rsum = 0.0
        for j in range(4):
            rsum += abs(M[i, j])
        norm = max(norm, rsum)
    if norm * tau > 4.0:
        E = np.empty((5, 5))
        _expm_aug(M, b, tau, E)
        for i in range(4):
            acc = E[i, 4] * tin
            for j in range(4):
                acc += E[i, j] * x[j]
            out[i] = acc
        return
    # term_1 = tau (M x + b tin), term_{j+1} = tau / (j + 1) M term_j
    t0 = x[0]
    t1 = x[1]
    t2 = x[2]
    t3 = x[3]
    o0, o1, o2, o3 = t0, t1, t2, t3
    scale = 1e-300 + abs(t0) + abs(t1) + abs(t2) + abs(t3)
    for j in range(60):
        f = tau / (j + 1)
        n0 = f * (M[0, 0] * t0 + M[0, 1] * t1 + M[0, 2] * t2 + M[0, 3] * t3)
        n1 = f * (M[1, 0] * t0 + M[1, 1] * t1 + M[1, 2] * t2 + M[1, 3] * t3)
        n2 = f * (M[2, 0] * t0 + M[2, 1] * t1 + M[2, 2] * t2 + M[2, 3] * t3)
        n3 = f * (M[3, 0] * t0 + M[3, 1] * t1 + M[3, 2] * t2 + M[3, 3] * t3)
        if j == 0:
            n0 += f * b[0] * tin
            n1 += f * b[1] * tin
            n2 += f * b[2] * tin
            n3 += f * b[3] * tin
            scale += abs(n0) + abs(n1) + abs(n2) + abs(n3)
        t0, t1, t2, t3 = n0, n1, n2, n3
        o0 += t0
        o1 += t1
        o2 += t2
        o3 += t3
        if j > 2 and abs(t0) + abs(t1) + abs(t2) + abs(t3) < 1e-18 * scale:
            break
    out[0] = o0
    out[1] = o1
    out[2] = o2
    out[3] = o3


@njit(cache=True, error_model="numpy")
def _first_level_time(d0, v0, W, level, upward, tmax):
    """First t in [0, tmax] where d(t) = d0 cos(W t) + v0/W sin(W t) crosses `level` upward
    (or downward), or -1. Called from inside the band, so that is the first exit there."""
    R = math.hypot(d0, v0 / W)
    if abs(level) >= R:
        return -1.0
    phi = math.atan2(v0 / W, d0)  # d(t) = R cos(W t - phi); d' > 0 where sin(W t - phi) < 0
    base = math.acos(level / R)
    th = phi - base if upward else phi + base
    period = 2.0 * math.pi / W
    t = (th / W) % period
    if period - t <= 1e-13 * period:  # on the level now, leaving: exit at once
        t = 0.0
    return t if t <= tmax else -1.0


@njit(cache=True, error_model="numpy")
def noise_sequence(seed, n, std):
    """Gauge noise N(0, std^2), reproducible from the seed (the same in single and batch runs)."""
    if std <= 0.0:
        return np.empty(0)
    np.random.seed(seed)
    return np.random.standard_normal(n) * std


@njit(cache=True, error_model="numpy")
def step_plant(x, mode, u, h, Eh, M, bvec, W2, c, kmot, n, Gc, xe, tmp):
    """Advance the plant over one sample of length h with voltage u held; returns the new mode.

    mode: 0 hub stuck, +1 / -1 moving with that velocity sign. Eh is the precomputed
    augmented exponential for a whole sample; xe, tmp are work vectors of length 4.
    """
    W = math.sqrt(W2)
    t = 0.0
    events = 0
    while t < h:
        rem = h - t
        check = events < MAX_EVENTS_PER_SAMPLE
        if mode == 0:
            gam = c * (x[0] - x[2])
            drive = kmot * u - gam / n  # shaft-side torque the friction must hold
            if check and abs(drive) > Gc:
                mode = 1 if drive > 0 else -1
                events += 1
                continue
            # tip oscillates about the clamped hub: delta = theta_t - theta_m
            d0 = x[2] - x[0]
            v0 = x[3]
            tb = -1.0
            if check:
                # breakaway when drive = k u + (c/n) delta leaves [-Gc, Gc]
                hi = (Gc - kmot * u) * n / c
                lo = (-Gc - kmot * u) * n / c
                t1 = _first_level_time(d0, v0, W, hi, True, rem)
                t2 = _first_level_time(d0, v0, W, lo, False, rem)
                tb = t1
                if t2 >= 0.0 and (tb < 0.0 or t2 < tb):
                    tb = t2
            dt = rem if tb < 0.0 else tb
            cw = math.cos(W * dt)
            sw = math.sin(W * dt)
            x[2] = x[0] + d0 * cw + v0 / W * sw
            x[3] = -d0 * W * sw + v0 * cw
            x[1] = 0.0
            if tb < 0.0:
                t = h
            else:
                t += tb
                gam = c * (x[0] - x[2])
                drive = kmot * u - gam / n
                mode = 1 if drive > 0 else -1
                events += 1
        else:
            tin = (kmot * u - Gc * mode) / n
            if t == 0.0:
                for i in range(4):
                    acc = Eh[i, 4] * tin
                    for j in range(4):
                        acc += Eh[i, j] * x[j]
                    xe[i] = acc
            else:
                _propagate(M, bvec, rem, tin, x, xe)
            if xe[1] * mode > 0.0 or not check or Gc == 0.0:
                # without Coulomb friction a velocity reversal changes nothing: no event
                x[:] = xe
                t = h
                continue
            # velocity reaches zero inside (0, rem]: safeguarded Newton on omega_m(s) = 0
            lo_s = 0.0
            hi_s = rem
            w_lo = x[1]
            w_hi = xe[1]
            if w_lo == 0.0:
                # starting from rest (a breakaway or reversal just now): the bracket's low end
                # must be where the velocity already has the mode's sign, a hair later
                eps = 1e-9 * rem
                _propagate(M, bvec, eps, tin, x, tmp)
                if tmp[1] * mode > 0.0:
                    lo_s = eps
                    w_lo = tmp[1]
            s_ = lo_s + (rem - lo_s) * w_lo / (w_lo - w_hi) if w_lo != w_hi else rem
            for _ in range(60):
                _propagate(M, bvec, s_, tin, x, tmp)
                w = tmp[1]
                acc_w = M[1, 0] * tmp[0] + M[1, 1] * tmp[1] + M[1, 2] * tmp[2] + bvec[1] * tin
                if w * mode > 0.0:
                    lo_s = s_
                else:
                    hi_s = s_
                if hi_s - lo_s <= 1e-15 * (1.0 + h):
                    break
                s_new = s_ - w / acc_w if acc_w != 0.0 else 0.5 * (lo_s + hi_s)
                if not (lo_s < s_new < hi_s):
                    s_new = 0.5 * (lo_s + hi_s)
                if abs(s_new - s_) <= 1e-16 * (1.0 + h):
                    s_ = s_new
                    break
                s_ = s_new
            s_ = min(max(s_, 0.0), rem)
            _propagate(M, bvec, s_, tin, x, tmp)
            x[:] = tmp
            x[1] = 0.0
            t += s_
            events += 1
            gam = c * (x[0] - x[2])
            drive = kmot * u - gam / n
            if abs(drive) <= Gc:
                mode = 0
            else:
                mode = 1 if drive > 0 else -1
            if s_ >= rem:
                t = h
    return mode


@njit(cache=True, error_model="numpy")
def plant_matrices(J, nu, c, m, L, n, kmot):
    """Continuous linear part x' = M x + b tau, tau = gear-side input torque [N m]."""
    M = np.zeros((4, 4))
    W2 = c / (m * L * L)
    M[0, 1] = 1.0
    M[1, 0] = -c / (n * n * J)
    M[1, 1] = -nu / J
    M[1, 2] = c / (n * n * J)
    M[2, 3] = 1.0
    M[3, 0] = W2
    M[3, 2] = -W2
    b = np.zeros(4)
    b[1] = 1.0 / J
    return M, b, W2


@njit(cache=True, nogil=True, error_model="numpy")
def run_loop(
    p, bo, ao, bi, ai, mv_from, mv_to, mv_start, mv_dur, noise, u_open, out
):
    """Simulate one run into out (N_SIGNALS, n). Returns True if it diverged.

    p: [J, nu, kmot, n, L, c, m, Gc, u_max, h, enc_res, w2_design, anti_windup, open_loop]
    bo, ao: outer discrete filter (length 2, ao[0] = 1); bi, ai: inner (length 3).
    """
    J, nu, kmot, n, L, c, m, Gc, umax, h, res, w2d = p[0], p[1], p[2], p[3], p[4], p[5], p[6], \
        p[7], p[8], p[9], p[10], p[11]
    anti_windup = p[12] != 0.0
    open_loop = p[13] != 0.0
    A = kmot / (n * J)
    B = nu / J
    M, bvec, W2 = plant_matrices(J, nu, c, m, L, n, kmot)
    Eh = np.empty((5, 5))
    _expm_aug(M, bvec, h, Eh)
    N = out.shape[1]
    x = np.zeros(4)
    mode = 0
    zo = 0.0
    z1 = 0.0
    z2 = 0.0
    r = np.empty(5)
    has_noise = noise.size == N
    diverged = False
    xe = np.empty(4)
    tmp = np.empty(4)
    W = math.sqrt(W2)
    cwh = math.cos(W * h)  # the stuck hub's tip rotation over one whole sample
    swh = math.sin(W * h)
    for k in range(N):
        t = k * h
        reference_at(t, mv_from, mv_to, mv_start, mv_dur, r)
        thm_ref = r[0] + r[2] / w2d
        thm_ref_d = r[1] + r[3] / w2d
        thm_ref_dd = r[2] + r[4] / w2d
        uc_ff = (thm_ref_dd + B * thm_ref_d) / A
        gam = c * (x[0] - x[2])
        # in floating point: an integer rounding would overflow for a tiny resolution
        thm_meas = x[0] if res <= 0.0 else np.floor(x[0] / res + 0.5) * res
        gam_meas = gam + noise[k] if has_noise else gam
        tht_hat = thm_meas - gam_meas / c
        e_o = r[0] - tht_hat
        yo = bo[0] * e_o + zo
        thmr = thm_ref + yo
        e_i = thmr - thm_meas
        v = bi[0] * e_i + z1
        u_raw = uc_ff + v + gam_meas / (kmot * n)
        if open_loop:
            u_raw = u_open[k]
        if not (math.isfinite(u_raw) and abs(x[0]) < DIVERGED_LIMIT and abs(x[2]) < DIVERGED_LIMIT):
            diverged = True
            out[:, k:] = np.nan
            for kk in range(k, N):
                out[S_T, kk] = kk * h
            break
        u = min(max(u_raw, -umax), umax)
        zo = bo[1] * e_o - ao[1] * yo
        # anti-windup (conditioning): the recursion sees the inner output actually applied,
        # so its integrator cannot run away while the voltage is clipped
        v_used = v + (u - u_raw) if anti_windup else v
        z1n = bi[1] * e_i - ai[1] * v_used + z2
        z2 = bi[2] * e_i - ai[2] * v_used
        z1 = z1n
        out[S_T, k] = t
        out[S_THETA_T_REF, k] = r[0]
        out[S_THETA_T, k] = x[2]
        out[S_THETA_M_REF, k] = thm_ref
        out[S_THETA_MR, k] = thmr
        out[S_THETA_M, k] = x[0]
        out[S_ERROR, k] = r[0] - x[2]
        out[S_U, k] = u
        out[S_GAMMA, k] = gam
        if k == N - 1:
            break
        # fast paths (no friction event in this sample); anything else goes to step_plant
        if mode != 0:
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
        mode = step_plant(x, mode, u, h, Eh, M, bvec, W2, c, kmot, n, Gc, xe, tmp)
    return diverged


@njit(cache=True, nogil=True, error_model="numpy")
def metrics_move(mv):
    """Index of the move the overshoot and settling time judge: the last one that moves (a
    trailing hold waypoint would leave nothing to settle)."""
    for i in range(mv.shape[0] - 1, -1, -1):
        if mv[i, 1] != mv[i, 0]:
            return i
    return mv.shape[0] - 1


@njit(cache=True, nogil=True, error_model="numpy")
def compute_metrics(out, move_from, move_to, move_start, umax, metrics):
    """SPEC 4 metrics of one run's signals into metrics (NaN where undefined)."""
    N = out.shape[1]
    n_ok = 0
    max_err = 0.0
    sq = 0.0
    peak_u = 0.0
    peak_g = 0.0
    nsat = 0
    for k in range(N):
        e = out[S_ERROR, k]
        if not math.isfinite(e):
            break
        n_ok += 1
        max_err = max(max_err, abs(e))
        sq += e * e
        au = abs(out[S_U, k])
        peak_u = max(peak_u, au)
        if au >= umax * (1.0 - 1e-12):
            nsat += 1
        peak_g = max(peak_g, abs(out[S_GAMMA, k]))
    metrics[:] = np.nan
    if n_ok == 0:
        return
    metrics[M_MAX_ABS_ERROR] = max_err
    metrics[M_RMS_ERROR] = math.sqrt(sq / n_ok)
    if n_ok == N:
        metrics[M_FINAL_ERROR] = abs(out[S_ERROR, N - 1])
    metrics[M_PEAK_VOLTAGE] = peak_u
    metrics[M_SATURATED] = nsat / n_ok
    metrics[M_PEAK_TORQUE] = peak_g
    move = move_to - move_from
    if move == 0.0:
        metrics[M_OVERSHOOT] = 0.0
        return
    sgn = 1.0 if move > 0 else -1.0
    exc = 0.0
    band = 0.02 * abs(move)
    last_out = -1
    k0 = -1
    for k in range(n_ok):
        if out[S_T, k] < move_start - 1e-12:
            continue
        if k0 < 0:
            k0 = k
        dev = out[S_THETA_T, k] - move_to
        exc = max(exc, sgn * dev)
        if abs(dev) > band:
            last_out = k
    if k0 < 0:  # the last move starts after the run ends: nothing to judge
        return
    metrics[M_OVERSHOOT] = max(0.0, exc) / abs(move) * 100.0
    if k0 >= 0 and n_ok == N and last_out < N - 1:
        if last_out < 0:
            metrics[M_SETTLING] = 0.0
        else:
            metrics[M_SETTLING] = out[S_T, last_out + 1] - move_start


@njit(cache=True, nogil=True, error_model="numpy")
def sampled_loop_matrix(p, bo, ao, bi, ai):
    """Closed-loop matrix of the linearised sampled-data loop (no friction or saturation,
    perfect sensors), true plant with the designed discrete controller: state
    [x (4), outer filter state, inner filter states (2)]."""
    J, nu, kmot, n, L, c, m, h = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[9]
    M, bvec, _ = plant_matrices(J, nu, c, m, L, n, kmot)
    E = np.empty((5, 5))
    _expm_aug(M, bvec, h, E)
    # every signal as a row vector over the closed-loop state s = [x0..x3, zo, z1, z2]
    e_o = np.zeros(7)
    e_o[2] = -1.0  # linearised theta_t_hat = theta_m - Gamma/c = theta_t
    yo = bo[0] * e_o
    yo[4] += 1.0
    e_i = yo.copy()
    e_i[0] -= 1.0
    v = bi[0] * e_i
    v[5] += 1.0
    u = v.copy()
    u[0] += c / (kmot * n)
    u[2] -= c / (kmot * n)
    F = np.zeros((7, 7))
    for i in range(4):
        F[i, :4] += E[i, :4]
        F[i, :] += E[i, 4] * (kmot / n) * u
    F[4, :] = bo[1] * e_o - ao[1] * yo
    F[5, :] = bi[1] * e_i - ai[1] * v
    F[5, 6] += 1.0
    F[6, :] = bi[2] * e_i - ai[2] * v
    return F


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(P, BO, AO, BI, AI, MV, NMV, NS, noise_std, seeds, keep, OUT, MET, FM, DIV):
    """Many runs in parallel. MV: (runs, max_moves, 4) [from, to, start, duration]; NS: samples
    per run; OUT: (runs or 1, N_SIGNALS, max samples) when keep else scratch per run; FM gets
    each run's sampled closed-loop matrix (its eigenvalues are taken by numpy, batched)."""
    R = P.shape[0]
    nmax = OUT.shape[2] if keep else int(np.max(NS))
    for i in prange(R):
        ns = NS[i]
        out = OUT[i, :, :ns] if keep else np.empty((N_SIGNALS, ns))
        nm = NMV[i]
        mv = MV[i, :nm, :]
        noise = noise_sequence(seeds[i], ns, noise_std[i])
        DIV[i] = run_loop(P[i], BO[i], AO[i], BI[i], AI[i], mv[:, 0].copy(), mv[:, 1].copy(),
                          mv[:, 2].copy(), mv[:, 3].copy(), noise, np.empty(0), out)
        met = np.empty(N_METRICS)
        j = metrics_move(mv)
        compute_metrics(out, mv[j, 0], mv[j, 1], mv[j, 2], P[i, 8], met)
        MET[i, :] = met
        FM[i] = sampled_loop_matrix(P[i], BO[i], AO[i], BI[i], AI[i])
    return nmax
