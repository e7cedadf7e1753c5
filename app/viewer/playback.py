"""Runs and per-tab playback state: a run validated and thinned for playback, the sample a tab
shows at a given time, and one playback tick's work."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .scene import BEAM_POINTS, REST_POSE, ClientScene, Pose, make_pose

__all__ = ["Run", "Tab", "due", "make_run", "push", "run_pose"]

# run storage: long runs are thinned to at most this many samples (>= 1/120 s apart)
_KEEP_ALL_SAMPLES = 4096
_MAX_KEPT_SAMPLES = 16384
_MIN_KEPT_DT = 1.0 / 120.0


@dataclass(frozen=True)
class Run:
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



def run_pose(run: Run, i: int) -> Pose:
    ref = None if run.theta_ref is None else float(run.theta_ref[i])
    w = None if run.deflection is None else run.deflection[i]
    return make_pose(float(run.theta_m[i]), float(run.theta_t[i]), ref, run.tip_mass, run.length,
                     w)


@dataclass
class Tab:
    run: Run | None = None
    started: float = 0.0  # monotonic time of play()/replay()
    playing: bool = False  # False once the final frame was shown (or there is no run)
    last_index: int = -1  # index of the last pose sent to this tab's clients
    clients: dict[int, ClientScene] = field(default_factory=dict)
    touched: float = field(default_factory=time.monotonic)
    last_shown: tuple[Any, ...] | None = None  # what the last pushed pose was made of

    def index_at(self, now: float) -> tuple[int, bool]:
        """Sample shown at ``now`` (searchsorted on t of the wall-clock elapsed time since
        play()) and whether it is the final one."""
        assert self.run is not None
        run = self.run
        target = run.t[0] + (now - self.started)
        i = int(np.searchsorted(run.t, target, side="left"))
        if i >= run.n - 1:
            return run.n - 1, True
        return i, False

    def pose_at(self, now: float) -> Pose:
        if self.run is None:
            return REST_POSE
        i, _ = self.index_at(now) if self.playing else (self.run.n - 1, True)
        return run_pose(self.run, i)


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


def pose_key(run: Run, i: int) -> tuple[Any, ...]:
    """Everything ``run_pose(run, i)`` depends on: equal keys make equal poses."""
    ref = None if run.theta_ref is None else float(run.theta_ref[i])
    w = None if run.deflection is None else run.deflection[i].tobytes()
    return (float(run.theta_m[i]), float(run.theta_t[i]), ref, run.tip_mass, run.length, w)


def due(tabs: dict[str, Tab], active: set[str], now: float) -> list[tuple[Run, int, list[ClientScene]]]:
    """One tick's work (the caller holds the lock of ``tabs`` and ``active``): for every
    animating tab whose sample changed, the run, the sample index at ``now`` and the tab's
    clients. A tab reaching its final sample stops animating (the final frame is in this tick's
    work and then held)."""
    work = []
    for tab in list(active):
        st = tabs.get(tab)
        if st is None or st.run is None or not st.clients or not st.playing:
            active.discard(tab)
            continue
        i, final = st.index_at(now)
        if i != st.last_index:
            st.last_index = i
            # an arm at rest (before a move starts, a run restarted every 100 ms by a drag, a
            # settled hold) shows the same pose tick after tick: pushed once, not 30 times a second
            key = pose_key(st.run, i)
            if key != st.last_shown:
                st.last_shown = key
                work.append((st.run, i, list(st.clients.values())))
        if final:
            st.playing = False
            active.discard(tab)
    return work


def push(work: list[tuple[Run, int, list[ClientScene]]]) -> int:
    """Send one tick's poses (outside the lock); the number of client frames pushed."""
    pushed = 0
    for run, i, scenes in work:
        pose = run_pose(run, i)
        for scene in scenes:
            if not scene.alive():  # disconnected under us: its callback drops it
                continue
            try:
                scene.apply(pose)
                pushed += 1
            except Exception:  # a client torn down under us
                pass
    return pushed
