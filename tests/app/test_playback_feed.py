"""The 3D view's playback feed (app/viewer/playback.py `due`): a tab's clients get a pose only
when what it shows changes. A class dragging sliders restarts every tab's run every 100 ms, and
a run's arm sits at rest until its move starts (0.5 s): those ticks push nothing."""

from __future__ import annotations

import numpy as np

from app.viewer.playback import Tab, due, make_run, pose_key, run_pose


def _run(tip_mass: float = 0.03):
    t = np.arange(0, 1501) * 0.002
    moving = np.clip((t - 0.5) / 1.0, 0.0, 1.0)  # at rest until 0.5 s, then a ramp
    return make_run(t, moving, 0.9 * moving, moving, tip_mass, 0.5)


def _ticks(st: Tab, times: list[float]) -> list[int]:
    """Indices pushed at each tick time (st.started = 0)."""
    pushed = []
    for now in times:
        active = {"tab"}
        work = due({"tab": st}, active, now)
        pushed.extend(i for _, i, _ in work)
    return pushed


def test_an_arm_at_rest_is_pushed_once_and_a_moving_one_every_tick() -> None:
    st = Tab(run=_run(), started=0.0, playing=True, clients={1: object()})  # type: ignore[dict-item]
    rest = [k / 30 for k in range(1, 14)]  # 13 ticks at 30 Hz, all before the move (0.5 s)
    assert _ticks(st, rest) == [17]  # the first tick's sample; identical poses after it: none
    moving = [0.6 + k / 30 for k in range(10)]
    pushed = _ticks(st, moving)
    assert len(pushed) == 10 and pushed == sorted(set(pushed))  # each tick a new pose
    # a restart of the same run from rest differs from the pose shown last: pushed again
    st.started, st.playing, st.last_index = 10.0, True, -1
    assert len(_ticks(st, [10.0 + 1 / 30, 10.0 + 2 / 30])) == 1


def test_a_new_run_with_another_tip_mass_is_pushed_though_the_arm_is_at_rest() -> None:
    st = Tab(run=_run(0.03), started=0.0, playing=True, clients={1: object()})  # type: ignore[dict-item]
    assert len(_ticks(st, [0.1, 0.2])) == 1
    st.run, st.started, st.last_index = _run(0.08), 1.0, -1  # what play() does
    assert len(_ticks(st, [1.1, 1.2])) == 1  # the tip's size changed: one push, then none
    a, b = _run(0.03), _run(0.08)
    assert pose_key(a, 5) != pose_key(b, 5)
    assert run_pose(a, 5).tip_radius != run_pose(b, 5).tip_radius  # the key sees what the pose shows
