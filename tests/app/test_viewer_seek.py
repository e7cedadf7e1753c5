"""The 3D arm follows a cursor (ArmViewer.seek / view, and the stream's seek/view commands),
end to end on a real viser server behind the bridge, read by a headless viser client: the
sample shown is the one nearest the time asked, a burst of seeks costs at most one frame per
playback tick (latest wins), the deflection is drawn `scale` times SPEC 6's, camera presets
move the client's camera, and bad commands name their field."""

from __future__ import annotations

import asyncio
import re
import secrets
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from app.viewer import ArmViewer
from app.viewer.commands import view_command
from app.viewer.playback import make_run, run_pose
from app.viewer.scene import CAMERA_PRESETS, clock_text
from app.viewer.viser_internals import one_wakeup
from tests.support.servers import viewer_app
from tests.support.viser_client import ViserTestClient, hub_angle

pytestmark = pytest.mark.timeout(240)
CLOCK = re.compile(r"t = (-?[0-9.]+) s")


@pytest.fixture(scope="module")
def live() -> Iterator[tuple[ArmViewer, str, int]]:
    with viewer_app() as x:
        yield x


def a_run(n: int = 501) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    theta_m = 3 * t**2 - 2 * t**3
    theta_t = theta_m - 0.03 * np.sin(np.pi * t)  # bent by up to 0.03 rad mid-run
    return {"t": t, "theta_m": theta_m, "theta_t": theta_t, "theta_t_ref": np.ones(n)}


def shown(c: ViserTestClient) -> tuple[float, float, np.ndarray]:
    """The time on the client's clock, its hub angle and its beam points (hub frame)."""
    clock = c.own("/clock")
    hub = c.own("/arm")
    beam = c.own("/arm/beam")
    assert clock is not None and hub is not None and beam is not None
    m = CLOCK.search(clock.props["text"])
    assert m
    return float(m.group(1)), hub_angle(hub.wxyz), np.asarray(beam.props["points"]).reshape(-1, 3)


def clock_of(c: ViserTestClient) -> str:
    node = c.own("/clock")
    return "" if node is None else str(node.props.get("text", ""))


async def client(port: int, tab: str) -> ViserTestClient:
    c = await ViserTestClient(f"ws://127.0.0.1:{port}/viser/ws/{tab}").connect()
    await c.wait_for(lambda: c.own("/clock") is not None and c.own("/arm/beam") is not None, 30, "own arm")
    return c


def test_seek_shows_the_nearest_sample_drawn_at_scale(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _, port = live
    tab = secrets.token_urlsafe(9)
    r = a_run()

    async def go() -> None:
        c = await client(port, tab)
        try:
            viewer.play(tab, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"], length=0.5)
            await c.wait_for(lambda: shown(c)[0] == 1.0, 30, "the run played to its end")
            assert viewer.seek(tab, 0.5009)  # between samples 250 (0.500) and 251 (0.502)
            await c.wait_for(lambda: shown(c)[0] == 0.5, 30, "the sample nearest 0.5009 s")
            _, hub, beam = shown(c)
            i = 250
            assert hub == pytest.approx(r["theta_m"][i], abs=1e-9)
            # SPEC 6: w(L) = (theta_m - theta_t) L, trailing the hub (hub-frame y = -w)
            want = -(r["theta_m"][i] - r["theta_t"][i]) * 0.5
            assert beam[-1, 1] == pytest.approx(want, rel=1e-6)
            assert viewer.shown(tab) == {"t": 0.5, "index": 250, "scale": 1.0, "camera": "perspective",
                                         "playing": False}
            viewer.view(tab, scale=20)
            await c.wait_for(lambda: "×20" in clock_of(c), 30, "the scaled frame")
            _, _, beam20 = shown(c)
            assert beam20[-1, 1] == pytest.approx(20 * want, rel=1e-6)
            assert beam20[:, 0] == pytest.approx(beam[:, 0])  # along the beam: unchanged
            tip = c.own("/arm/tip")
            assert tip is not None and tip.position[1] == pytest.approx(20 * want, rel=1e-6)
            # a client connecting now sees the held sample at the tab's scale
            c2 = await client(port, tab)
            try:
                t2, _, b2 = shown(c2)
                assert t2 == 0.5 and b2[-1, 1] == pytest.approx(20 * want, rel=1e-6)
            finally:
                await c2.close()
            # replay plays from the start again (the seek is let go)
            assert viewer.replay(tab)
            await c.wait_for(lambda: shown(c)[0] < 0.4, 30, "replay from the start")
            await c.wait_for(lambda: shown(c)[0] == 1.0, 30, "replay to the end")
        finally:
            await c.close()

    asyncio.run(asyncio.wait_for(go(), 120))


def test_a_change_below_visers_tolerance_still_reaches_the_client(live: tuple[ArmViewer, str, int]) -> None:
    """The last two samples of a settled run differ by a few microradians: viser's own setters
    drop a change within np.allclose (rtol 1e-5), which left the arm one sample short of its
    final frame. Every changed pose goes out exactly: hub, tip and reference."""
    viewer, _, port = live
    tab = secrets.token_urlsafe(9)
    n = 101
    t = np.linspace(0.0, 0.2, n)
    theta_m = np.full(n, 0.8)
    theta_m[-1] += 4e-6
    theta_t = theta_m - 0.01
    theta_t[-1] -= 3e-6  # the tip angle (and so the tip's position) changes a little too
    ref = np.ones(n)
    ref[-1] += 2e-6

    kept = make_run(t, theta_m, theta_t, ref, 0.03, 0.5)
    poses = {i: run_pose(kept, i) for i in (n - 2, n - 1)}

    def exactly(c: ViserTestClient, i: int) -> bool:
        hub, ghost, tip = c.own("/arm"), c.own("/ghost"), c.own("/arm/tip")
        if hub is None or ghost is None or tip is None:
            return False
        pose = poses[i]
        return (tuple(hub.wxyz) == pose.hub_wxyz and tuple(ghost.wxyz) == pose.ref_wxyz
                and tuple(tip.position) == pose.tip)

    async def go() -> None:
        c = await client(port, tab)
        try:
            viewer.play(tab, t, theta_m, theta_t, ref)
            assert viewer.seek(tab, float(t[-2]))
            await c.wait_for(lambda: exactly(c, n - 2), 30, "the sample before the last")
            assert viewer.seek(tab, float(t[-1]))
            await c.wait_for(lambda: exactly(c, n - 1), 30, "the last sample, exactly")
            assert abs(hub_angle(c.own("/arm").wxyz) - theta_m[-1]) < 1e-12  # type: ignore[union-attr]
        finally:
            await c.close()

    asyncio.run(asyncio.wait_for(go(), 120))


def test_a_burst_of_seeks_costs_at_most_a_frame_per_tick(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _, port = live
    tab = secrets.token_urlsafe(9)
    r = a_run()

    async def go() -> None:
        c = await client(port, tab)
        try:
            viewer.play(tab, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
            await c.wait_for(lambda: shown(c)[0] == 1.0, 30, "the run played to its end")
            frames0 = viewer.stats()["frames"]
            updates0 = len(c.updates("/arm/beam", "SceneNodeUpdateMessage"))
            for k in range(2000):  # a cursor sweeping back and forth, far faster than 30 Hz
                assert viewer.seek(tab, (k % 500) * 0.002)
            last = (1999 % 500) * 0.002
            await c.wait_for(lambda: abs(shown(c)[0] - last) < 1e-9, 30, "the last seek")
            ticks = viewer.stats()["frames"] - frames0
            beam_updates = len(c.updates("/arm/beam", "SceneNodeUpdateMessage")) - updates0
            assert beam_updates <= ticks + 1 < 2000, (beam_updates, ticks)
            with viewer._lock:
                st = viewer._tabs[tab]
                assert st.seek is None and not st.playing  # nothing left waiting
        finally:
            await c.close()

    asyncio.run(asyncio.wait_for(go(), 120))


def test_camera_presets_move_the_clients_camera(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _, port = live
    tab = secrets.token_urlsafe(9)

    def camera() -> Any:
        with viewer._lock:
            scenes = list(viewer._tabs[tab].clients.values())
        assert len(scenes) == 1
        return scenes[0].client.camera

    async def go() -> None:
        c = await client(port, tab)
        try:
            viewer.view(tab, camera="top")  # no run yet: the camera moves all the same
            pos, look, _ = CAMERA_PRESETS["top"]
            await c.wait_for(lambda: np.allclose(camera().position, pos), 30, "the top view")
            assert np.allclose(camera().look_at, look)
            viewer.view(tab, camera="perspective")
            pos, look, _ = CAMERA_PRESETS["perspective"]
            await c.wait_for(lambda: np.allclose(camera().position, pos), 30, "the perspective view")
            assert np.allclose(camera().look_at, look)
        finally:
            await c.close()

    asyncio.run(asyncio.wait_for(go(), 120))


@pytest.mark.parametrize(("msg", "field"), [
    ({"type": "seek"}, "t"),
    ({"type": "seek", "t": "soon"}, "t"),
    ({"type": "seek", "t": float("nan")}, "t"),
    ({"type": "seek", "t": True}, "t"),
    ({"type": "view", "scale": 0.5}, "scale"),
    ({"type": "view", "scale": 51}, "scale"),
    ({"type": "view", "camera": "side"}, "camera"),
    ({"type": "view", "zoom": 2}, "zoom"),
])
def test_bad_view_commands_name_their_field(msg: dict[str, Any], field: str) -> None:
    viewer = ArmViewer()  # not started: validation needs no server
    err = view_command(viewer, "tab1", msg)
    assert err is not None and err.field == field and err.detail.startswith(field), err
    assert view_command(None, "tab1", {"type": "seek", "t": 1.0}) is not None  # no 3D view here
    assert view_command(viewer, "tab1", {"type": "seek", "t": 1.0}) is None  # no run yet: nothing to show
    assert view_command(viewer, "tab1", {"type": "view", "scale": 50, "camera": "top"}) is None


def test_clock_says_when_the_bend_is_exaggerated() -> None:
    assert clock_text(1.234, 1.0) == "t = 1.234 s"
    assert clock_text(0.5, 10.0) == "t = 0.500 s · bend ×10 (exaggerated)"


class _CountingLoop:
    """viser's event loop, counting the wake-ups (call_soon_threadsafe) sent to it."""

    def __init__(self, loop: Any) -> None:
        self.loop, self.wakeups = loop, 0

    def call_soon_threadsafe(self, *args: Any) -> Any:
        self.wakeups += 1
        return self.loop.call_soon_threadsafe(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.loop, name)


def test_a_tick_for_many_clients_wakes_visers_loop_once(live: tuple[ArmViewer, str, int]) -> None:
    """Each client's own atomic window ends with a wake-up of viser's thread, which then fights
    the pushing thread for the GIL; a playback tick groups every client's window and wakes the
    loop once. Every client still gets its pose. (These tabs never play: the playback thread
    does not touch their buffers while the test counts.)"""
    viewer, _, port = live
    tabs = [secrets.token_urlsafe(9) for _ in range(3)]
    r = a_run()
    run = make_run(r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"], 0.03, 0.5)
    pose = run_pose(run, 400)

    async def go() -> tuple[int, list[float]]:
        cs = [await client(port, tab) for tab in tabs]
        try:
            scenes = [sc for tab in tabs for sc in viewer._tabs[tab].clients.values()]
            assert len(scenes) == 3
            bufs = [sc.client._websock_connection.get_message_buffer() for sc in scenes]
            counting = _CountingLoop(bufs[0].event_loop)
            for b in bufs:
                b.event_loop = counting  # type: ignore[assignment]
            try:
                with one_wakeup(sc.client for sc in scenes):
                    for sc in scenes:
                        sc.apply(pose)  # each apply opens (and closes) its own window inside
            finally:
                for b in bufs:
                    b.event_loop = counting.loop
            for c in cs:
                await c.wait_for(lambda c=c: c.own("/arm") is not None
                                 and tuple(c.own("/arm").wxyz) == pose.hub_wxyz, 30, "the pose")
            return counting.wakeups, [hub_angle(c.own("/arm").wxyz) for c in cs]  # type: ignore[union-attr]
        finally:
            for c in cs:
                await c.close()

    wakeups, angles = asyncio.run(asyncio.wait_for(go(), 120))
    assert wakeups == 1
    assert all(abs(a - r["theta_m"][400]) < 1e-9 for a in angles)
