"""The compiled multi-mode plant (SPEC 8): hub + N flexible modes, stick-slip, loads.

State X = [theta, q_1..q_N, theta', q_1'..q_N'] (nx = 2 (N + 1)), the equations of `beam.py`
written as X' = A X + b_hub tau + b_tip T with tau = k n u - n Gc f + tau_hub the generalised
hub force and T the tip torque. Between events and load edges the inputs are constant, so the
plant is propagated exactly: by the precomputed augmented exponential over a sample's
sub-steps (each short against the fastest mode, so that a hub-velocity reversal cannot hide
inside one: at most SUBSTEP_RAD of the fastest mode's phase), or by the solution's Taylor
series in steps of at most 1 / |lambda|_max. Samples without a load edge or a friction event
take `fast_sample`.

Stick-slip, generalised from the one-mode kernel:
- stuck hub: the modes ring about the clamped hub as independent damped oscillators (closed
  form); the friction holds while the shaft-side drive
  |k n u + tau_hub + T + sum_i h_i (2 zeta w_i e_i' + w_i^2 e_i)| <= n Gc
  (e_i the mode's offset from its static deflection under T); the breakaway is the first
  exit of that band on the exact solution, found by safe Lipschitz steps (the drive's
  derivative is bounded by its modes' envelopes) with a Newton bracket and bisection;
- moving hub: a velocity zero crossing is bracketed on the sub-step grid and located by
  safeguarded Newton on the exact solution; then the hub sticks or reverses.
At most MAX_EVENTS_PER_SAMPLE events per sample (then the sample ends without more checks).
A tip impulse jumps the generalised velocities by M^-1 [1, phi(L)/L] P; Coulomb friction is
finite, so it cannot hold the hub against it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .kernel_slots import (
    D_AI1,
    D_AI2,
    D_AO1,
    D_BI0,
    D_BI1,
    D_BI2,
    D_BO0,
    D_BO1,
    P_C,
    P_KMOT,
    P_N,
    W_EVENTS,
    W_NEWTON,
    W_PROPAGATIONS,
)

__all__ = ["MAX_EVENTS_PER_SAMPLE", "expm_aug", "fast_sample", "loop_matrices_modal", "step_sample",
           "unpack"]

MAX_EVENTS_PER_SAMPLE = 16
MAX_SUBSTEPS = 64  # hub-reversal grid per sample: bounds the work for very stiff high modes
# a sub-step spans at most this phase [rad] of the fastest mode (a third of its period): the
# hub velocity, dominated by the slow motion of the heavy hub, cannot dip to zero and back
# unseen inside one
SUBSTEP_RAD = 2.0
# md columns: per-mode data for the stuck hub
(MD_W, MD_SIG, MD_WD, MD_H, MD_FTIP, MD_DEC, MD_COS, MD_SIN) = range(8)
N_MD = 8
# dist columns (disturbances_array): kind code, start, stop, value
TIP_TORQUE, HUB_TORQUE, TIP_IMPULSE = 0, 1, 2


@njit(cache=True, error_model="numpy")
def expm_aug(A, B, tau):
    """expm([[A, B], [0, 0]] tau) by scaling and squaring of a Taylor series."""
    nx = A.shape[0]
    ni = B.shape[1]
    m = nx + ni
    Z = np.zeros((m, m))
    Z[:nx, :nx] = A * tau
    Z[:nx, nx:] = B * tau
    norm = 0.0
    for i in range(m):
        r = 0.0
        for j in range(m):
            r += abs(Z[i, j])
        norm = max(norm, r)
    s = 0
    if norm > 0.25:
        s = int(math.ceil(math.log2(norm / 0.25)))
    Z /= 2.0**s
    E = np.eye(m)
    term = np.eye(m)
    for n in range(1, 40):
        term = term @ Z / n
        E += term
        if np.max(np.abs(term)) < 1e-18:
            break
    for _ in range(s):
        E = E @ E
    return E


@njit(cache=True, error_model="numpy")
def _apply(E, X, tin, ttip, out):
    nx = X.size
    for i in range(nx):
        acc = E[i, nx] * tin + E[i, nx + 1] * ttip
        for j in range(nx):
            acc += E[i, j] * X[j]
        out[i] = acc


@njit(cache=True, error_model="numpy")
def _taylor(A, Bc, X, tin, ttip, s, wmax, out, t1, t2):
    """out = exact state after s from X with constant inputs: the solution's Taylor series in
    steps of at most 1 / wmax (each converging in ~20 terms)."""
    nx = X.size
    nst = max(1, int(math.ceil(s * wmax)))
    ds = s / nst
    for i in range(nx):
        out[i] = X[i]
    for _ in range(nst):
        for i in range(nx):
            t1[i] = out[i]
        scale = 1e-300
        for i in range(nx):
            scale += abs(t1[i])
        for j in range(60):
            f = ds / (j + 1)
            small = 0.0
            for i in range(nx):
                acc = 0.0
                for jj in range(nx):
                    acc += A[i, jj] * t1[jj]
                if j == 0:
                    acc += Bc[i, 0] * tin + Bc[i, 1] * ttip
                t2[i] = f * acc
                small += abs(t2[i])
            for i in range(nx):
                t1[i] = t2[i]
                out[i] += t2[i]
            if j == 0:
                scale += small
            elif j > 2 and small < 1e-18 * scale:
                break


@njit(cache=True, error_model="numpy")
def _drive(X, nq, kn, u, th, tt, tipcoef, md):
    """Shaft-side torque the friction must hold with the hub at rest (gear output) [N m]."""
    d = kn * u + th + tt * tipcoef
    for i in range(nq - 1):
        w = md[i, MD_W]
        d += md[i, MD_H] * (2.0 * md[i, MD_SIG] * X[nq + 1 + i] + w * w * X[1 + i])
    return d


@njit(cache=True, error_model="numpy")
def _stuck_eval(e0, v0, md, t, e, v):
    """Offsets e_i(t) and velocities e_i'(t) of the clamped modes (free damped oscillators)."""
    for i in range(e0.size):
        w, sg, wd = md[i, MD_W], md[i, MD_SIG], md[i, MD_WD]
        dec = math.exp(-sg * t)
        c = math.cos(wd * t)
        s = math.sin(wd * t)
        e[i] = dec * (e0[i] * c + (v0[i] + sg * e0[i]) / wd * s)
        v[i] = dec * (v0[i] * c - (w * w * e0[i] + sg * v0[i]) / wd * s)


@njit(cache=True, error_model="numpy")
def _band_gap(e, v, md, const, nGc):
    """G = n Gc - |drive| and dG/dt for the stuck hub, from the mode offsets e and velocities v."""
    d = const
    dd = 0.0
    for i in range(e.size):
        w, sg, h = md[i, MD_W], md[i, MD_SIG], md[i, MD_H]
        acc = -2.0 * sg * v[i] - w * w * e[i]
        d += h * (2.0 * sg * v[i] + w * w * e[i])
        dd += h * (2.0 * sg * acc + w * w * v[i])
    sgn = 1.0 if d >= 0.0 else -1.0
    return nGc - abs(d), -sgn * dd


@njit(cache=True, error_model="numpy")
def _first_breakaway(e0, v0, md, const, nGc, tmax, e, v, work):
    """First t in (0, tmax] where the stuck hub's drive leaves [-n Gc, n Gc], or -1."""
    # envelopes of each mode's drive g_i and of its derivative: bounds for all t >= 0
    R = 0.0
    D = 0.0
    for i in range(e0.size):
        w, sg, wd, h = md[i, MD_W], md[i, MD_SIG], md[i, MD_WD], md[i, MD_H]
        a0 = -2.0 * sg * v0[i] - w * w * e0[i]  # e''(0)
        a1 = -2.0 * sg * a0 - w * w * v0[i]  # e'''(0)
        g = h * (2.0 * sg * v0[i] + w * w * e0[i])
        gd = h * (2.0 * sg * a0 + w * w * v0[i])
        gdd = h * (2.0 * sg * a1 + w * w * a0)
        R += math.hypot(g, (gd + sg * g) / wd)
        D += math.hypot(gd, (gdd + sg * gd) / wd)
    if abs(const) + R <= nGc:
        return -1.0  # the ringing cannot reach the breakaway level
    if D <= 0.0:
        return -1.0
    t = 0.0
    for _ in range(400):
        work[W_NEWTON] += 1
        _stuck_eval(e0, v0, md, t, e, v)
        G, Gd = _band_gap(e, v, md, const, nGc)
        if G <= 0.0:
            return t
        safe = G / D
        if t + safe >= tmax:
            return -1.0
        if Gd < 0.0:  # Newton from the safe side: bracket the crossing if it lands beyond it
            tn = min(t - G / Gd, tmax)
            _stuck_eval(e0, v0, md, tn, e, v)
            Gn, _ = _band_gap(e, v, md, const, nGc)
            if Gn <= 0.0:
                lo = t + safe
                hi = tn
                if lo >= hi:
                    lo = t
                for _ in range(200):
                    mid = 0.5 * (lo + hi)
                    if mid <= lo or mid >= hi or hi - lo <= 1e-15 * (1.0 + tmax):
                        break
                    work[W_NEWTON] += 1
                    _stuck_eval(e0, v0, md, mid, e, v)
                    Gm, _ = _band_gap(e, v, md, const, nGc)
                    if Gm > 0.0:
                        lo = mid
                    else:
                        hi = mid
                return hi
        t += safe
        if safe <= 1e-15 * (1.0 + tmax):
            return t
    return -1.0


@njit(cache=True, error_model="numpy")
def _stuck_propagate(X, nq, md, tt, dt, full, e0, v0, e, v):
    """Clamped-hub propagation of the modes over dt (full: dt is one whole sample, use the
    precomputed trigonometry)."""
    nm = nq - 1
    for i in range(nm):
        qss = md[i, MD_FTIP] * tt / (md[i, MD_W] ** 2)
        e0[i] = X[1 + i] - qss
        v0[i] = X[nq + 1 + i]
    if full:
        for i in range(nm):
            w, sg, wd = md[i, MD_W], md[i, MD_SIG], md[i, MD_WD]
            dec, c, s = md[i, MD_DEC], md[i, MD_COS], md[i, MD_SIN]
            e[i] = dec * (e0[i] * c + (v0[i] + sg * e0[i]) / wd * s)
            v[i] = dec * (v0[i] * c - (w * w * e0[i] + sg * v0[i]) / wd * s)
    else:
        _stuck_eval(e0, v0, md, dt, e, v)
    for i in range(nm):
        X[1 + i] = e[i] + md[i, MD_FTIP] * tt / (md[i, MD_W] ** 2)
        X[nq + 1 + i] = v[i]
    X[nq] = 0.0


@njit(cache=True, error_model="numpy")
def _advance(X, mode, u, th, tt, tau, full, A, Bc, Esub, hs, nsub, wmax, md, kn, nGc, tipcoef,
             W, work):
    """Advance the plant by tau with the voltage u and the loads th (hub), tt (tip) held;
    full: tau is a whole sample (the precomputed sub-step exponential applies). Returns the
    new mode (0 stuck, +-1 moving with that velocity sign). W: work rows (8, nx); the work done
    is added to work[W_EVENTS], work[W_NEWTON], work[W_PROPAGATIONS] (the budget)."""
    nx = X.size
    nq = nx // 2
    nm = nq - 1
    xe = W[0]
    xs = W[1]
    t1 = W[2]
    t2 = W[3]
    e0 = W[4, :nm]
    v0 = W[5, :nm]
    e = W[6, :nm]
    v = W[7, :nm]
    t = 0.0
    events = 0
    while t < tau:
        rem = tau - t
        check = events < MAX_EVENTS_PER_SAMPLE
        if mode == 0:
            drv = _drive(X, nq, kn, u, th, tt, tipcoef, md)
            if check and abs(drv) > nGc:
                mode = 1 if drv > 0 else -1
                events += 1
                work[W_EVENTS] += 1
                continue
            tb = -1.0
            if check:
                for i in range(nm):
                    qss = md[i, MD_FTIP] * tt / (md[i, MD_W] ** 2)
                    e0[i] = X[1 + i] - qss
                    v0[i] = X[nq + 1 + i]
                tb = _first_breakaway(e0, v0, md, kn * u + th + tt, nGc, rem, e, v, work)
            if tb < 0.0:
                _stuck_propagate(X, nq, md, tt, rem, full and t == 0.0, e0, v0, e, v)
                t = tau
            else:
                _stuck_propagate(X, nq, md, tt, tb, False, e0, v0, e, v)
                t += tb
                drv = _drive(X, nq, kn, u, th, tt, tipcoef, md)
                mode = 1 if drv > 0 else -1
                events += 1
                work[W_EVENTS] += 1
            continue
        tin = kn * u - nGc * mode + th
        detect = check and nGc > 0.0
        # sub-steps: the whole sample's grid when we start at its beginning, else equal
        # pieces of the remainder no longer than it
        on_grid = full and t == 0.0
        if on_grid:
            ns = nsub
            ds = hs
        else:
            ns = max(1, int(math.ceil(rem / hs - 1e-9)))
            ns = min(ns, MAX_SUBSTEPS)
            ds = rem / ns
        crossed = False
        for _j in range(ns):
            if on_grid:
                _apply(Esub, X, tin, tt, xe)
            else:
                _taylor(A, Bc, X, tin, tt, ds, wmax, xe, t1, t2)
                work[W_PROPAGATIONS] += 1
            if detect and not (xe[nq] * mode > 0.0):
                crossed = True
                break
            for i in range(nx):
                X[i] = xe[i]
            t += ds
        if not crossed:
            t = tau
            continue
        # hub velocity reaches zero inside this sub-step: safeguarded Newton on omega(s) = 0
        for i in range(nx):
            xs[i] = X[i]
        lo_s = 0.0
        hi_s = ds
        w_lo = X[nq]
        w_hi = xe[nq]
        if w_lo == 0.0:  # starting from rest: the bracket's low end a hair later
            eps = 1e-9 * ds
            _taylor(A, Bc, xs, tin, tt, eps, wmax, xe, t1, t2)
            if xe[nq] * mode > 0.0:
                lo_s = eps
                w_lo = xe[nq]
        s_ = lo_s + (ds - lo_s) * w_lo / (w_lo - w_hi) if w_lo != w_hi else ds
        for _ in range(60):
            _taylor(A, Bc, xs, tin, tt, s_, wmax, xe, t1, t2)
            work[W_NEWTON] += 1
            w = xe[nq]
            acc_w = Bc[nq, 0] * tin + Bc[nq, 1] * tt
            for jj in range(nx):
                acc_w += A[nq, jj] * xe[jj]
            if w * mode > 0.0:
                lo_s = s_
            else:
                hi_s = s_
            if hi_s - lo_s <= 1e-15 * (1.0 + tau):
                break
            s_new = s_ - w / acc_w if acc_w != 0.0 else 0.5 * (lo_s + hi_s)
            if not (lo_s < s_new < hi_s):
                s_new = 0.5 * (lo_s + hi_s)
            if abs(s_new - s_) <= 1e-16 * (1.0 + tau):
                s_ = s_new
                break
            s_ = s_new
        s_ = min(max(s_, 0.0), ds)
        _taylor(A, Bc, xs, tin, tt, s_, wmax, xe, t1, t2)
        for i in range(nx):
            X[i] = xe[i]
        X[nq] = 0.0
        t += s_
        events += 1
        work[W_EVENTS] += 1
        full = False  # the rest of the sample is off the precomputed grid
        drv = _drive(X, nq, kn, u, th, tt, tipcoef, md)
        if abs(drv) <= nGc:
            mode = 0
        else:
            mode = 1 if drv > 0 else -1
    return mode


@njit(cache=True, error_model="numpy")
def _loads(dist, tm):
    """Hub and tip load torques [N m] active at time tm."""
    th = 0.0
    tt = 0.0
    for i in range(dist.shape[0]):
        k = int(dist[i, 0])
        if k == TIP_IMPULSE:
            continue
        if dist[i, 1] <= tm < dist[i, 2]:
            if k == HUB_TORQUE:
                th += dist[i, 3]
            else:
                tt += dist[i, 3]
    return th, tt


@njit(cache=True, error_model="numpy")
def _impulse(X, mode, jimp, value):
    for i in range(X.size):
        X[i] += jimp[i] * value
    w = X[X.size // 2]
    if w != 0.0:
        return 1 if w > 0 else -1
    return mode


@njit(cache=True, error_model="numpy")
def fast_sample(X, mode, u, Esub, nsub, kn, nGc, md, B1, B2, ev):
    """The common sample, with no load and no friction event: the moving hub keeps its
    velocity's sign on every sub-step, or the stuck hub's ringing cannot reach the breakaway
    level (the envelope bound). Returns True when it advanced X by the whole sample; False
    leaves X untouched for `step_sample`. B1, B2: work vectors (nx); ev: (4, N)."""
    nx = X.size
    nq = nx // 2
    nm = nq - 1
    if mode != 0:
        tin = kn * u - nGc * mode
        src = X
        for j in range(nsub):
            dst = B1 if j % 2 == 0 else B2
            _apply(Esub, src, tin, 0.0, dst)
            if nGc > 0.0 and not (dst[nq] * mode > 0.0):
                return False
            src = dst
        for i in range(nx):
            X[i] = src[i]
        return True
    # stuck: |k n u + sum_i g_i(t)| <= n Gc for all t >= 0 when |k n u| + sum_i |g_i|env <= n Gc
    R = 0.0
    for i in range(nm):
        w, sg, wd, h = md[i, MD_W], md[i, MD_SIG], md[i, MD_WD], md[i, MD_H]
        e0 = X[1 + i]
        v0 = X[nq + 1 + i]
        a0 = -2.0 * sg * v0 - w * w * e0
        g = h * (2.0 * sg * v0 + w * w * e0)
        gd = h * (2.0 * sg * a0 + w * w * v0)
        R += math.hypot(g, (gd + sg * g) / wd)
    if abs(kn * u) + R > nGc:
        return False
    for i in range(nm):
        w, sg, wd = md[i, MD_W], md[i, MD_SIG], md[i, MD_WD]
        dec, c, s = md[i, MD_DEC], md[i, MD_COS], md[i, MD_SIN]
        e0 = X[1 + i]
        v0 = X[nq + 1 + i]
        X[1 + i] = dec * (e0 * c + (v0 + sg * e0) / wd * s)
        X[nq + 1 + i] = dec * (v0 * c - (w * w * e0 + sg * v0) / wd * s)
    X[nq] = 0.0
    return True


@njit(cache=True, error_model="numpy")
def tip_coefficient(md):
    """1 - sum_i h_i phi_i(L) / (L m_i): the share of a tip torque the stuck hub's friction
    must hold directly (the rest reaches it through the modes)."""
    tc = 1.0
    for i in range(md.shape[0]):
        tc -= md[i, MD_H] * md[i, MD_FTIP]
    return tc


@njit(cache=True, error_model="numpy")
def step_sample(X, mode, u, tk, h, dist, A, Bc, Esub, hs, nsub, wmax, md, kn, nGc, tipcoef, jimp,
                W, brk, work):
    """One sample [tk, tk + h] with u held: split at the loads' edges, impulses applied where
    they fall (an impulse belongs to the sample whose [tk - eps, tk + h - eps) holds it)."""
    eps = 1e-9 * h
    nb = 0
    for i in range(dist.shape[0]):
        k = int(dist[i, 0])
        for c in range(1, 2 if k == TIP_IMPULSE else 3):
            o = dist[i, c] - tk
            if eps < o <= h - eps:
                brk[nb] = o
                nb += 1
    # insertion sort of the (few) breakpoints
    for i in range(1, nb):
        key = brk[i]
        j = i - 1
        while j >= 0 and brk[j] > key:
            brk[j + 1] = brk[j]
            j -= 1
        brk[j + 1] = key
    brk[nb] = h
    a = 0.0
    for b_i in range(nb + 1):
        b = brk[b_i]
        if b - a <= eps and b_i < nb:
            continue
        for i in range(dist.shape[0]):  # impulses at this segment's start
            if int(dist[i, 0]) == TIP_IMPULSE:
                o = dist[i, 1] - tk
                if (a == 0.0 and -eps < o <= eps) or (a > 0.0 and abs(o - a) <= eps):
                    mode = _impulse(X, mode, jimp, dist[i, 3])
        th, tt = _loads(dist, tk + 0.5 * (a + b))
        mode = _advance(X, mode, u, th, tt, b - a, nb == 0, A, Bc, Esub, hs, nsub, wmax, md, kn,
                        nGc, tipcoef, W, work)
        a = b
    return mode


@njit(cache=True, nogil=True, error_model="numpy")
def unpack(MP):
    """Views of the flat modal-plant vector built by `modal_plant.ModalPlant.flat`:
    (nx, nsub, hs, wmax, A, Bc, Esub, Eh, md, jimp, ytht, ygam); nx = 0 for an empty MP."""
    if MP.size == 0:
        z2 = np.zeros((0, 0))
        z1 = np.zeros(0)
        return 0, 1, 1.0, 0.0, z2, np.zeros((0, 2)), z2, z2, np.zeros((0, N_MD)), z1, z1, z1
    nx = int(MP[0])
    nsub = int(MP[1])
    hs = MP[2]
    wmax = MP[3]
    na = nx + 2
    nm = nx // 2 - 1
    o = 4
    A = MP[o:o + nx * nx].copy().reshape((nx, nx))
    o += nx * nx
    Bc = MP[o:o + 2 * nx].copy().reshape((nx, 2))
    o += 2 * nx
    Esub = MP[o:o + na * na].copy().reshape((na, na))
    o += na * na
    Eh = MP[o:o + na * na].copy().reshape((na, na))
    o += na * na
    md = MP[o:o + nm * N_MD].copy().reshape((nm, N_MD))
    o += nm * N_MD
    jimp = MP[o:o + nx].copy()
    o += nx
    ytht = MP[o:o + nx].copy()
    o += nx
    ygam = MP[o:o + nx].copy()
    return nx, nsub, hs, wmax, A, Bc, Esub, Eh, md, jimp, ytht, ygam


@njit(cache=True, nogil=True, error_model="numpy")
def loop_matrices_modal(P, d, MP):
    """`kernel_loop.loop_matrices` for the modal plant: s_{k+1} = Phi s_k + Gam u_applied_k,
    u_computed_k = K . s_k, state s = [X (nx), outer filter state, inner filter states (2)],
    no friction or saturation, perfect sensors, references zero. The controller's tip
    estimate theta_m - Gamma/c is not theta_t here: the spillover of the higher modes shows."""
    kmot, n, c = P[P_KMOT], P[P_N], P[P_C]
    nx, _, _, _, _, _, _, Eh, _, _, _, ygam = unpack(MP)
    m = nx + 3
    e_o = np.zeros(m)
    e_o[0] = -1.0
    for i in range(nx):
        e_o[i] += ygam[i] / c
    yo = d[D_BO0] * e_o
    yo[nx] += 1.0
    e_i = yo.copy()
    e_i[0] -= 1.0
    v = d[D_BI0] * e_i
    v[nx + 1] += 1.0
    K = v.copy()
    for i in range(nx):
        K[i] += ygam[i] / (kmot * n)  # the torque compensation Gamma / (k n)
    Phi = np.zeros((m, m))
    Gam = np.zeros(m)
    for i in range(nx):
        Phi[i, :nx] = Eh[i, :nx]
        Gam[i] = Eh[i, nx] * (kmot * n)
    Phi[nx, :] = d[D_BO1] * e_o - d[D_AO1] * yo
    Phi[nx + 1, :] = d[D_BI1] * e_i - d[D_AI1] * v
    Phi[nx + 1, nx + 2] += 1.0
    Phi[nx + 2, :] = d[D_BI2] * e_i - d[D_AI2] * v
    return Phi, Gam, K
