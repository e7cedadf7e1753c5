"""An independent fine integrator of the hub + N modes plant with stick-slip friction and loads
(scipy solve_ivp, DOP853, event location), written from the Lagrange equations of beam.py
(mass, stiffness, damping matrices), fed the simulator's ZOH voltages."""

import itertools

import numpy as np
from scipy.integrate import solve_ivp

from flexarm_core import PlantParams
from flexarm_core.beam import modal_beam


def integrate_modal(plant: PlantParams, u: np.ndarray, Ts: float, loads=()) -> np.ndarray:
    """States [theta, q.., theta', q'..] at the samples. loads: (kind, start, stop, value) with
    kind 'tip' or 'hub' torques (no impulses)."""
    b = modal_beam(plant)
    Mm, K = b.mass_matrix(), b.stiffness_matrix()
    D = b.damping_matrix(plant.viscous_friction * plant.gear_ratio**2)
    ftip = b.tip_force_vector()
    Mi = np.linalg.inv(Mm)
    nq = Mm.shape[0]
    kn = plant.motor_constant * plant.gear_ratio
    nGc = plant.gear_ratio * plant.coulomb_friction
    Kq, Dq, Mq = K[1:, 1:], D[1:, 1:], Mm[1:, 1:]
    Mqi = np.linalg.inv(Mq)
    h = Mm[0, 1:]
    opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-15}

    def load_at(t):
        th = tt = 0.0
        for kind, start, stop, value in loads:
            if start <= t < stop:
                if kind == "hub":
                    th += value
                else:
                    tt += value
        return th, tt

    def friction_needed(y, uk, th, tt):
        # with the hub held: sum h_i q_i'' = kn u + th + tt - n Gc f
        qdd = Mqi @ (ftip[1:] * tt - Kq @ y[1:nq] - Dq @ y[nq + 1:])
        return kn * uk + th + tt - h @ qdd

    edges = sorted({e for _, s, st, _ in loads for e in (s, st) if np.isfinite(e)})
    y = np.zeros(2 * nq)
    mode = 0
    out = np.empty((u.size, 2 * nq))
    for i, uk in enumerate(u):
        out[i] = y
        if i == u.size - 1:
            break
        t0, t1 = i * Ts, (i + 1) * Ts
        cuts = [t0, *[e for e in edges if t0 < e < t1], t1]
        for a, bnd in itertools.pairwise(cuts):
            th, tt = load_at(0.5 * (a + bnd))
            t = a
            for _ in range(60):
                if t >= bnd - 1e-15:
                    break
                if mode == 0:
                    d = friction_needed(y, uk, th, tt)
                    if abs(d) > nGc:
                        mode = int(np.sign(d))
                        continue

                    def stuck(_t, yy, tt=tt):
                        acc = Mqi @ (ftip[1:] * tt - Kq @ yy[1:nq] - Dq @ yy[nq + 1:])
                        return np.concatenate([[0.0], yy[nq + 1:], [0.0], acc])

                    def up(_t, yy, uk=uk, th=th, tt=tt):
                        return friction_needed(yy, uk, th, tt) - nGc

                    def down(_t, yy, uk=uk, th=th, tt=tt):
                        return friction_needed(yy, uk, th, tt) + nGc

                    up.terminal = down.terminal = True
                    up.direction, down.direction = 1, -1
                    sol = solve_ivp(stuck, (t, bnd), y, events=(up, down), **opts)
                else:
                    f = mode

                    def moving(_t, yy, uk=uk, f=f, th=th, tt=tt):
                        Q = ftip * tt - K @ yy[:nq] - D @ yy[nq:]
                        Q[0] += kn * uk - nGc * f + th
                        return np.concatenate([yy[nq:], Mi @ Q])

                    def stop(_t, yy):
                        return yy[nq]

                    stop.terminal = nGc > 0
                    stop.direction = -f
                    sol = solve_ivp(moving, (t, bnd), y, events=(stop,), **opts)
                y = sol.y[:, -1].copy()
                t = sol.t[-1]
                if sol.status == 1:
                    if mode == 0:
                        mode = int(np.sign(friction_needed(y, uk, th, tt)))
                    else:
                        y[nq] = 0.0
                        d = friction_needed(y, uk, th, tt)
                        mode = 0 if abs(d) <= nGc else int(np.sign(d))
    return out
