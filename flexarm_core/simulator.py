"""Run scenarios through the compiled sampled-data loop (`kernel_loop.run_one`)."""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kernel as _kernel
from .discretize import METHOD_CODES
from .disturbances import Disturbance, disturbances_array, disturbances_from_list
from .modal_plant import modal_plant
from .params import PlantParams
from .reference import Move, Reference
from .scenario import MAX_SAMPLES, Scenario

K: Any = _kernel  # numba dispatchers, untyped for mypy

__all__ = [
    "METRICS",
    "METRIC_DEFINITIONS",
    "METRIC_UNITS",
    "SIGNALS",
    "CancelToken",
    "SimulationResult",
    "WorkBudget",
    "batch_metrics",
    "closed_loop_matrix",
    "pack",
    "simulate",
    "simulate_batch",
    "simulate_open_loop",
    "spectral_radius",
]

#: signal names, in the kernel's S_* row order
SIGNALS = ("t", "theta_t_ref", "theta_t", "theta_m_ref", "theta_mr", "theta_m", "error", "u",
           "gamma", "theta_m_meas", "gamma_meas", "omega0_hat")
#: metric names, in the kernel's M_* order; every run's metrics also carry ``stable``,
#: ``spectral_radius``, ``diverged`` and ``aborted``
METRICS = ("max_abs_error", "rms_error", "final_error", "overshoot", "settling_time",
           "peak_voltage", "saturated_fraction", "peak_torque", "max_deflection", "model_valid",
           "settle_after_move", "residual_vibration", "omega0_estimate", "tip_mass_estimate",
           "identified_at", "rms_voltage_after_move")
METRIC_UNITS = {"max_abs_error": "rad", "rms_error": "rad", "final_error": "rad",
                "overshoot": "%", "settling_time": "s", "peak_voltage": "V",
                "saturated_fraction": "-", "peak_torque": "N m", "max_deflection": "rad",
                "model_valid": "-", "settle_after_move": "s", "residual_vibration": "rad",
                "omega0_estimate": "rad/s", "tip_mass_estimate": "kg", "identified_at": "s",
                "rms_voltage_after_move": "V",
                "spectral_radius": "-", "stable": "-", "diverged": "-", "aborted": "-"}
#: one short sentence per metric (tooltips, help lines)
METRIC_DEFINITIONS = {
    "max_abs_error": "Largest |tip error| theta_t* - theta_t over the run.",
    "rms_error": "Root mean square of the tip error over the run.",
    "final_error": "|Tip error| at the last sample.",
    "overshoot": "How far the tip goes beyond the last move's target, in % of the move.",
    "settling_time": "From the last move's START until the tip stays within 2 % of the move "
                     "around the target (includes the move itself).",
    "peak_voltage": "Largest |applied voltage|.",
    "saturated_fraction": "Share of samples with the voltage at its limit.",
    "peak_torque": "Largest |hub torque| c (theta_m - theta_t).",
    "max_deflection": "Largest |theta_m - theta_t|, the beam's bending angle.",
    "model_valid": "Whether the bending stayed within the small-deflection range of the beam "
                   f"model: |theta_m - theta_t| <= {K.MODEL_DEFLECTION_LIMIT} rad (tip "
                   "deflection within 10 % of the length) over a complete run.",
    "settle_after_move": "From the END of the last move until the tip stays within 1 % of the "
                         "move around the target; empty if it never does.",
    "residual_vibration": "Largest |tip error| after the end of the last move.",
    "omega0_estimate": "Adaptive GPI: the identified natural frequency omega_0 of the arm "
                       "(empty when adaptive is off or nothing was identified).",
    "tip_mass_estimate": "Adaptive GPI: the tip mass c / (omega_0^2 L^2) the estimate means.",
    "identified_at": "Adaptive GPI: when the estimate was declared and the controller retuned "
                     "(empty: never, the design was kept).",
    "rms_voltage_after_move": "Root mean square of the applied voltage from the end of the last "
                              "move on, where the reference rests and what the motor still gets "
                              "is the answer to encoder quantisation and gauge noise.",
    "stable": "Linearised sampled loop stable: without friction, saturation or sensor "
              "imperfections, true plant and designed discrete controller (with the "
              "computation delay), every closed-loop pole is strictly inside the unit circle.",
    "spectral_radius": "Largest |pole| of that linearised sampled loop (stable below 1).",
    "diverged": "The simulated arm ran away (angle past 1e6 rad or a non-finite voltage).",
    "aborted": "Why the run was stopped early (work budget or cancel), or empty.",
}
assert len(SIGNALS) == K.N_SIGNALS and len(METRICS) == K.N_METRICS

# numba's default (workqueue) threading layer must not be entered from two threads at once
_BATCH_LOCK = threading.Lock()


@dataclass(frozen=True)
class WorkBudget:
    """How much plant work (friction events, velocity-zero searches by Newton, other
    partial-sample propagations) a run may spend before it is stopped and reported ``aborted``.

    A run is aborted once its work after k samples exceeds ``base + per_sample * k``: a burst
    of events is allowed, a run that keeps paying hundreds of units per sample is not.

    One work unit is about one 4x4 matrix-vector product of the plant propagation (a friction
    event counts 1, a step by the matrix exponential counts 5 per 5x5 product). The defaults
    are ~7x what the heaviest sane runs measured here spend: the presets need at most 22 units
    per sample, 600 s of stick-slip with noisy gauges 30; the stick-slip scenario of issue 15
    (J = 1e-8, nu = 10, n = 1000, c = 1e4, noise 10 N m, Ts = 10 us) spends ~1,500 per sample
    and is stopped after ~160 samples instead of costing ~15 s of CPU.

    Parameters
    ----------
    base : float
        Allowance at the start [work units] (``math.inf``: no budget).
    per_sample : float
        Allowance added per sample [work units / sample].
    """

    base: float = 200_000.0
    per_sample: float = 200.0

    @classmethod
    def unlimited(cls) -> WorkBudget:
        """No budget: the run goes on, whatever it costs."""
        return cls(math.inf, math.inf)


DEFAULT_BUDGET = WorkBudget()


class CancelToken:
    """A flag the caller owns to stop runs in flight: the compiled loop looks at it every
    `CANCEL_EVERY` samples and before each run of a batch. Thread-safe to set.

    Runs stopped by it report ``aborted = "cancelled at t = ... s"``; ``started`` counts the
    runs that began (approximate in parallel batches, good for "has it begun").
    """

    def __init__(self) -> None:
        self.array = np.zeros(K.N_TOKEN, dtype=np.int64)

    def cancel(self) -> None:
        """Ask every run that watches this token to stop."""
        self.array[K.T_CANCEL] = 1

    @property
    def cancelled(self) -> bool:
        return bool(self.array[K.T_CANCEL])

    @property
    def started(self) -> int:
        return int(self.array[K.T_STARTED])


CANCEL_EVERY = 256  # [samples] between two looks at a cancel token


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One run: the signals, one sample per control period, and its metrics.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    theta_t_ref, theta_t : ndarray
        Tip reference theta_t* and true tip angle [rad].
    theta_m_ref, theta_mr, theta_m : ndarray
        Feedforward hub reference theta_m*, inner-loop reference theta_mr* and hub angle [rad].
    error : ndarray
        True tip error theta_t* - theta_t [rad].
    u : ndarray
        Applied voltage after saturation [V], held over [t_k, t_k+1).
    gamma : ndarray
        True hub torque c (theta_m - theta_t) [N m].
    theta_m_meas, gamma_meas : ndarray
        What the controller saw at t_k: the quantised encoder angle [rad] and the noisy gauge
        torque [N m] (replaying them through an exported controller gives u back).
    omega0_hat : ndarray
        Adaptive GPI's identified omega_0 [rad/s] (SPEC 9), NaN until declared (always when off).
    signals : ndarray
        All of them, shape (len(SIGNALS), n) in SIGNALS order (the rows above are views).
    metrics : dict
        The METRICS (None where undefined), plus ``stable``, ``spectral_radius``,
        ``diverged`` and ``aborted`` (None, or why the run was stopped).
    plant_state : ndarray or None
        The modal plant's state X = [theta, q_1..q_N, theta', q_1'..q_N'] per sample,
        (2 (N + 1), n) [rad, m, rad/s, m/s] (SPEC 8); None for the paper's one-mode arm.
    poles : ndarray or None
        The linearised sampled loop's poles (z-plane, `np.sort_complex` order) that ``stable``
        and ``spectral_radius`` are read from, as `analysis.sampled_poles_fast` gives them;
        None from the batch paths or when that loop is not finite.
    """

    scenario: Scenario
    signals: np.ndarray = field(repr=False)
    metrics: dict[str, Any]
    plant_state: np.ndarray | None = field(default=None, repr=False)
    poles: np.ndarray | None = field(default=None, repr=False)
    t: np.ndarray = field(init=False, repr=False)
    theta_t_ref: np.ndarray = field(init=False, repr=False)
    theta_t: np.ndarray = field(init=False, repr=False)
    theta_m_ref: np.ndarray = field(init=False, repr=False)
    theta_mr: np.ndarray = field(init=False, repr=False)
    theta_m: np.ndarray = field(init=False, repr=False)
    error: np.ndarray = field(init=False, repr=False)
    u: np.ndarray = field(init=False, repr=False)
    gamma: np.ndarray = field(init=False, repr=False)
    theta_m_meas: np.ndarray = field(init=False, repr=False)
    gamma_meas: np.ndarray = field(init=False, repr=False)
    omega0_hat: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for i, name in enumerate(SIGNALS):
            object.__setattr__(self, name, self.signals[i])

    @property
    def modal(self) -> np.ndarray:
        """Modal coordinates q_i per sample, (N, n) [m] (`beam.ModalBeam.shapes` gives the
        shapes phi_i(x), so w(x, t) = sum_i phi_i(x) q_i(t)). For the paper's beam, its one
        coordinate is the tip deflection L (theta_t - theta_m) (its shape has phi(L) = 1)."""
        if self.plant_state is not None:
            nq = self.plant_state.shape[0] // 2
            return self.plant_state[1:nq]
        return (self.scenario.plant.length * (self.theta_t - self.theta_m))[None, :]

    def as_dict(self) -> dict[str, Any]:
        """Signals as lists plus metrics (JSON-ready; NaN becomes None)."""
        out: dict[str, Any] = {name: _clean(self.signals[i]) for i, name in enumerate(SIGNALS)}
        out["metrics"] = dict(self.metrics)
        return out


def _clean(a: np.ndarray) -> list[float | None]:
    if np.isfinite(a).all():
        return a.tolist()
    return [None if not np.isfinite(v) else float(v) for v in a]


def pack(scenario: Scenario, budget: WorkBudget | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scenario -> (P, moves) in the compiled loop's format: the P_* parameter vector and the
    (moves, 4) [from, to, start, duration] array. No design objects: the kernel designs."""
    pl, co, se = scenario.plant, scenario.controller, scenario.sensors
    b = budget or DEFAULT_BUDGET
    P = np.empty(K.N_PARAMS)
    P[K.P_J] = pl.motor_inertia
    P[K.P_NU] = pl.viscous_friction
    P[K.P_KMOT] = pl.motor_constant
    P[K.P_N] = pl.gear_ratio
    P[K.P_L] = pl.length
    P[K.P_C] = pl.stiffness
    P[K.P_M] = pl.tip_mass
    P[K.P_GC] = pl.coulomb_friction
    P[K.P_UMAX] = pl.voltage_limit
    P[K.P_TS] = scenario.sample_time
    P[K.P_ENC_RES] = se.encoder_resolution
    P[K.P_NOISE_STD] = se.torque_noise
    P[K.P_SEED] = se.seed
    P[K.P_OUTER_POLE] = co.outer_pole
    P[K.P_INNER_POLE] = co.inner_pole
    P[K.P_DESIGN_M] = co.design_tip_mass
    P[K.P_METHOD] = METHOD_CODES[co.discretization]
    P[K.P_ANTI_WINDUP] = float(co.anti_windup)
    P[K.P_DELAY] = co.computation_delay
    P[K.P_OPEN_LOOP] = 0.0
    P[K.P_WORK_BASE] = b.base
    P[K.P_WORK_PER_SAMPLE] = b.per_sample
    P[K.P_CANCEL_EVERY] = CANCEL_EVERY
    ad = co.adaptive
    P[K.P_ADAPT_ENABLED] = float(ad.enabled)
    P[K.P_ADAPT_THRESHOLD] = ad.threshold
    P[K.P_ADAPT_MIN_WINDOW] = ad.min_window
    P[K.P_ADAPT_MAX_WINDOW] = ad.max_window
    P[K.P_ADAPT_BLEND] = ad.blend
    P[K.P_ADAPT_M_MIN] = ad.min_tip_mass
    P[K.P_ADAPT_M_MAX] = ad.max_tip_mass
    mv = scenario.reference.as_array()
    if mv.shape[0] == 0:  # no move: the tip held at its initial angle (a move of zero size)
        mv = np.array([[scenario.reference.initial, scenario.reference.initial, 0.0, 1.0]])
    return P, mv


def needs_modal(scenario: Scenario) -> bool:
    """The run needs the modal plant of SPEC 8 (beam mass, damping or loads); otherwise the
    paper's one-mode arm runs, bit for bit as before SPEC 8."""
    return not scenario.plant.paper_beam or bool(scenario.disturbances)


def pack_plant(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Scenario -> (MP, dist): the modal plant's flat vector (empty for the one-mode arm) and
    the loads' (n, 4) array, the compiled loop's plant arguments."""
    dist = disturbances_array(scenario.disturbances)
    if not needs_modal(scenario):
        return np.empty(0), dist
    return modal_plant(scenario.plant, scenario.sample_time).flat, dist


def spectral_radius(F: np.ndarray, sizes: np.ndarray | int | None = None) -> np.ndarray:
    """Largest |eigenvalue| of one square or a stack (R, n, n) of closed-loop matrices; with
    ``sizes`` (the kernel's M_LOOP_N per matrix) only each one's leading block, without the
    zero padding (the padding adds only zero eigenvalues, and a 7 x 7 eig costs a fraction of
    a 14 x 14 one: this is a sweep's largest cost outside the kernel)."""
    if sizes is None:
        return _spectral_radius(F)
    if F.ndim == 2:
        n = int(sizes)
        return _spectral_radius(F[:n, :n])
    sz = np.asarray(sizes).astype(np.int64)
    out = np.empty(F.shape[0])
    for n in np.unique(sz):
        rows = sz == n
        out[rows] = _spectral_radius(F[rows, :n, :n])
    return out


def _spectral_radius(F: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        if not np.isfinite(F).all():
            out = np.full(F.shape[:-2], np.inf)
            ok = np.isfinite(F).all(axis=(-1, -2))
            if ok.any():
                out[ok] = np.abs(np.linalg.eigvals(F[ok])).max(axis=-1)
            return out
        return np.abs(np.linalg.eigvals(F)).max(axis=-1)


def closed_loop_matrix(scenario: Scenario) -> np.ndarray:
    """The linearised sampled-data closed-loop matrix the ``stable`` metric judges (no friction
    or saturation, perfect sensors, true plant, designed controller): 7 x 7, 8 x 8 with a
    one-sample computation delay. State [x (4), outer filter, inner filter (2)(, u_{k-1})];
    with the modal plant of SPEC 8, X (2 (N + 1)) instead of x."""
    P, _ = pack(scenario)
    MP, _ = pack_plant(scenario)
    d = np.empty(K.N_DESIGN)
    K.design_from_params(P, d)
    F = np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX))
    n = K.sampled_loop_matrix(P, d, F, MP)
    return F[:n, :n].copy()


def _abort_text(code: float, t: float) -> str | None:
    if code == K.ABORT_NONE or not np.isfinite(code):
        return None
    if code == K.ABORT_CANCELLED:
        return f"cancelled at t = {t:.6g} s"
    kind = K.WORK_KINDS[int(code) - K.ABORT_BUDGET_EVENTS]
    return f"work budget exceeded at t = {t:.6g} s ({kind})"


def metrics_dict(met: np.ndarray | list[float], srad: float) -> dict[str, Any]:
    """The kernel's result vector (an array row, or that row's ``tolist()``) as the public
    metrics dict."""
    # plain floats: numpy scalars cost ~0.5 us per isfinite, and a sweep builds 20 per run
    v = met.tolist() if isinstance(met, np.ndarray) else met
    out: dict[str, Any] = {name: (x if math.isfinite(x) else None)
                           for name, x in zip(METRICS, v, strict=False)}
    if out["model_valid"] is not None:
        out["model_valid"] = bool(out["model_valid"])
    srad = float(srad)
    out["stable"] = srad < 1.0
    out["spectral_radius"] = srad if math.isfinite(srad) else None
    out["diverged"] = bool(v[K.M_DIVERGED])
    abort = v[K.M_ABORT]
    out["aborted"] = None if abort == K.ABORT_NONE else _abort_text(abort, v[K.M_ABORT_T])
    if out["aborted"] is not None and out["model_valid"] is False \
            and (out["max_deflection"] or 0.0) <= K.MODEL_DEFLECTION_LIMIT:
        out["model_valid"] = None  # stopped early inside the range: unknown, not invalid
    return out


def metrics_dicts(MET: np.ndarray, SRAD: np.ndarray) -> list[dict[str, Any]]:
    """`metrics_dict` of every row (one conversion of the whole arrays to floats)."""
    return [metrics_dict(row, sr) for row, sr in zip(MET.tolist(), SRAD.tolist(), strict=True)]


def _token(cancel: CancelToken | None) -> np.ndarray:
    return cancel.array if cancel is not None else np.zeros(K.N_TOKEN, dtype=np.int64)


def simulate(
    scenario: Scenario | dict[str, Any] | None = None,
    *,
    budget: WorkBudget | None = None,
    cancel: CancelToken | None = None,
) -> SimulationResult:
    """Simulate one scenario (a `Scenario`, a dict in the JSON form, or None for the defaults).

    Releases the GIL while it runs, so threads simulate in parallel. `budget` bounds the
    plant work (see `WorkBudget`); `cancel` stops the run from another thread.
    """
    sc = _as_scenario(scenario)
    P, mv = pack(sc, budget)
    MP, dist = pack_plant(sc)
    out = np.empty((K.N_SIGNALS, sc.n_samples))
    met = np.empty(K.N_RESULTS)
    F = np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX))
    XS = _state_array(MP, sc.n_samples)
    K.run_one(P, mv, np.empty(0), _token(cancel), out, met, F, MP, dist, XS)
    n = int(met[K.M_LOOP_N])
    poles = None
    if np.isfinite(F[:n, :n]).all():
        # one eigen-decomposition for the metrics and for whoever shows the poles (a stream's
        # started frame): ~40 % of a short run's cost outside the kernel when done twice
        poles = np.sort_complex(np.linalg.eigvals(F[:n, :n]))
        srad = float(np.max(np.abs(poles)))
    else:
        srad = float(spectral_radius(F, n))
    return SimulationResult(sc, out, metrics_dict(met, srad), XS if XS.shape[0] else None, poles)


def _state_array(MP: np.ndarray, n: int) -> np.ndarray:
    return np.empty((int(MP[0]) if MP.size else 0, n))


def simulate_open_loop(
    u: np.ndarray, plant: PlantParams | None = None, sample_time: float = 0.002,
    disturbances: Sequence[Any] = (),
) -> SimulationResult:
    """Drive the true plant (friction included) with a voltage sequence u [V], one value per
    sample held over it (ZOH), no controller; the arm starts at rest at 0. `disturbances`
    (`Disturbance` objects or their dicts) act as in a scenario (SPEC 8).

    The reference signals of the result are zero and its metrics empty.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 1 or u.size < 2 or u.size > MAX_SAMPLES or not np.isfinite(u).all():
        raise ValueError(f"u must be 2 to {MAX_SAMPLES} finite voltages, got shape {u.shape}")
    sc = Scenario(plant=plant or PlantParams(), sample_time=sample_time,
                  duration=(u.size - 1) * sample_time * (1 + 1e-12),
                  reference=Reference((Move(to=0.0, start=0.0, duration=1.0),)),
                  disturbances=_as_disturbances(disturbances))
    P, mv = pack(sc, WorkBudget.unlimited())
    P[K.P_OPEN_LOOP] = 1.0  # u replaces the controller's output
    MP, dist = pack_plant(sc)
    out = np.empty((K.N_SIGNALS, u.size))
    met = np.empty(K.N_RESULTS)
    F = np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX))
    XS = _state_array(MP, u.size)
    K.run_one(P, mv, np.ascontiguousarray(u), _token(None), out, met, F, MP, dist, XS)
    return SimulationResult(sc, out, {}, XS if XS.shape[0] else None)


def _as_disturbances(items: Sequence[Any]) -> tuple[Disturbance, ...]:
    if all(isinstance(d, Disturbance) for d in items):
        return tuple(items)
    return disturbances_from_list([d.to_dict() if isinstance(d, Disturbance) else d
                                   for d in items])


def _as_scenario(s: Scenario | dict[str, Any] | None) -> Scenario:
    if isinstance(s, Scenario):
        return s
    return Scenario.from_dict(s)


def _run_many(scenarios: Sequence[Scenario], keep: bool, budget: WorkBudget | None,
              cancel: CancelToken | None) -> tuple[np.ndarray, ...]:
    R = len(scenarios)
    packs = [pack(s, budget) for s in scenarios]
    max_moves = max(pk[1].shape[0] for pk in packs)
    P = np.stack([pk[0] for pk in packs])
    MV = np.zeros((R, max_moves, 4))
    NMV = np.empty(R, dtype=np.int64)
    for i, pk in enumerate(packs):
        MV[i, : pk[1].shape[0]] = pk[1]
        NMV[i] = pk[1].shape[0]
    NS = np.array([s.n_samples for s in scenarios], dtype=np.int64)
    plants = [pack_plant(s) for s in scenarios]
    return _run_packed(P, MV, NMV, NS, keep, cancel, plants)


def _run_packed(P: np.ndarray, MV: np.ndarray, NMV: np.ndarray, NS: np.ndarray, keep: bool,
                cancel: CancelToken | None,
                plants: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
                ) -> tuple[np.ndarray, ...]:
    R = P.shape[0]
    OUT = np.full((R, K.N_SIGNALS, int(NS.max())), np.nan) if keep else np.empty((1, 1, 1))
    MET = np.empty((R, K.N_RESULTS))
    FM = np.empty((R, K.N_LOOP_MAX, K.N_LOOP_MAX))
    plants = plants or [(np.empty(0), np.empty((0, 4)))] * R
    NMP = np.array([mp.size for mp, _ in plants], dtype=np.int64)
    ND = np.array([dist.shape[0] for _, dist in plants], dtype=np.int64)
    MPS = np.zeros((R, max(1, int(NMP.max()))))
    DIST = np.zeros((R, max(1, int(ND.max())), 4))
    for i, (mp, dist) in enumerate(plants):
        MPS[i, : mp.size] = mp
        DIST[i, : dist.shape[0]] = dist
    with _BATCH_LOCK:
        K.run_batch(P, MV, NMV, NS, _token(cancel), keep, OUT, MET, FM, MPS, NMP, DIST, ND)
    return OUT, MET, spectral_radius(FM, MET[:, K.M_LOOP_N]), NS


def simulate_batch(
    scenarios: Sequence[Scenario | dict[str, Any]],
    *,
    budget: WorkBudget | None = None,
    cancel: CancelToken | None = None,
) -> list[SimulationResult]:
    """Simulate many scenarios on all cores; identical (bit for bit) to `simulate` on each."""
    scs = [_as_scenario(s) for s in scenarios]
    if not scs:
        return []
    OUT, MET, SRAD, NS = _run_many(scs, True, budget, cancel)
    return [SimulationResult(s, OUT[i, :, : NS[i]], metrics_dict(MET[i], SRAD[i]))
            for i, s in enumerate(scs)]


def batch_metrics(
    scenarios: Sequence[Scenario | dict[str, Any]],
    *,
    budget: WorkBudget | None = None,
    cancel: CancelToken | None = None,
) -> list[dict[str, Any]]:
    """Metrics only of many runs (no signals kept): the fast path for sweeps. Equal to
    `simulate(s).metrics` for each."""
    scs = [_as_scenario(s) for s in scenarios]
    if not scs:
        return []
    _, MET, SRAD, _ = _run_many(scs, False, budget, cancel)
    return metrics_dicts(MET, SRAD)
