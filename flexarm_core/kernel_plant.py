"""The true plant inside the compiled loop: exact propagation with stick-slip friction.

Between friction events the plant is linear with a constant input (ZOH), so it is propagated
exactly with the matrix exponential of the augmented system; velocity zero crossings are
located by safeguarded Newton on that exact solution, and the stuck hub's breakaway instant
analytically (the tip is then a harmonic oscillator), so friction events cost no accuracy and
there is no chattering.

State x = [theta_m, omega_m, theta_t, omega_t] at the gear output. Another plant model adds
its own matrices function and step function here and a branch where `kernel_loop.run_one`
advances the plant (see that module's docstring).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _kernel_cache  # noqa: F401  (before any @njit(cache=True))
from .kernel_slots import MAX_EVENTS_PER_SAMPLE, W_EVENTS, W_NEWTON, W_PROPAGATIONS


@njit(cache=True, error_model="numpy")
def _expm_aug(M, b, tau, E):
    """E = expm([[M, b], [0, 0]] * tau), 5x5, by scaling and squaring of a Taylor series.

    Returns its cost in work units (one unit ~ one 4x4 matrix-vector product; a 5x5 matrix
    product counts 5)."""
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
    terms = 0
    for n in range(1, 30):
        term = term @ A / n
        E += term
        terms = n
        if np.max(np.abs(term)) < 1e-18:
            break
    for _ in range(s):
        E[:, :] = E @ E
    return 5 * (terms + s)


@njit(cache=True, error_model="numpy")
def _propagate(M, b, tau, tin, x, out):
    """out = state after tau seconds from x under constant input torque tin (no event).

    Short steps (||M|| tau <= 4, the usual case) sum the solution's Taylor series, which needs
    no matrices and no allocation; longer ones take the augmented matrix exponential.
    Returns the cost in work units (see `_expm_aug`): the Taylor terms summed.
    """
    norm = 0.0
    for i in range(4):
        rsum = 0.0
        for j in range(4):
            rsum += abs(M[i, j])
        norm = max(norm, rsum)
    if norm * tau > 4.0:
        E = np.empty((5, 5))
        cost = _expm_aug(M, b, tau, E)
        for i in range(4):
            acc = E[i, 4] * tin
            for j in range(4):
                acc += E[i, j] * x[j]
            out[i] = acc
        return cost + 1
    # term_1 = tau (M x + b tin), term_{j+1} = tau / (j + 1) M term_j
    t0 = x[0]
    t1 = x[1]
    t2 = x[2]
    t3 = x[3]
    o0, o1, o2, o3 = t0, t1, t2, t3
    scale = 1e-300 + abs(t0) + abs(t1) + abs(t2) + abs(t3)
    terms = 0
    for j in range(60):
        terms = j + 1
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
    return terms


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
def step_plant(x, mode, u, h, Eh, M, bvec, W2, c, kmot, n, Gc, xe, tmp, work):
    """Advance the plant over one sample of length h with voltage u held; returns the new mode.

    mode: 0 hub stuck, +1 / -1 moving with that velocity sign. Eh is the precomputed
    augmented exponential for a whole sample; xe, tmp are work vectors of length 4. The work
    done is added to work[W_EVENTS] (one unit per friction event), work[W_NEWTON] and
    work[W_PROPAGATIONS] (the cost of the propagations inside the velocity-zero searches and
    of the other partial-sample ones, see `_propagate`): what the work budget counts.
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
                work[W_EVENTS] += 1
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
                work[W_EVENTS] += 1
        else:
            tin = (kmot * u - Gc * mode) / n
            if t == 0.0:
                for i in range(4):
                    acc = Eh[i, 4] * tin
                    for j in range(4):
                        acc += Eh[i, j] * x[j]
                    xe[i] = acc
            else:
                work[W_PROPAGATIONS] += _propagate(M, bvec, rem, tin, x, xe)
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
                work[W_PROPAGATIONS] += _propagate(M, bvec, eps, tin, x, tmp)
                if tmp[1] * mode > 0.0:
                    lo_s = eps
                    w_lo = tmp[1]
            s_ = lo_s + (rem - lo_s) * w_lo / (w_lo - w_hi) if w_lo != w_hi else rem
            for _ in range(60):
                work[W_NEWTON] += _propagate(M, bvec, s_, tin, x, tmp)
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
            work[W_PROPAGATIONS] += _propagate(M, bvec, s_, tin, x, tmp)
            x[:] = tmp
            x[1] = 0.0
            t += s_
            events += 1
            work[W_EVENTS] += 1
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
