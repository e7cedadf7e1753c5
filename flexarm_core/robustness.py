"""The real loop's robustness: the sampled-data loop broken at the actuator (SPEC 7).

Inject v at the actuator so that u = v + H(z) u, where H is everything from the applied
voltage back to the voltage the controller computes: the ZOH-sampled true plant (no friction,
no saturation), the sensors' linear part, the tip estimate theta_t_hat = theta_m - Gamma/c,
both discrete controllers and the compensation Gamma/(k n), references zero, and the optional
one-sample computation delay. The open loop is L = -H. Every margin here is read on the unit
circle up to the Nyquist frequency, from the closed-form frequency response of the blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernel as _kernel
from . import kernel_plant as _plant
from .design import design_gpi
from .frequency import LoopMargins, loop_margins
from .scenario import Scenario

K: Any = _kernel  # numba dispatchers, untyped for mypy
_PLANT: Any = _plant

__all__ = [
    "ActuatorLoop",
    "actuator_loop",
    "actuator_margins",
    "computation_delay",
]


def computation_delay(scenario: Scenario) -> int:
    """Samples between computing u_k and applying it (0 or 1; SPEC 7)."""
    return int(getattr(scenario.controller, "computation_delay", 0))


@dataclass(frozen=True, eq=False)
class ActuatorLoop:
    """H(z) = C (z I - A)^-1 B, from the applied voltage to the computed one [V/V].

    State: [theta_m, omega_m, theta_t, omega_t] of the plant at the gear output, the outer
    filter's state, the inner filter's two states, and (with a computation delay) the voltage
    computed one sample before.

    Parameters
    ----------
    A, B, C : ndarray
        State-space matrices (n, n), (n, 1), (1, n) of H; no feedthrough.
    Ad, Bd : ndarray
        The ZOH-sampled plant, input the applied voltage [V].
    bo, ao, bi, ai : ndarray
        Discrete outer and inner controllers in z (highest power first, a[0] = 1).
    stiffness, comp : float
        c [N m] of the tip estimate and the compensation gain 1 / (k n) [V/(N m)].
    delay : int
        Computation delay [samples].
    sample_time : float
        Ts [s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    bo: np.ndarray
    ao: np.ndarray
    bi: np.ndarray
    ai: np.ndarray
    stiffness: float
    comp: float
    delay: int
    sample_time: float

    @property
    def closed_loop_matrix(self) -> np.ndarray:
        """u = H u: the sampled closed loop's state matrix A + B C."""
        return self.A + self.B @ self.C

    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of the closed loop (z-plane)."""
        return np.linalg.eigvals(self.closed_loop_matrix)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """H(exp(j omega Ts)) from the blocks in closed form [V/V]."""
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.sample_time)
        # plant: x = (z I - Ad)^-1 Bd, batched 4x4 solves
        M = z[:, None, None] * np.eye(4) - self.Ad[None, :, :]
        rhs = np.broadcast_to(self.Bd.reshape(1, 4, 1), (z.size, 4, 1)).astype(complex)
        x = np.linalg.solve(M, rhs)[:, :, 0]
        thm, tht = x[:, 0], x[:, 2]
        gam = self.stiffness * (thm - tht)
        co = (self.bo[0] * z + self.bo[1]) / (z + self.ao[1])
        ci = (self.bi[0] * z**2 + self.bi[1] * z + self.bi[2]) / (z**2 + self.ai[1] * z + self.ai[2])
        # theta_t_hat = theta_m - Gamma / c = theta_t on the linear sensors; references zero
        u = ci * (co * (-tht) - thm) + self.comp * gam
        return u / z**self.delay

    def open_loop(self, omega: np.ndarray) -> np.ndarray:
        """L = -H on the unit circle."""
        return -self.response(omega)


def actuator_loop(scenario: Scenario, delay: int | None = None) -> ActuatorLoop:
    """Build H of a scenario (the designed discrete controllers against the true plant).

    Parameters
    ----------
    scenario : Scenario
        Design, true plant, sample time and ``controller.computation_delay``.
    delay : int, optional
        Override of the computation delay [samples] (0 or 1).
    """
    if not scenario.plant.paper_beam:  # the truer arm of SPEC 8: through its modal plant
        from .modal_analysis import modal_actuator_loop

        return modal_actuator_loop(scenario, delay)
    pl, Ts = scenario.plant, scenario.sample_time
    d = design_gpi(pl, scenario.controller, Ts)
    bo, ao, bi, ai = (np.asarray(v, dtype=float) for v in d.discrete_coefficients())
    M, b, _ = K.plant_matrices(pl.motor_inertia, pl.viscous_friction, pl.stiffness, pl.tip_mass,
                               pl.length, pl.gear_ratio, pl.motor_constant)
    E = np.empty((5, 5))
    # the kernel's own exponential: the simulator propagates the plant with the same matrix
    _PLANT._expm_aug(M, b * pl.motor_constant / pl.gear_ratio, Ts, E)  # input in volts
    Ad, Bd = E[:4, :4], E[:4, 4]
    c, comp = pl.stiffness, 1.0 / (pl.motor_constant * pl.gear_ratio)
    delay = computation_delay(scenario) if delay is None else int(delay)
    if delay not in (0, 1):
        raise ValueError(f"computation delay must be 0 or 1 samples, got {delay}")
    n = 7 + delay
    # every signal as a row over the state [x (4), zo, z1, z2, (u_prev)]
    e_o = np.zeros(n)
    e_o[2] = -1.0
    yo = bo[0] * e_o
    yo[4] += 1.0
    e_i = yo.copy()
    e_i[0] -= 1.0
    v = bi[0] * e_i
    v[5] += 1.0
    u_c = v.copy()
    u_c[0] += comp * c
    u_c[2] -= comp * c
    A = np.zeros((n, n))
    A[:4, :4] = Ad
    A[4] = bo[1] * e_o - ao[1] * yo
    A[5] = bi[1] * e_i - ai[1] * v
    A[5, 6] += 1.0
    A[6] = bi[2] * e_i - ai[2] * v
    B = np.zeros((n, 1))
    B[:4, 0] = Bd
    if delay:
        A[7] = u_c
        C = np.zeros((1, n))
        C[0, 7] = 1.0
    else:
        C = u_c.reshape(1, n)
    return ActuatorLoop(A=A, B=B, C=C, Ad=Ad, Bd=Bd, bo=bo, ao=ao, bi=bi, ai=ai, stiffness=c,
                        comp=comp, delay=delay, sample_time=Ts)


def actuator_grid(sample_time: float, n: int = 3000) -> np.ndarray:
    """Dense log grid up to the Nyquist frequency pi / Ts [rad/s] (the top included)."""
    wn = np.pi / sample_time
    return np.logspace(np.log10(wn) - 5.0, np.log10(wn), n)


def actuator_margins(scenario: Scenario, loop: ActuatorLoop | None = None,
                     omega: np.ndarray | None = None) -> LoopMargins:
    """`margins.actuator` of SPEC 7: the real sampled loop broken at the actuator.

    Parameters
    ----------
    scenario : Scenario
        Design and true plant.
    loop : ActuatorLoop, optional
        Prebuilt H (else built from the scenario).
    omega : ndarray, optional
        Frequency grid [rad/s] (else 3000 log-spaced points up to pi / Ts).

    Returns
    -------
    LoopMargins
        stable from the closed loop's poles (spectral radius < 1).
    """
    loop = loop or actuator_loop(scenario)
    omega = actuator_grid(scenario.sample_time) if omega is None else omega
    stable = bool(np.max(np.abs(loop.closed_loop_poles())) < 1.0)
    return loop_margins(loop.open_loop, omega, stable, endpoints=(np.pi / scenario.sample_time,))
