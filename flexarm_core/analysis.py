"""Loop analysis of a scenario (typed results), the omega_0 experiment, and the beam shape.

The real loop's margins live in `robustness` (the sampled loop broken at the actuator); the
continuous per-loop margins here are the *design view*: each GPI loop closed around its own
design model, as the paper designs them. They explain the design, not the real loop's
robustness (the outer loop's model has poles on the imaginary axis and is conditionally stable,
so its phase margin can read negative for a perfectly stable design).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import control
import numpy as np
from scipy.signal import periodogram

from .design import GPIDesign, design_gpi
from .frequency import Bode, LoopMargins, Nyquist, RationalLoop, bode_from, loop_margins
from .kernel_slots import MODEL_DEFLECTION_LIMIT
from .params import PlantParams
from .robustness import ActuatorLoop, actuator_grid, actuator_loop, actuator_margins
from .scenario import Scenario
from .simulator import closed_loop_matrix, simulate_open_loop

__all__ = [
    "DESIGN_LOOPS",
    "DESIGN_VIEW_NOTE",
    "MODEL_DEFLECTION_LIMIT",
    "ClosedLoopPoles",
    "LoopAnalysis",
    "beam_shape",
    "design_loops",
    "design_margins",
    "estimate_omega0",
    "free_oscillation",
    "ideal_closed_loops",
    "ideal_poles",
    "loop_analysis",
    "loops_of_design",
    "open_loops",
    "sampled_closed_loop",
    "sampled_plant",
    "sampled_poles",
    "sampled_poles_fast",
]

#: the design view's loops: outer with the design mass, outer with the true mass, inner
DESIGN_LOOPS = ("outer", "outer_true", "inner")

#: what the design view is, in one line (the page shows it beside the numbers)
DESIGN_VIEW_NOTE = (
    "Design view: each continuous loop closed on its own design model, not the real loop; the "
    "outer model's undamped beam (poles on the imaginary axis) makes it conditionally stable, so "
    "its phase margin can read negative for a stable design."
)


@dataclass(frozen=True, eq=False)
class ClosedLoopPoles:
    """Poles of the design loops and of the true sampled loop.

    Parameters
    ----------
    outer_design, inner_design : ndarray
        -a (x3) and -p (x4) by construction [rad/s].
    sampled_z : ndarray
        Poles of the linearised sampled-data loop (true plant, discrete controllers,
        computation delay), z-plane [-].
    sampled_s : ndarray
        The same as log(z) / Ts [rad/s] (-inf for a pole at z = 0).
    spectral_radius : float
        max |z| [-]; the loop is stable when it is < 1.
    """

    outer_design: np.ndarray
    inner_design: np.ndarray
    sampled_z: np.ndarray
    sampled_s: np.ndarray
    spectral_radius: float


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """Everything the Analysis view shows of one scenario.

    Parameters
    ----------
    poles : ClosedLoopPoles
        Design and true sampled closed-loop poles.
    actuator : LoopMargins
        The real loop's margins, broken at the actuator (SPEC 7).
    design_view : mapping of str to LoopMargins
        Continuous per-loop margins of `DESIGN_LOOPS` (the design view, see the module doc).
    bode : mapping of str to Bode
        ``actuator`` (sampled, up to the Nyquist frequency) and the design loops.
    nyquist : Nyquist
        The actuator loop's Nyquist curve up to the Nyquist frequency.
    computation_delay : int
        Samples of computation delay honoured [-].
    sample_time : float
        Ts [s].
    """

    poles: ClosedLoopPoles
    actuator: LoopMargins
    design_view: Mapping[str, LoopMargins]
    bode: Mapping[str, Bode]
    nyquist: Nyquist
    computation_delay: int
    sample_time: float


def design_loops(scenario: Scenario) -> dict[str, RationalLoop]:
    """The continuous open loops L = C G of the design view, in closed form."""
    d = design_gpi(scenario.plant, scenario.controller, scenario.sample_time)
    return loops_of_design(d, scenario.plant.omega0**2)


def loops_of_design(d: GPIDesign, true_w2: float | None = None) -> dict[str, RationalLoop]:
    """The design view's loops of a design: outer and inner on their design models, and (given
    the true omega_0^2 [rad^2/s^2]) the outer loop on the true beam."""
    g2, g1, g0 = d.gamma
    a3, a2, a1, a0 = d.alpha
    outer_num = np.array([g1, g0])
    outer_den = np.array([1.0, g2])
    out = {"outer": RationalLoop(d.w2 * outer_num, np.polymul(outer_den, [1.0, 0.0, d.w2]))}
    if true_w2 is not None:
        out["outer_true"] = RationalLoop(true_w2 * outer_num,
                                         np.polymul(outer_den, [1.0, 0.0, true_w2]))
    out["inner"] = RationalLoop(d.A * np.array([a2, a1, a0]),
                                np.polymul([1.0, a3, 0.0], [1.0, d.B, 0.0]))
    return out


def _design_grid() -> np.ndarray:
    return np.logspace(-3, 6, 4000)


def design_margins(scenario: Scenario | None = None,
                   loops: Mapping[str, RationalLoop] | None = None) -> dict[str, LoopMargins]:
    """Margins of each design loop (continuous, each closed on its own model): of the
    scenario's `design_loops`, or of the given loops."""
    if loops is None:
        loops = design_loops(scenario or Scenario())
    out = {}
    grid = _design_grid()
    for name, loop in loops.items():
        ends = () if loop.has_axis_pole_at_zero() else (0.0,)
        out[name] = loop_margins(loop, grid, loop.closed_loop_stable(), endpoints=ends)
    return out


def loop_analysis(scenario: Scenario, n_freq: int = 400) -> LoopAnalysis:
    """Poles, the actuator loop's margins, Bode and Nyquist, and the design view.

    Parameters
    ----------
    scenario : Scenario
        Controller, true plant and timing (``controller.computation_delay`` honoured).
    n_freq : int
        Points of the Bode and Nyquist data, log-spaced from 0.1 rad/s (or 1e-4 of the
        Nyquist frequency) to the Nyquist frequency pi / Ts.

    Returns
    -------
    LoopAnalysis
    """
    Ts = scenario.sample_time
    d = design_gpi(scenario.plant, scenario.controller, Ts)
    H: ActuatorLoop = actuator_loop(scenario)
    zp = np.sort_complex(H.closed_loop_poles())
    with np.errstate(divide="ignore"):
        s_equiv = np.log(zp.astype(complex)) / Ts
    poles = ClosedLoopPoles(
        outer_design=np.full(3, -d.a, dtype=complex), inner_design=np.full(4, -d.p, dtype=complex),
        sampled_z=zp, sampled_s=s_equiv, spectral_radius=float(np.max(np.abs(zp))),
    )
    wn = np.pi / Ts
    omega = np.logspace(min(-1.0, np.log10(wn) - 4.0), np.log10(wn), n_freq)
    La = H.open_loop(omega)
    bode = {"actuator": bode_from(omega, La)}
    loops = design_loops(scenario)
    for name, loop in loops.items():
        bode[name] = bode_from(omega, loop(omega), loop.phase_deg(omega))
    return LoopAnalysis(
        poles=poles,
        actuator=actuator_margins(scenario, H, actuator_grid(Ts)),
        design_view=design_margins(scenario, loops),
        bode=bode,
        nyquist=Nyquist(omega=omega, real=La.real.copy(), imag=La.imag.copy()),
        computation_delay=H.delay,
        sample_time=Ts,
    )


# ---- python-control objects: the reference the tests compare with -----------------------

def ideal_closed_loops(design: GPIDesign) -> tuple[control.TransferFunction, control.TransferFunction]:
    """The ideal continuous closed loops (design models): outer tip loop, inner motor loop."""
    return (control.feedback(design.outer * design.bar, 1),
            control.feedback(design.inner * design.motor, 1))


def ideal_poles(design: GPIDesign) -> dict[str, np.ndarray]:
    """Closed-loop poles of the ideal loops: -a (x3) and -p (x4) by construction."""
    outer, inner = ideal_closed_loops(design)
    return {"outer": np.sort_complex(outer.poles()), "inner": np.sort_complex(inner.poles())}


def open_loops(scenario: Scenario) -> dict[str, control.TransferFunction]:
    """The design view's open loops L = C G as python-control transfer functions: with the
    design models, and the outer one with the true tip mass."""
    d = design_gpi(scenario.plant, scenario.controller, scenario.sample_time)
    pl = scenario.plant
    true_bar = control.tf([pl.omega0**2], [1.0, 0.0, pl.omega0**2])
    return {"outer": d.outer * d.bar, "inner": d.inner * d.motor, "outer_true": d.outer * true_bar}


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
    """Poles of `sampled_closed_loop` (z-plane; no computation delay)."""
    return np.sort_complex(sampled_closed_loop(scenario).poles())


def sampled_poles_fast(scenario: Scenario) -> np.ndarray:
    """The true sampled loop's poles from the compiled loop's closed-loop matrix (computation
    delay honoured): what the `stable` metric and `spectral_radius` are read from."""
    return np.sort_complex(np.linalg.eigvals(closed_loop_matrix(scenario)))


# ---- the omega_0 experiment and the beam ------------------------------------------------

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


#: share of the signal's power the periodogram's peak (+-2 bins) must hold to be an oscillation
MIN_PEAK_POWER_SHARE = 0.1


def estimate_omega0(t: np.ndarray, signal: np.ndarray, nfft: int = 1 << 18) -> float:
    """Natural frequency [rad/s] at the periodogram's peak (zero-padded, parabolic refinement).

    Raises
    ------
    ValueError
        When the signal does not oscillate: constant, a peak below two cycles in the record
        (a drift), or no peak holding at least `MIN_PEAK_POWER_SHARE` of the power (noise).
    """
    t = np.asarray(t, dtype=float)
    signal = np.asarray(signal, dtype=float)
    if t.ndim != 1 or t.shape != signal.shape or t.size < 8 or not np.isfinite(signal).all():
        raise ValueError("need at least 8 finite samples of t and signal, of the same shape")
    x = signal - signal.mean()
    if not np.any(np.abs(x) > 1e-12 * max(1.0, float(np.abs(signal).max()))):
        raise ValueError("no oscillation: the signal is constant")
    fs = 1.0 / (t[1] - t[0])
    _, p0 = periodogram(x, fs=fs, detrend=False)
    i0 = int(np.argmax(p0[1:])) + 1
    if i0 < 2:
        raise ValueError("no oscillation: the spectrum peaks below two cycles in the record "
                         "(a drift, not a ringing)")
    share = float(p0[max(1, i0 - 2) : i0 + 3].sum() / p0[1:].sum())
    if share < MIN_PEAK_POWER_SHARE:
        raise ValueError(f"no oscillation: no spectral peak stands out (the strongest holds "
                         f"{100 * share:.1f} % of the power; an oscillation needs "
                         f"{100 * MIN_PEAK_POWER_SHARE:.0f} %)")
    f, pxx = periodogram(x, fs=fs, nfft=max(nfft, signal.size), detrend=False)
    i = int(np.argmax(pxx[1:])) + 1
    fpk = f[i]
    if 1 <= i < pxx.size - 1:
        y0, y1, y2 = np.log(pxx[i - 1 : i + 2] + 1e-300)
        den = y0 - 2 * y1 + y2
        if den != 0:
            fpk = f[i] + 0.5 * (y0 - y2) / den * (f[1] - f[0])
    return float(2 * np.pi * fpk)


def beam_shape(theta_m: float, theta_t: float, length: float, n_points: int = 32,
               max_deflection: float | None = None) -> np.ndarray:
    """Points (n, 2) [m] of the bent beam in the horizontal plane (SPEC 6).

    The hub frame is rotated by theta_m; the cantilever with a tip load deflects by
    w(x) = (theta_m - theta_t) L x^2 (3L - x) / (2 L^3), trailing the hub, so the tip sits at
    angle theta_t (small deflections).

    Parameters
    ----------
    max_deflection : float, optional
        Clamp |theta_m - theta_t| to this [rad] before drawing: past the small-deflection range
        (`MODEL_DEFLECTION_LIMIT`, where the ``model_valid`` metric turns false) the model's
        shape means nothing (it would stretch the beam to metres), so a view draws the beam at
        the edge of that range and says so.
    """
    dq = theta_m - theta_t
    if max_deflection is not None:
        dq = float(np.clip(dq, -max_deflection, max_deflection))
    x = np.linspace(0.0, length, n_points)
    w = dq * length * x**2 * (3 * length - x) / (2 * length**3)
    c, s = np.cos(theta_m), np.sin(theta_m)
    return np.column_stack([c * x + s * w, s * x - c * w])
