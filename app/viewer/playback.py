"""Runs and per-tab playback state: a run validated and thinned for playback, the sample a tab
shows at a given time, and one playback tick's work."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .scene import BEAM_POINTS, REST_POSE, ClientScene, Pose, make_pose
from .viser_internals import one_wakeup

__all__ = ["Run", "Tab", "Work", "due", "make_run", "pose_key", "push", "run_pose"]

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



def run_pose(run: Run, i: int, scale: float = 1.0) -> Pose:
    ref = None if run.theta_ref is None else float(run.theta_ref[i])
    w = None if run.deflection is None else run.deflection[i]
    return make_pose(float(run.theta_m[i]), float(run.theta_t[i]), ref, run.tip_mass, run.length,
                     w, scale=scale, t=float(run.t[i]))


@dataclass
class Tab:
    run: Run | None = None
    started: float = 0.0  # monotonic time of play()/replay()
    playing: bool = False  # False once the final frame was shown (or there is no run)
    last_index: int = -1  # index of the last pose sent to this tab's clients
    clients: dict[int, ClientScene] = field(default_factory=dict)
    touched: float = field(default_factory=time.monotonic)
    # the plots' cursor: the time asked last (one slot: latest wins, nothing queues while
    # hovering); the playback thread shows it at its next tick and then holds it
    seek: float | None = None
    held: int | None = None  # the sample held after a seek (None: the final one)
    scale: float = 1.0  # deflection exaggeration (ArmViewer.view)
    camera: str = "perspective"
    camera_seq: int = 0  # bumped by every camera preset asked (clients apply it once)
    dirty: bool = False  # the drawn frame must be pushed again (scale changed)
    last_shown: tuple[Any, ...] | None = None  # pose_key of the last pose pushed

    def seek_index(self, t: float) -> int:
        """The sample nearest to ``t`` (clamped to the run)."""
        assert self.run is not None
        ts = self.run.t
        i = int(np.searchsorted(ts, t, side="left"))
        if i <= 0:
            return 0
        if i >= ts.shape[0]:
            return int(ts.shape[0] - 1)
        return i - 1 if t - ts[i - 1] <= ts[i] - t else i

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

    def held_index(self) -> int:
        assert self.run is not None
        return self.run.n - 1 if self.held is None else self.held

    def pose_at(self, now: float) -> Pose:
        if self.run is None:
            return REST_POSE
        i, _ = self.index_at(now) if self.playing else (self.held_index(), True)
        return run_pose(self.run, i, self.scale)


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


class Work(tuple[Any, ...]):
    """One tab's frame in a tick: unpacks as ``(run, sample, scenes)`` (the run's ``sample``
    index for ``scenes``; run None: no run yet, the rest pose) and carries ``scale`` (the
    deflection drawn) and the camera preset those scenes have not applied yet (None: none)."""

    run: Run | None
    sample: int
    scenes: list[ClientScene]
    scale: float
    camera: str | None
    camera_seq: int

    def __new__(cls, run: Run | None, sample: int, scenes: list[ClientScene], scale: float = 1.0,
                camera: str | None = None, camera_seq: int = 0) -> Work:
        w = super().__new__(cls, (run, sample, scenes))
        w.run, w.sample, w.scenes = run, sample, scenes
        w.scale, w.camera, w.camera_seq = scale, camera, camera_seq
        return w


def pose_key(run: Run, i: int, scale: float = 1.0) -> tuple[Any, ...]:
    """Everything ``run_pose(run, i, scale)`` draws but its clock: equal keys, equal arms."""
    ref = None if run.theta_ref is None else float(run.theta_ref[i])
    w = None if run.deflection is None else run.deflection[i].tobytes()
    return (float(run.theta_m[i]), float(run.theta_t[i]), ref, run.tip_mass, run.length, w, scale)


def due(tabs: dict[str, Tab], active: set[str], now: float) -> list[Work]:
    """One tick's work (the caller holds the lock of ``tabs`` and ``active``): for every
    active tab whose drawn frame changed, the run, the sample to show and the tab's clients.
    The sample is the one at ``now`` of a playing run, or the one of the latest seek (which
    stops playback and is then held). A tab whose frame is final (the run's last sample, a seek,
    a held frame redrawn at a new scale) stops being active.

    While playing, an arm at rest (before a move starts, a run restarted every 100 ms by a drag,
    a settled hold) shows the same pose tick after tick: pushed once, not 30 times a second
    (its clock then shows the time that pose began). The final frame, a seek, a new scale or a
    camera preset is always pushed: the clock says which sample is held."""
    work = []
    for tab in list(active):
        st = tabs.get(tab)
        if st is None or not st.clients:
            active.discard(tab)
            continue
        camera = None
        scenes = list(st.clients.values())
        if any(getattr(sc, "camera_seq", st.camera_seq) != st.camera_seq for sc in scenes):
            camera = st.camera
        if st.run is None:
            if camera is not None:
                work.append(Work(None, 0, scenes, st.scale, camera, st.camera_seq))
            active.discard(tab)
            continue
        forced = st.dirty or camera is not None
        if st.seek is not None:
            st.held = st.seek_index(st.seek)
            st.seek = None
            st.playing = False
            forced = True
        if st.playing:
            i, final = st.index_at(now)
        else:
            i, final = st.held_index(), True
        if i != st.last_index or forced:
            st.last_index = i
            key = pose_key(st.run, i, st.scale)
            if forced or final or key != st.last_shown:  # the final frame's clock: the end
                st.last_shown = key
                st.dirty = False
                work.append(Work(st.run, i, scenes, st.scale, camera, st.camera_seq))
        if final:
            st.playing = False
            active.discard(tab)
    return work


def push(work: list[Work]) -> int:
    """Send one tick's poses (outside the lock); the number of client frames pushed. The whole
    tick is one atomic window per client, flushed with one wake-up of viser's loop."""
    pushed = 0
    live = [[sc for sc in w.scenes if sc.alive()] for w in work]  # the gone: their callback drops them
    with one_wakeup(sc.client for scenes in live for sc in scenes):
        for w, scenes in zip(work, live, strict=True):
            pose = REST_POSE if w.run is None else run_pose(w.run, w.sample, w.scale)
            for scene in scenes:
                try:
                    scene.apply(pose)
                    if w.camera is not None and scene.camera_seq != w.camera_seq:
                        scene.set_camera(w.camera, w.camera_seq)
                    pushed += 1
                except Exception:  # a client torn down under us
                    pass
    return pushed
