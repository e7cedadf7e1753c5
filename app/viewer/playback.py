"""Per-tab playback state: the sample a tab shows at a given time, and one playback tick's work
(a run validated and thinned for playback is app/armrun.py's `Run`, re-exported here)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..armrun import Run, make_run
from .scene import REST_POSE, ClientScene, Pose, make_pose
from .viser_internals import one_wakeup

__all__ = ["Run", "Tab", "Work", "due", "make_run", "pose_key", "push", "run_pose"]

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
