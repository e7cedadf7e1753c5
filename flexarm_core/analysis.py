"""Loop analysis through python-control, the omega_0 experiment, and the beam shape."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from scipy.signal import periodogram

from . import kernel as _kernel
from .design import GPIDesign, design_gpi
from .params import PlantParams
from .scenario import Scenario
from .simulator import closed_loop_matrix, simulate_open_loop

K: Any = _kernel  # numba dispatchers, untyped for mypy


@dataclass(frozen=True)
class Margins:
    """Stability margins of one open loop.

    Parameters
    ----------
    gain_margin : float or None
        [-] (None when infinite).
    phase_margin : float or None
        [deg] (None when there is no gain crossover).
    gain_crossover : float or None
        Frequency where |L| = 1 [rad/s].
    phase_crossover : float or None
        Frequency where the phase is -180 deg [rad/s].
    """

    gain_margin: float | None
    phase_margin: float | None
    gain_crossover: float | None
    phase_crossover: float | None


def _finite(v: float) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def ideal_closed_loops(design: GPIDesign) -> tuple[control.TransferFunction, control.TransferFunction]:
    """The ideal continuous closed loops (design models): outer tip loop, inner motor loop."""
    return (control.feedback(design.outer * design.bar, 1),
            control.feedback(design.inner * design.motor, 1))


def ideal_poles(design: GPIDesign) -> dict[str, np.ndarray]:
    """Closed-loop poles of the ideal loops: -a (x3) and -p (x4) by construction."""
    outer, inner = ideal_closed_loops(design)
    return {"outer": np.sort_complex(outer.poles()), "inner": np.sort_complex(inner.poles())}


def open_loops(scenario: Scenario) -> dict[str, control.TransferFunction]:
    """Open loops L = C G of each stage: with the design models, and the outer one with the
    true tip mass."""
    d = design_gpi(scenario.plant, scenario.controller, scenario.sample_time)
    pl = scenario.plant
    true_bar = control.tf([pl.omega0**2], [1.0, 0.0, pl.omega0**2])
    return {"outer": d.outer * d.bar, "inner": d.inner * d.motor, "outer_true": d.outer * true_bar}


def margins(loop: control.TransferFunction) -> Margins:
    gm, pm, wcg, wcp = control.margin(loop)
    # python-control: margin returns (gm, pm, wpc (phase crossover), wgc (gain crossover))
    return Margins(_finite(gm), _finite(pm), _finite(wcp), _finite(wcg))


def bode(loop: control.TransferFunction, omega: np.ndarray) -> dict[str, list[float]]:
    """Magnitude [dB] and unwrapped phase [deg] of a loop on `omega` [rad/s]."""
    resp = control.frequency_response(loop, omega)
    mag = np.asarray(resp.magnitude).ravel()
    phase = np.degrees(np.unwrap(np.asarray(resp.phase).ravel()))
    return {"omega": omega.tolist(),
            "mag_db": (20 * np.log10(np.maximum(mag, 1e-300))).tolist(),
            "phase_deg": phase.tolist()}


def sampled_plant(plant: PlantParams, Ts: float) -> control.StateSpace:
    """The true plant without friction, ZOH-sampled: input u [V], outputs theta_m, Gamma."""
    J, nu, c, n, k = (plant.motor_inertia, plant.viscous_friction, plant.stiffness,
                      plant.gear_ratio, plant.motor_constant)
    w = plant.omega0**2
    Am = [[0, 1, 0, 0], [-c / (n * n * J), -nu / J, c / (n * n * J), 0], [0, 0, 0, 1],
          [w, 0, -w, 0]]
    Bm = [[0], [k / (n * J)], [0], [0]]
    Cm = [[1, 0, 0, 0], [c, 0, -c, 0]]
    sysc = control.ss(Am, Bm, Cm, [[0], [0]], inputs=["u"], outputs=["thm", "gam"])
    return control.c2d(sysc, Ts, method="zoh")


def sampled_closed_loop(scenario: Scenario) -> control.StateSpace:
    """Linearised sampled-data closed loop (no friction or saturation, perfect sensors): the
    true plant with the designed discrete controller, built by python-control interconnection.
    Input: the tip reference r; output: theta_t_hat."""
    pl, Ts = scenario.plant, scenario.sample_time
    d = design_gpi(pl, scenario.controller, Ts)
    P = sampled_plant(pl, Ts)
    est = control.ss([], [], [], [[1, -1, 1 / pl.stiffness]], dt=Ts,
                     inputs=["r", "thm", "gam"], outputs=["e_o"])
    Co = control.ss(d.outer_d, inputs=["e_o"], outputs=["thmr"])
    ei = control.summing_junction(inputs=["thmr", "-thm"], output="e_i", dt=Ts)
    Ci = control.ss(d.inner_d, inputs=["e_i"], outputs=["uc"])
    comp = control.ss([], [], [], [[1, 1 / (pl.motor_constant * pl.gear_ratio)]], dt=Ts,
                      inputs=["uc", "gam"], outputs=["u"])
    return control.interconnect([P, est, Co, ei, Ci, comp], inplist=["r"], outlist=["e_o"])


def sampled_poles(scenario: Scenario) -> np.ndarray:
    """Poles of `sampled_closed_loop` (z-plane)."""
    return np.sort_complex(sampled_closed_loop(scenario).poles())


def sampled_poles_fast(scenario: Scenario) -> np.ndarray:
    """The same poles from the compiled loop's closed-loop matrix (what the `stable` metric
    uses in batches)."""
    return np.sort_complex(np.linalg.eigvals(closed_loop_matrix(scenario)))


def loop_analysis(scenario: Scenario, n_freq: int = 200) -> dict[str, Any]:
    """Poles (design, true sampled), margins and Bode data of both loops, JSON-ready."""
    d = design_gpi(scenario.plant, scenario.controller, scenario.sample_time)
    loops = open_loops(scenario)
    omega = np.logspace(-1, np.log10(np.pi / scenario.sample_time), n_freq)
    zp = sampled_poles_fast(scenario)
    Ts = scenario.sample_time
    with np.errstate(divide="ignore"):
        s_equiv = np.log(zp.astype(complex)) / Ts
    ip = ideal_poles(d)
    return {
        "poles": {
            "outer_design": _cplx(ip["outer"]), "inner_design": _cplx(ip["inner"]),
            "sampled_true_z": _cplx(zp), "sampled_true_s": _cplx(s_equiv),
            "spectral_radius": float(np.max(np.abs(zp))),
        },
        "margins": {k: margins(v).__dict__ for k, v in loops.items()},
        "bode": {k: bode(v, omega) for k, v in loops.items()},
    }


def _cplx(v: np.ndarray) -> list[list[float | None]]:
    return [[_finite(z.real), _finite(z.imag)] for z in np.asarray(v, dtype=complex)]


def free_oscillation(
    plant: PlantParams | None = None,
    pulse_voltage: float = 2.0,
    pulse_duration: float = 0.05,
    duration: float = 10.0,
    sample_time: float = 0.002,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's Fig. 4(b) experiment, open loop: a voltage pulse on the motor, then u = 0;
    the hub stops (friction) and the tip rings. Returns (t [s], gauge torque Gamma [N m])."""
    n = int(round(duration / sample_time)) + 1
    t = np.arange(n) * sample_time
    run = simulate_open_loop(np.where(t < pulse_duration, pulse_voltage, 0.0), plant, sample_time)
    return run.t, run.gamma


def estimate_omega0(t: np.ndarray, signal: np.ndarray, nfft: int = 1 << 18) -> float:
    """Natural frequency [rad/s] at the periodogram's peak (zero-padded, parabolic refinement)."""
    fs = 1.0 / (t[1] - t[0])
    f, pxx = periodogram(signal, fs=fs, nfft=max(nfft, signal.size), detrend="constant")
    i = int(np.argmax(pxx[1:])) + 1
    if 1 <= i < pxx.size - 1:
        y0, y1, y2 = np.log(pxx[i - 1 : i + 2] + 1e-300)
        shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) if (y0 - 2 * y1 + y2) != 0 else 0.0
        fpk = f[i] + shift * (f[1] - f[0])
    else:
        fpk = f[i]
    return float(2 * np.pi * fpk)


def beam_shape(theta_m: float, theta_t: float, length: float, n_points: int = 32) -> np.ndarray:
    """Points (n, 2) [m] of the bent beam in the horizontal plane (SPEC 6).

    The hub frame is rotated by theta_m; the cantilever with a tip load deflects by
    w(x) = (theta_m - theta_t) L x^2 (3L - x) / (2 L^3), trailing the hub, so the tip sits at
    angle theta_t (small deflections).
    """
    x = np.linspace(0.0, length, n_points)
    w = (theta_m - theta_t) * length * x**2 * (3 * length - x) / (2 * length**3)
    c, s = np.cos(theta_m), np.sin(theta_m)
    return np.column_stack([c * x + s * w, s * x - c * w])
