"""Analysis of the truer arm (SPEC 8): its frequencies, the periodogram's peaks (every mode of
the Fig. 4(b) experiment), and the actuator loop through the modal plant."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import find_peaks, periodogram, windows

from . import kernel as _kernel
from . import kernel_modal as _kernel_modal
from .beam import modal_beam
from .modal_plant import modal_plant
from .params import PlantParams
from .robustness import ActuatorLoop, computation_delay
from .scenario import Scenario

K: Any = _kernel  # numba dispatchers, untyped for mypy
KM: Any = _kernel_modal

__all__ = [
    "ModalActuatorLoop",
    "free_oscillation_peaks",
    "modal_actuator_loop",
    "periodogram_peaks",
    "plant_frequencies",
]


def plant_frequencies(plant: PlantParams) -> dict[str, list[float]]:
    """``plant.clamped_frequencies`` (hub locked) and ``plant.free_frequencies`` (hub free on
    its motor, no friction) [rad/s], one per mode of the true plant (SPEC 8)."""
    b = modal_beam(plant)
    return {"clamped_frequencies": [float(w) for w in b.omega],
            "free_frequencies": [float(w) for w in b.free_frequencies()]}


def periodogram_peaks(t: np.ndarray, signal: np.ndarray, count: int = 4,
                      prominence: float = 4.0, pad: int = 1) -> np.ndarray:
    """The frequencies [rad/s] of the periodogram's distinct peaks, ascending, at most
    `count` (the most prominent ones), each refined by a parabola through its log power.

    The higher modes ring 4 to 14 decades weaker than the first in the gauge torque, so the
    record is tapered by a Blackman-Harris window (side lobes -92 dB) and a peak counts when
    it stands `prominence` decades above the valleys around it: the window's leakage and the
    hub's stick-slip transients do not.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    fs = 1.0 / (t[1] - t[0])
    f, pxx = periodogram(x * windows.blackmanharris(x.size), fs=fs, nfft=pad * x.size,
                         detrend=False)
    lp = np.log10(pxx + 1e-300)
    idx, props = find_peaks(lp, prominence=prominence)
    ok = (idx > 1) & (idx < lp.size - 1)
    idx, prom = idx[ok], props["prominences"][ok]
    idx = np.sort(idx[np.argsort(prom)[::-1][:count]])
    out = []
    for i in idx:
        y0, y1, y2 = lp[i - 1 : i + 2]
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        out.append(2 * np.pi * (f[i] + shift * (f[1] - f[0])))
    return np.array(out)


def free_oscillation_peaks(plant: PlantParams | None = None, count: int = 4,
                           pulse_voltage: float = 2.0, pulse_duration: float = 0.05,
                           duration: float = 10.0, sample_time: float = 0.002) -> np.ndarray:
    """The paper's Fig. 4(b) experiment with every mode: a voltage pulse on the motor, u = 0
    after it; once the hub has stuck (friction) the beam rings about it, and the gauge
    torque's periodogram peaks at the clamped frequencies [rad/s] (`periodogram_peaks` of the
    record after the hub's last motion; at most `count`). A hub that never sticks (no
    friction) leaves the whole record, and the peaks at the hub-free frequencies."""
    from .simulator import simulate_open_loop

    n = int(round(duration / sample_time)) + 1
    tt = np.arange(n) * sample_time
    run = simulate_open_loop(np.where(tt < pulse_duration, pulse_voltage, 0.0), plant,
                             sample_time)
    moving = np.flatnonzero(np.diff(run.theta_m) != 0.0)
    k0 = int(moving[-1]) + 1 if moving.size and moving[-1] < n - 64 else 0
    return periodogram_peaks(run.t[k0:], run.gamma[k0:], count)


@dataclass(frozen=True, eq=False)
class ModalActuatorLoop(ActuatorLoop):
    """`robustness.ActuatorLoop` through the modal plant: H(z) = C (zI - A)^-1 B evaluated on
    the state space (the block formula of the one-mode loop does not hold: the tip estimate
    theta_m - Gamma/c is not theta_t here)."""

    def response(self, omega: np.ndarray) -> np.ndarray:
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.sample_time)
        n = self.A.shape[0]
        M = z[:, None, None] * np.eye(n) - self.A[None, :, :]
        rhs = np.broadcast_to(self.B.reshape(1, n, 1), (z.size, n, 1)).astype(complex)
        x = np.linalg.solve(M, rhs)[:, :, 0]
        return x @ self.C[0]


def modal_actuator_loop(scenario: Scenario, delay: int | None = None) -> ModalActuatorLoop:
    """H of a scenario whose true plant is the modal one (beam mass or damping), from the
    kernel's own loop matrices (`kernel_modal.loop_matrices_modal`), input the applied voltage.

    State [X (2 (N + 1)), zo, z1, z2, (u_prev)]."""
    from .design import design_gpi
    from .simulator import pack

    pl, Ts = scenario.plant, scenario.sample_time
    P, _ = pack(scenario)
    mp = modal_plant(pl, Ts)
    d = np.empty(K.N_DESIGN)
    K.design_from_params(P, d)
    Phi, Gam, Kr = KM.loop_matrices_modal(P, d, mp.flat)
    delay = computation_delay(scenario) if delay is None else int(delay)
    if delay not in (0, 1):
        raise ValueError(f"computation delay must be 0 or 1 samples, got {delay}")
    m = Phi.shape[0]
    n = m + delay
    A = np.zeros((n, n))
    A[:m, :m] = Phi
    B = np.zeros((n, 1))
    if delay:
        A[m, :m] = Kr
        B[:m, 0] = Gam
        C = np.zeros((1, n))
        C[0, m] = 1.0
    else:
        B[:m, 0] = Gam
        C = Kr.reshape(1, m)
    nx = mp.A.shape[0]
    gd = design_gpi(pl, scenario.controller, Ts)
    bo, ao, bi, ai = (np.asarray(v, dtype=float) for v in gd.discrete_coefficients())
    return ModalActuatorLoop(A=A, B=B, C=C, Ad=mp.Eh[:nx, :nx].copy(),
                             Bd=mp.Eh[:nx, nx] * pl.motor_constant * pl.gear_ratio,
                             bo=bo, ao=ao, bi=bi, ai=ai, stiffness=pl.stiffness,
                             comp=1.0 / (pl.motor_constant * pl.gear_ratio), delay=delay,
                             sample_time=Ts)
