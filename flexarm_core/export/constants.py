"""The numbers an exported controller needs, taken from exactly what the simulator runs.

Every constant is the same IEEE double the compiled loop uses (the same expressions, the same
discrete coefficients), so the generated code reproduces the simulated voltages sample for
sample, not merely to a tolerance.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenario import Scenario
from ..simulator import K, pack

__all__ = ["ControllerConstants", "controller_constants", "sigma_table"]


def sigma_table() -> tuple[tuple[float, ...], ...]:
    """Ascending coefficients of the rest-to-rest polynomial sigma(s) = 126 s^5 - 420 s^6 +
    540 s^7 - 315 s^8 + 70 s^9 and of its derivatives up to order 4 (row k: d^k sigma / ds^k),
    the compiled loop's table; every entry is an integer, exact in any float format."""
    rows = [[0.0] * 10 for _ in range(5)]
    rows[0][5:] = [126.0, -420.0, 540.0, -315.0, 70.0]
    for k in range(1, 5):
        for j in range(9):
            rows[k][j] = rows[k - 1][j + 1] * (j + 1)
    return tuple(tuple(r) for r in rows)


@dataclass(frozen=True)
class ControllerConstants:
    """Everything the exported controller computes with, in SI units.

    Parameters
    ----------
    sample_time : float
        Control period Ts [s]; the step function must be called every Ts.
    w2 : float
        omega_0^2 the design assumes, c / (m_design L^2) [rad^2/s^2].
    A, B : float
        Motor gain k / (n J) [rad / (V s^2)] and pole nu / J [1/s].
    stiffness : float
        Beam stiffness c [N m] of the tip estimate theta_t_hat = theta_m - Gamma / c.
    kn : float
        k n [N m / V]: the compensation is Gamma / (k n) [V].
    voltage_limit : float
        u_max [V].
    bo, ao : tuple of float
        Outer discrete controller, numerator and denominator in z^-1, ao[0] = 1 (length 2).
    bi, ai : tuple of float
        Inner discrete controller (length 3), ai[0] = 1.
    anti_windup : bool
        Condition the inner controller on the voltage actually applied.
    computation_delay : int
        0: u_k is applied over [t_k, t_k+1); 1: over [t_k+1, t_k+2).
    moves : tuple of (from, to, start, duration)
        The reference's moves [rad, rad, s, s].
    move_k_start, move_k_done : tuple of int
        Per move, the first sample k whose normalised time (k Ts - start) / duration is > 0,
        and the first whose is >= 1, evaluated in the same double arithmetic as the compiled
        loop; the exported code branches on these integers, so its choice of polynomial or
        hold is the simulator's, and a float build cannot flip it.
    k_freeze : int
        From this sample on every move is over: the counter stops there (no overflow on a rig
        that runs for months) and the reference holds.
    gamma, alpha : tuple of float
        Continuous gains (gamma_2, gamma_1, gamma_0) and (alpha_3, ..., alpha_0), for comments.
    outer_pole, inner_pole, design_tip_mass : float
        The design's a [rad/s], p [rad/s] and assumed tip mass [kg].
    discretization : str
        The c2d method of both loops.
    scenario : dict
        The scenario it came from (its JSON form).
    digest : str
        First 16 hex digits of the SHA-256 of the scenario's canonical JSON.
    version : str
        flexarm version that generated it.
    """

    sample_time: float
    w2: float
    A: float
    B: float
    stiffness: float
    kn: float
    voltage_limit: float
    bo: tuple[float, float]
    ao: tuple[float, float]
    bi: tuple[float, float, float]
    ai: tuple[float, float, float]
    anti_windup: bool
    computation_delay: int
    moves: tuple[tuple[float, float, float, float], ...]
    move_k_start: tuple[int, ...]
    move_k_done: tuple[int, ...]
    k_freeze: int
    gamma: tuple[float, float, float]
    alpha: tuple[float, float, float, float]
    outer_pole: float
    inner_pole: float
    design_tip_mass: float
    discretization: str
    scenario: dict[str, Any]
    digest: str
    version: str


def _first_k(pred: Any, guess: float) -> int:
    """Smallest k >= 0 with pred(k), for a pred that is monotone in k (false, then true)."""
    k = max(0, int(math.floor(guess)) - 2)
    while k > 0 and pred(k - 1):
        k -= 1
    while not pred(k):
        k += 1
    return k


def controller_constants(scenario: Scenario) -> ControllerConstants:
    """The exported controller's constants for `scenario` (what `simulate` runs with).

    The design vector comes from the compiled loop's own design routine on the simulator's
    own parameter vector, so each coefficient is the double the simulation used.
    """
    from .. import __version__  # here: the package imports this module while it initialises

    P, mv = pack(scenario)
    d = np.empty(K.N_DESIGN)
    K.design_from_params(P, d)
    h = float(P[K.P_TS])
    moves = tuple((float(r[0]), float(r[1]), float(r[2]), float(r[3])) for r in mv)
    k_start: list[int] = []
    k_done: list[int] = []
    for _, _, start, dur in moves:
        # s = (k h - start) / dur: monotone in k in floating point too (every step rounds
        # monotonically), so a search finds the loop's exact switching samples
        k_start.append(_first_k(lambda k, st=start, du=dur: (k * h - st) / du > 0.0, start / h))
        k_done.append(_first_k(lambda k, st=start, du=dur: (k * h - st) / du >= 1.0,
                               (start + dur) / h))
    sc_dict = scenario.to_dict()
    canon = json.dumps(sc_dict, sort_keys=True, separators=(",", ":"))
    co = scenario.controller

    def g(slot: int) -> float:
        return float(d[slot])

    return ControllerConstants(
        sample_time=h, w2=g(K.D_W2), A=g(K.D_A), B=g(K.D_B), stiffness=float(P[K.P_C]),
        # the loop divides by (P[P_KMOT] * P[P_N]): the same product, the same double
        kn=float(P[K.P_KMOT]) * float(P[K.P_N]), voltage_limit=float(P[K.P_UMAX]),
        bo=(g(K.D_BO0), g(K.D_BO1)), ao=(1.0, g(K.D_AO1)),
        bi=(g(K.D_BI0), g(K.D_BI1), g(K.D_BI2)), ai=(1.0, g(K.D_AI1), g(K.D_AI2)),
        anti_windup=bool(P[K.P_ANTI_WINDUP] != 0.0),
        computation_delay=int(P[K.P_DELAY]),
        moves=moves, move_k_start=tuple(k_start), move_k_done=tuple(k_done),
        k_freeze=max(k_done),
        gamma=(g(K.D_GAMMA2), g(K.D_GAMMA1), g(K.D_GAMMA0)),
        alpha=(g(K.D_ALPHA3), g(K.D_ALPHA2), g(K.D_ALPHA1), g(K.D_ALPHA0)),
        outer_pole=co.outer_pole, inner_pole=co.inner_pole, design_tip_mass=co.design_tip_mass,
        discretization=co.discretization,
        scenario=sc_dict, digest=hashlib.sha256(canon.encode()).hexdigest()[:16],
        version=__version__,
    )
