"""A run as the 3D arm plays it: validated, thinned if long, the truer arm's bend summed from
its modes. No viser here: a worker process builds a stream run's `Run` (app/workers.py), so
the event loop only stores it (issue 13), and the viewer (app/viewer/) draws it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["BEAM_POINTS", "Run", "as_series", "finite_prefix", "make_run", "thin"]

# samples of the beam sent per frame (a cubic: 17 points are plenty; four modes have at most
# 3.5 half waves: still 4+ points per half wave)
BEAM_POINTS = 17

# run storage: long runs are thinned to at most this many samples (>= 1/120 s apart)
_KEEP_ALL_SAMPLES = 4096
_MAX_KEPT_SAMPLES = 16384
_MIN_KEPT_DT = 1.0 / 120.0


@dataclass(frozen=True)
class Run:
    """A run to play.

    Attributes
    ----------
    t : ndarray
        Sample times [s], non-decreasing.
    theta_m, theta_t, theta_ref : ndarray
        Hub, tip and tip-reference angles [rad] (no reference: None).
    tip_mass, length : float
        Payload [kg] and beam length [m] the arm is drawn with.
    deflection : ndarray or None
        The truer arm's w(x) [m] on BEAM_POINTS points, (n, BEAM_POINTS) (SPEC 8); None for the
        paper's one-mode cubic.
    """

    t: np.ndarray  # float64, non-decreasing
    theta_m: np.ndarray  # float64
    theta_t: np.ndarray
    theta_ref: np.ndarray | None
    tip_mass: float
    length: float
    deflection: np.ndarray | None = None  # (n, BEAM_POINTS) w(x) [m] of the truer arm (SPEC 8)

    @property
    def n(self) -> int:
        return int(self.t.shape[0])


def as_series(name: str, value: Any, n: int | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not an array of numbers") from exc
    if arr.ndim == 0 and n is not None:  # a constant (e.g. a fixed reference)
        arr = np.full(n, float(arr))
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be one-dimensional, got shape {arr.shape}")
    if arr.shape[0] < 1:
        raise ValueError(f"{name}: empty")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name}: length {arr.shape[0]} differs from t ({n})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinity")
    return arr


def thin(t: np.ndarray) -> np.ndarray | None:
    """Indices to keep of a long run (None: keep all): the first sample at or after each point
    of a grid >= 1/120 s apart, plus the last one. Playback only needs ~30 Hz."""
    n = t.shape[0]
    if n <= _KEEP_ALL_SAMPLES:
        return None
    span = float(t[-1] - t[0])
    dt = max(_MIN_KEPT_DT, span / (_MAX_KEPT_SAMPLES - 2))
    grid = t[0] + dt * np.arange(int(span / dt) + 1)
    idx = np.unique(np.minimum(np.searchsorted(t, grid, side="left"), n - 1))
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def make_run(t: Any, theta_m: Any, theta_t: Any, theta_t_ref: Any, tip_mass: float, length: float,
             modal: Any = None, shapes: Any = None) -> Run:
    """A validated run, thinned if long, in arrays of its own (the caller may reuse its
    buffers). modal (N, n) [m] and shapes (N, BEAM_POINTS) [-]: the truer arm's modal
    coordinates and mode shapes phi_i(x) on the drawn points (SPEC 8), the beam then bent as
    w = sum_i phi_i q_i. Raises ValueError naming the bad field."""
    t_arr = as_series("t", t, None)
    n = t_arr.shape[0]
    if n > 1 and bool((t_arr[1:] < t_arr[:-1]).any()):
        raise ValueError("t: must be non-decreasing")
    tm = as_series("theta_m", theta_m, n)
    tt = as_series("theta_t", theta_t, n)
    tr = None if theta_t_ref is None else as_series("theta_t_ref", theta_t_ref, n)
    try:
        mass = float(tip_mass)
        ln = float(length)
    except (TypeError, ValueError) as exc:
        raise ValueError("tip_mass/length: must be numbers") from exc
    if not (math.isfinite(mass) and mass >= 0.0):
        raise ValueError("tip_mass: must be a finite number >= 0")
    if not (math.isfinite(ln) and 0.0 < ln <= 10.0):
        raise ValueError("length: must be in (0, 10] m")
    defl = None if modal is None else _deflection(modal, shapes, n)
    keep = thin(t_arr)
    if keep is not None:
        t_arr, tm, tt = t_arr[keep], tm[keep], tt[keep]
        tr = None if tr is None else tr[keep]
        defl = None if defl is None else defl[keep]
    else:  # own copies: the caller may reuse its buffers
        t_arr, tm, tt = t_arr.copy(), tm.copy(), tt.copy()
        tr = None if tr is None else tr.copy()
    return Run(t_arr, tm, tt, tr, mass, ln, defl)


def _deflection(modal: Any, shapes: Any, n: int) -> np.ndarray:
    """w(x_j, t_k) = sum_i q_i(t_k) phi_i(x_j), (n, BEAM_POINTS)."""
    try:
        q = np.asarray(modal, dtype=np.float64)
        ph = np.asarray(shapes, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("modal/shapes: not arrays of numbers") from exc
    if q.ndim != 2 or q.shape[1] != n or q.shape[0] < 1 or q.shape[0] > 4:
        raise ValueError(f"modal: must be (1..4 modes, {n} samples), got {q.shape}")
    if ph.shape != (q.shape[0], BEAM_POINTS):
        raise ValueError(f"shapes: must be ({q.shape[0]}, {BEAM_POINTS}), got {ph.shape}")
    if not (np.isfinite(q).all() and np.isfinite(ph).all()):
        raise ValueError("modal: contains NaN or infinity")
    return q.T @ ph


def finite_prefix(*series: np.ndarray) -> int:
    """Samples before the first non-finite one in any of ``series`` (a diverged run ends in NaN:
    the simulator stops past 1e6 rad; the viewer plays the finite part)."""
    finite = np.logical_and.reduce([np.isfinite(a) for a in series])
    return len(finite) if finite.all() else int(np.argmin(finite))
