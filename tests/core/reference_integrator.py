"""An independent fine integrator of the plant (scipy solve_ivp with event location), fed the
same ZOH voltages as the simulator: the accuracy reference of the tests."""

import numpy as np
from scipy.integrate import solve_ivp

from flexarm_core import PlantParams


def integrate(plant: PlantParams, u: np.ndarray, Ts: float) -> np.ndarray:
    J, nu, k, n = plant.motor_inertia, plant.viscous_friction, plant.motor_constant, plant.gear_ratio
    c, Gc = plant.stiffness, plant.coulomb_friction
    w2 = plant.omega0**2
    y = np.zeros(4)
    mode = 0
    out = np.empty((u.size, 4))
    opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}

    def drive(yy, uk):
        return k * uk - c * (yy[0] - yy[2]) / n

    for i, uk in enumerate(u):
        out[i] = y
        if i == u.size - 1:
            break
        t, t_end = 0.0, Ts
        for _ in range(50):
            if t >= t_end - 1e-15:
                break
            if mode == 0:
                d = drive(y, uk)
                if abs(d) > Gc:
                    mode = int(np.sign(d))
                    continue

                def stuck(_t, yy):
                    return [0.0, 0.0, yy[3], w2 * (yy[0] - yy[2])]

                def up(_t, yy, uk=uk):
                    return drive(yy, uk) - Gc

                def down(_t, yy, uk=uk):
                    return drive(yy, uk) + Gc

                up.terminal = down.terminal = True
                up.direction, down.direction = 1, -1
                sol = solve_ivp(stuck, (t, t_end), y, events=(up, down), **opts)
            else:
                f = mode

                def moving(_t, yy, uk=uk, f=f):
                    gam = c * (yy[0] - yy[2])
                    acc = (k / n * uk - Gc / n * f - nu * yy[1] - gam / n**2) / J
                    return [yy[1], acc, yy[3], w2 * (yy[0] - yy[2])]

                def stop(_t, yy):
                    return yy[1]

                stop.terminal = Gc > 0
                stop.direction = -f
                sol = solve_ivp(moving, (t, t_end), y, events=(stop,), **opts)
            y = sol.y[:, -1].copy()
            t = sol.t[-1]
            if sol.status == 1:  # an event ended the segment
                if mode == 0:
                    mode = int(np.sign(drive(y, uk)))
                else:
                    y[1] = 0.0
                    d = drive(y, uk)
                    mode = 0 if abs(d) <= Gc else int(np.sign(d))
    return out
