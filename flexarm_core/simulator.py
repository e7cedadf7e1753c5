"""Run scenarios through the compiled sampled-data loop."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kernel as _kernel
from . import kernel_modal as _kernel_modal
from .design import GPIDesign, design_gpi
from .disturbances import Disturbance, disturbances_array, disturbances_from_list
from .modal_plant import modal_plant
from .params import PlantParams
from .reference import Move, Reference
from .scenario import MAX_SAMPLES, Scenario

K: Any = _kernel  # numba dispatchers, untyped for mypy
KM: Any = _kernel_modal

SIGNALS = ("t", "theta_t_ref", "theta_t", "theta_m_ref", "theta_mr", "theta_m", "error", "u",
           "gamma")
METRICS = ("max_abs_error", "rms_error", "final_error", "overshoot", "settling_time",
           "peak_voltage", "saturated_fraction", "peak_torque")
METRIC_UNITS = {"max_abs_error": "rad", "rms_error": "rad", "final_error": "rad",
                "overshoot": "%", "settling_time": "s", "peak_voltage": "V",
                "saturated_fraction": "-", "peak_torque": "N m", "spectral_radius": "-"}

# numba's default (workqueue) threading layer must not be entered from two threads at once
_BATCH_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One run: the signals of SPEC 4, one sample per control period, and its metrics.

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
    metrics : dict
        SPEC 4 metrics (None where undefined), plus ``stable``, ``spectral_radius`` and
        ``diverged``.
    plant_state : ndarray or None
        The modal plant's state X = [theta, q_1..q_N, theta', q_1'..q_N'] per sample
        (2 (N + 1), n) [rad, m, rad/s, m/s]; None for the paper's one-mode kernel.
    """

    scenario: Scenario
    signals: np.ndarray = field(repr=False)  # (9, n) in SIGNALS order
    metrics: dict[str, Any]
    plant_state: np.ndarray | None = field(default=None, repr=False)

    @property
    def modal(self) -> np.ndarray:
        """Modal coordinates q_i per sample (N, n) [m]: from the modal plant's state, or for
        the paper's beam the tip deflection L (theta_t - theta_m) (its one shape has
        phi(L) = 1)."""
        if self.plant_state is not None:
            nq = self.plant_state.shape[0] // 2
            return self.plant_state[1:nq]
        i_t, i_m = SIGNALS.index("theta_t"), SIGNALS.index("theta_m")
        return (self.scenario.plant.length * (self.signals[i_t] - self.signals[i_m]))[None, :]

    def __getattr__(self, name: str) -> np.ndarray:
        if name in SIGNALS:
            return self.signals[SIGNALS.index(name)]
        raise AttributeError(name)

    def as_dict(self) -> dict[str, Any]:
        """Signals as lists plus metrics (JSON-ready; NaN becomes None)."""
        out: dict[str, Any] = {name: _clean(self.signals[i]) for i, name in enumerate(SIGNALS)}
        out["metrics"] = dict(self.metrics)
        return out


def _clean(a: np.ndarray) -> list[float | None]:
    if np.isfinite(a).all():
        return a.tolist()
    return [None if not np.isfinite(v) else float(v) for v in a]


def pack(scenario: Scenario, design: GPIDesign | None = None) -> tuple[np.ndarray, ...]:
    """Scenario -> (params, bo, ao, bi, ai, moves) in the compiled loop's format."""
    pl, co, se = scenario.plant, scenario.controller, scenario.sensors
    d = design or design_gpi(pl, co, scenario.sample_time)
    bo, ao, bi, ai = d.discrete_coefficients()
    mv = scenario.reference.as_array()
    if mv.shape[0] == 0:  # no move: the tip held at its initial angle (a move of zero size)
        mv = np.array([[scenario.reference.initial, scenario.reference.initial, 0.0, 1.0]])
    p = np.array([
        pl.motor_inertia, pl.viscous_friction, pl.motor_constant, pl.gear_ratio, pl.length,
        pl.stiffness, pl.tip_mass, pl.coulomb_friction, pl.voltage_limit, scenario.sample_time,
        se.encoder_resolution, d.w2, float(co.anti_windup), 0.0,
    ])
    return p, bo, ao, bi, ai, mv


def spectral_radius(F: np.ndarray) -> np.ndarray:
    """Largest |eigenvalue| of one (7, 7) or a stack (R, 7, 7) of closed-loop matrices."""
    with np.errstate(invalid="ignore"):
        if not np.isfinite(F).all():
            out = np.full(F.shape[:-2], np.inf)
            ok = np.isfinite(F).all(axis=(-1, -2))
            if ok.any():
                out[ok] = np.abs(np.linalg.eigvals(F[ok])).max(axis=-1)
            return out
        return np.abs(np.linalg.eigvals(F)).max(axis=-1)


def metrics_dict(met: np.ndarray, srad: float, diverged: bool) -> dict[str, Any]:
    out: dict[str, Any] = {
        name: (None if not np.isfinite(met[i]) else float(met[i])) for i, name in enumerate(METRICS)
    }
    out["stable"] = bool(srad < 1.0)
    out["spectral_radius"] = float(srad) if np.isfinite(srad) else None
    out["diverged"] = bool(diverged)
    return out


def simulate(scenario: Scenario | dict[str, Any] | None = None) -> SimulationResult:
    """Simulate one scenario (a `Scenario`, a dict in the JSON form, or None for the defaults).

    Releases the GIL while it runs, so threads simulate in parallel.
    """
    sc = _as_scenario(scenario)
    if _needs_modal(sc):
        return _simulate_modal(sc)
    p, bo, ao, bi, ai, mv = pack(sc)
    n = sc.n_samples
    out = np.empty((K.N_SIGNALS, n))
    noise = K.noise_sequence(sc.sensors.seed, n, sc.sensors.torque_noise)
    mvc = [np.ascontiguousarray(mv[:, j]) for j in range(4)]
    diverged = K.run_loop(p, bo, ao, bi, ai, *mvc, noise, np.empty(0), out)
    met = np.empty(K.N_METRICS)
    j = K.metrics_move(mv)
    K.compute_metrics(out, mv[j, 0], mv[j, 1], mv[j, 2], p[8], met)
    srad = float(spectral_radius(K.sampled_loop_matrix(p, bo, ao, bi, ai)))
    return SimulationResult(sc, out, metrics_dict(met, srad, diverged))


def _needs_modal(sc: Scenario) -> bool:
    return not sc.plant.paper_beam or bool(sc.disturbances)


def _simulate_modal(sc: Scenario, u_open: np.ndarray | None = None) -> SimulationResult:
    """The modal plant of SPEC 8 (beam mass, N modes, damping, loads) in its compiled loop."""
    p, bo, ao, bi, ai, mv = pack(sc)
    mp = modal_plant(sc.plant, sc.sample_time)
    n = sc.n_samples if u_open is None else u_open.size
    out = np.empty((K.N_SIGNALS, n))
    states = np.empty((mp.A.shape[0], n))
    noise = K.noise_sequence(sc.sensors.seed, n, sc.sensors.torque_noise)
    mvc = [np.ascontiguousarray(mv[:, j]) for j in range(4)]
    if u_open is not None:
        p[13] = 1.0
    dist = disturbances_array(sc.disturbances)
    diverged = KM.run_loop_modal(p, bo, ao, bi, ai, *mvc, noise,
                                 np.empty(0) if u_open is None else u_open, dist,
                                 *mp.kernel_args(), out, states)
    if u_open is not None:
        return SimulationResult(sc, out, {}, states)
    met = np.empty(K.N_METRICS)
    j = K.metrics_move(mv)
    K.compute_metrics(out, mv[j, 0], mv[j, 1], mv[j, 2], p[8], met)
    F = KM.modal_loop_matrix(p, bo, ao, bi, ai, mp.Eh, mp.ytht, mp.ygam)
    srad = float(spectral_radius(F))
    return SimulationResult(sc, out, metrics_dict(met, srad, diverged), states)


def simulate_open_loop(
    u: np.ndarray, plant: PlantParams | None = None, sample_time: float = 0.002,
    disturbances: Sequence[Any] = (),
) -> SimulationResult:
    """Drive the true plant (friction included) with a voltage sequence u [V], one value per
    sample held over it (ZOH), no controller; the arm starts at rest at 0. `disturbances`
    (`Disturbance` objects or their dicts) act as in a scenario.

    The reference signals of the result are zero and its metrics empty.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 1 or u.size < 2 or u.size > MAX_SAMPLES or not np.isfinite(u).all():
        raise ValueError(f"u must be 2 to {MAX_SAMPLES} finite voltages, got shape {u.shape}")
    sc = Scenario(plant=plant or PlantParams(), sample_time=sample_time,
                  duration=(u.size - 1) * sample_time * (1 + 1e-12),
                  reference=Reference((Move(to=0.0, start=0.0, duration=1.0),)),
                  disturbances=_as_disturbances(disturbances))
    if _needs_modal(sc):
        return _simulate_modal(sc, u)
    p, bo, ao, bi, ai, mv = pack(sc)
    p[13] = 1.0  # open loop: u_open replaces the controller's output
    out = np.empty((K.N_SIGNALS, u.size))
    mvc = [np.ascontiguousarray(mv[:, j]) for j in range(4)]
    K.run_loop(p, bo, ao, bi, ai, *mvc, np.empty(0), u, out)
    return SimulationResult(sc, out, {})


def _as_disturbances(items: Sequence[Any]) -> tuple[Disturbance, ...]:
    if all(isinstance(d, Disturbance) for d in items):
        return tuple(items)
    return disturbances_from_list([d.to_dict() if isinstance(d, Disturbance) else d
                                   for d in items])


def _as_scenario(s: Scenario | dict[str, Any] | None) -> Scenario:
    if isinstance(s, Scenario):
        return s
    return Scenario.from_dict(s)


def _run_many(scenarios: Sequence[Scenario], keep: bool) -> tuple[np.ndarray, ...]:
    R = len(scenarios)
    packs = [pack(s) for s in scenarios]
    max_moves = max(pk[5].shape[0] for pk in packs)
    P = np.stack([pk[0] for pk in packs])
    BO, AO, BI, AI = (np.stack([pk[j] for pk in packs]) for j in range(1, 5))
    MV = np.zeros((R, max_moves, 4))
    NMV = np.empty(R, dtype=np.int64)
    for i, pk in enumerate(packs):
        MV[i, : pk[5].shape[0]] = pk[5]
        NMV[i] = pk[5].shape[0]
    NS = np.array([s.n_samples for s in scenarios], dtype=np.int64)
    noise = np.array([s.sensors.torque_noise for s in scenarios])
    seeds = np.array([s.sensors.seed for s in scenarios], dtype=np.int64)
    OUT = np.full((R, K.N_SIGNALS, int(NS.max())), np.nan) if keep else np.empty((1, 1, 1))
    MET = np.empty((R, K.N_METRICS))
    FM = np.empty((R, 7, 7))
    DIV = np.zeros(R, dtype=np.bool_)
    with _BATCH_LOCK:
        K.run_batch(P, BO, AO, BI, AI, MV, NMV, NS, noise, seeds, keep, OUT, MET, FM, DIV)
    return OUT, MET, spectral_radius(FM), DIV, NS


def simulate_batch(scenarios: Sequence[Scenario | dict[str, Any]]) -> list[SimulationResult]:
    """Simulate many scenarios on all cores; identical to calling `simulate` on each."""
    scs = [_as_scenario(s) for s in scenarios]
    out: list[SimulationResult | None] = [None] * len(scs)
    fast = [i for i, s in enumerate(scs) if not _needs_modal(s)]
    if fast:
        OUT, MET, SRAD, DIV, NS = _run_many([scs[i] for i in fast], keep=True)
        for j, i in enumerate(fast):
            out[i] = SimulationResult(scs[i], OUT[j, :, : NS[j]],
                                      metrics_dict(MET[j], SRAD[j], DIV[j]))
    for i, s in enumerate(scs):
        if out[i] is None:  # the modal plant runs one by one (it releases the GIL)
            out[i] = _simulate_modal(s)
    return [r for r in out if r is not None]


def batch_metrics(scenarios: Sequence[Scenario | dict[str, Any]]) -> list[dict[str, Any]]:
    """Metrics only of many runs (no signals kept): the fast path for sweeps."""
    scs = [_as_scenario(s) for s in scenarios]
    out: list[dict[str, Any] | None] = [None] * len(scs)
    fast = [i for i, s in enumerate(scs) if not _needs_modal(s)]
    if fast:
        _, MET, SRAD, DIV, _ = _run_many([scs[i] for i in fast], keep=False)
        for j, i in enumerate(fast):
            out[i] = metrics_dict(MET[j], SRAD[j], DIV[j])
    for i, s in enumerate(scs):
        if out[i] is None:
            out[i] = _simulate_modal(s).metrics
    return [m for m in out if m is not None]
