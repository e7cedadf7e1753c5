"""The 3D view (app.viewer.ArmViewer) end to end: a real FastAPI app served by uvicorn on loopback,
real viser behind it, and headless clients speaking viser's websocket protocol through the bridge.
No mocks. Every wait is on a condition with a generous bound; no assertion on how fast anything
runs (the figures are in benchmarks/bench_viewer.py). Real-time playback is checked by causality:
a frame never shows a sample later than the time elapsed since play(), and the final frame cannot
arrive before the run's duration has elapsed."""

from __future__ import annotations

import asyncio
import importlib.resources
import math
import os
import secrets
import socket
import threading
import time
import urllib.parse
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest
import websockets
import websockets.asyncio.client

from app.viewer import ArmViewer
from tests.support.servers import viewer_app
from tests.support.viser_client import SUBPROTOCOL, ViserTestClient, hub_angle, tip_angle
from tests.support.waiting import wait_until, wait_until_async

pytestmark = pytest.mark.timeout(240)

VISER_HTML = (importlib.resources.files("viser") / "client" / "build" / "index.html").read_bytes()


# ------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def live() -> Iterator[tuple[ArmViewer, str, int]]:
    with viewer_app() as x:
        yield x


def run(coro: Any, timeout: float = 120.0) -> Any:
    return asyncio.run(asyncio.wait_for(coro, timeout))


def new_tab() -> str:
    return secrets.token_urlsafe(9)


def make_run(duration: float = 1.0, final: float = 1.0, n: int = 501) -> dict[str, np.ndarray]:
    """A move 0 -> final over `duration`; the tip lags and ends 0.05 rad short (bent beam)."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    theta_m = final * (3 * s**2 - 2 * s**3)
    theta_t = theta_m - 0.05 * s - 0.1 * np.sin(4 * math.pi * s) * (1 - s)
    return {"t": t, "theta_m": theta_m, "theta_t": theta_t, "theta_t_ref": np.full(n, final)}


async def connect(port: int, tab: str, **kw: Any) -> ViserTestClient:
    c = await ViserTestClient(f"ws://127.0.0.1:{port}/viser/ws/{tab}", **kw).connect()
    await c.wait_for(lambda: c.own("/arm/beam") is not None and c.own("/arm/tip") is not None, 30, "own arm")
    return c


def own_owner(c: ViserTestClient) -> str:
    owners = {o for (o, n) in c.nodes if n == "/arm"} - {""}
    assert len(owners) == 1
    return owners.pop()


def tab_clients(viewer: ArmViewer, tab: str) -> int:
    """Viser clients linked to one tab (server-side state)."""
    with viewer._lock:
        st = viewer._tabs.get(tab)
        return 0 if st is None else len(st.clients)


# ------------------------------------------------------------------------------------ the page


def test_the_frontend_tab_id_pattern_is_the_servers() -> None:
    """One pattern: the browser's copy (it needs it before its first request) is the server's."""
    import re
    from pathlib import Path

    from app.tabs import TAB_PATTERN, valid_tab

    src = (Path(__file__).resolve().parents[2] / "frontend" / "src" / "stream.js").read_text()
    m = re.search(r"export const TAB_ID_RE = /(.+)/;", src)
    assert m is not None, "TAB_ID_RE not found in frontend/src/stream.js"
    assert m.group(1) == TAB_PATTERN
    assert valid_tab("a" * 64) and not valid_tab("a" * 65) and not valid_tab("../x") and not valid_tab("")


def test_page_is_the_packaged_viser_client_pointed_at_the_bridge(live: tuple[ArmViewer, str, int]) -> None:
    _viewer, base, port = live
    with httpx.Client(base_url=base, timeout=10) as http:
        r = http.get("/viser/?tab=tabAbc_1", follow_redirects=False)
        assert r.status_code == 307
        loc = urllib.parse.urlsplit(r.headers["location"])
        q = urllib.parse.parse_qs(loc.query, keep_blank_values=True)
        assert loc.path == "/viser/"
        assert q["tab"] == ["tabAbc_1"]
        assert q["websocket"] == [f"ws://127.0.0.1:{port}/viser/ws/tabAbc_1"]
        assert "hideViserLogo" in q

        r = http.get("/viser/?tab=tabAbc_1", follow_redirects=True)
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/html")
        assert r.content == VISER_HTML  # the installed package's file (sent gzipped, same bytes)
        assert r.headers.get("content-encoding") == "gzip"

        # the URL the client rewrites itself to (unescaped) is served as is: no redirect loop
        ws_url = f"ws://127.0.0.1:{port}/viser/ws/tabAbc_1"
        r = http.get(f"/viser/?tab=tabAbc_1&hideViserLogo=&websocket={ws_url}", follow_redirects=False)
        assert r.status_code == 200 and r.content == VISER_HTML

        # /viser without slash, and without a tab: a fresh random tab
        r = http.get("/viser", follow_redirects=False)
        assert r.status_code == 307
        r = http.get("/viser", follow_redirects=True)
        assert r.status_code == 200 and r.content == VISER_HTML
        q = urllib.parse.parse_qs(urllib.parse.urlsplit(str(r.url)).query)
        assert len(q["tab"][0]) >= 8

        # the websocket address follows the Host the browser used (Docker, 0.0.0.0, a LAN name)
        r = http.get("/viser/?tab=t1", headers={"Host": "lab.example:8080"}, follow_redirects=False)
        q = urllib.parse.parse_qs(urllib.parse.urlsplit(r.headers["location"]).query)
        assert q["websocket"] == ["ws://lab.example:8080/viser/ws/t1"]

        r = http.get("/viser/?tab=" + urllib.parse.quote("bad tab!"))
        assert r.status_code == 400 and "tab" in r.json()["detail"]
        r = http.get("/viser/?tab=" + "x" * 65)
        assert r.status_code == 400
        r = http.get("/viser/?tab=t1", headers={"Host": "evil.example/x?y"})
        assert r.status_code == 400


def test_bridge_refuses_bad_handshakes(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _base, port = live

    async def main() -> None:
        bad = [
            (f"ws://127.0.0.1:{port}/viser/ws/{new_tab()}", None, None),  # no viser subprotocol
            (f"ws://127.0.0.1:{port}/viser/ws?tab={'x' * 65}", SUBPROTOCOL, None),  # bad tab
            (f"ws://127.0.0.1:{port}/viser/ws/{new_tab()}", SUBPROTOCOL, {"Origin": "http://evil.example"}),
        ]
        for url, proto, headers in bad:
            with pytest.raises(websockets.exceptions.InvalidHandshake):
                await ViserTestClient(url, subprotocol=proto, headers=headers).connect()
        # same-origin and query-string forms are accepted
        tab = new_tab()
        c = ViserTestClient(
            f"ws://127.0.0.1:{port}/viser/ws?tab={tab}", headers={"Origin": f"http://127.0.0.1:{port}"}
        )
        await c.connect()
        await c.wait_for(lambda: c.own("/arm") is not None, 30, "arm via ?tab=")
        assert c.ws is not None and c.ws.subprotocol == SUBPROTOCOL
        await c.close()

    run(main())
    wait_until(lambda: viewer.stats()["bridges"] == 0, 30, "bridges closed")


def test_viser_listens_on_loopback_only_and_refuses_all_but_the_bridge(
    live: tuple[ArmViewer, str, int],
) -> None:
    viewer, _base, _port = live
    assert viewer.port is not None
    server = viewer._server
    assert server is not None and server.get_host() == "127.0.0.1"
    # a non-loopback address of this machine (if it has one) must not reach viser
    try:
        addrs = {ai[4][0] for ai in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
    except OSError:
        addrs = set()
    for addr in addrs - {"127.0.0.1"}:
        if addr.startswith("127."):
            continue
        with pytest.raises(OSError):
            socket.create_connection((addr, viewer.port), timeout=1).close()

    async def main() -> None:
        # straight to the loopback viser (a page or a process on the lab machine), even with a
        # tab path or a browser's Origin: closed with 1008 before viser sends it anything, only
        # the bridge (which knows the per-process secret) gets a scene
        for path, headers in (("/", None), (f"/flexarm-tab/{new_tab()}", None),
                              (f"/flexarm-tab/{new_tab()}", {"Origin": f"http://127.0.0.1:{viewer.port}"}),
                              ("/", {"x-flexarm-bridge": "guessed"})):
            async with websockets.asyncio.client.connect(
                    f"ws://127.0.0.1:{viewer.port}{path}", additional_headers=headers,
                    subprotocols=[websockets.Subprotocol(SUBPROTOCOL)], open_timeout=10,
                    ping_interval=None) as ws:
                got = []
                with pytest.raises(websockets.exceptions.ConnectionClosed) as e:
                    async with asyncio.timeout(10):
                        while True:
                            got.append(await ws.recv())
            assert e.value.rcvd is not None and e.value.rcvd.code == 1008, (path, headers)
            assert got == []  # nothing of the scene reached it

    run(main())


# ------------------------------------------------------------------------------------ scenes


def test_two_tabs_see_only_their_own_arm_and_playback_is_real_time(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _base, port = live
    tab_a, tab_b = new_tab(), new_tab()
    r = make_run(duration=1.0, final=1.0)

    async def main() -> None:
        a = await connect(port, tab_a)
        b = await connect(port, tab_b)
        owner_a, owner_b = own_owner(a), own_owner(b)
        assert owner_a != owner_b
        assert hub_angle(a.own("/arm").wxyz) == 0.0  # type: ignore[union-attr]
        bytes_a0 = a.bytes
        t_play = time.monotonic()
        viewer.play(tab_a, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"], tip_mass=0.05, length=0.5)

        def settled() -> bool:
            hub = a.own("/arm")
            return hub is not None and abs(hub_angle(hub.wxyz) - r["theta_m"][-1]) < 1e-6

        await a.wait_for(settled, 30, "A's hub at the final angle")
        await asyncio.sleep(0.3)  # an absence check: anything B would (wrongly) get has time to arrive

        hub_updates = a.updates("/arm", "SetOrientationMessage", since=t_play, owner=owner_a)
        beam_updates = a.updates("/arm/beam", "SceneNodeUpdateMessage", since=t_play, owner=owner_a)
        # at most one frame per ~1/30 s tick over the 1-s run, and more than the final one; the
        # final frame no earlier than the run's duration (real time, not dumped at once)
        assert 2 <= len(hub_updates) <= 45, len(hub_updates)
        assert 2 <= len(beam_updates) <= 45, len(beam_updates)
        assert hub_updates[-1].at - t_play >= r["t"][-2], hub_updates[-1].at - t_play
        angles = [hub_angle(e.payload) for e in hub_updates]
        assert all(np.diff(angles) >= -1e-9)  # the hub follows the monotone theta_m
        # each frame shows the sample at the elapsed time, never a later one (causality; how late
        # a frame arrives depends on the machine's load and is measured by the benchmark)
        for e, ang in zip(hub_updates, angles, strict=True):
            elapsed = e.at - t_play
            hi = np.interp(elapsed + 0.02, r["t"], r["theta_m"])  # + one sample spacing, clocks
            assert ang <= hi + 1e-6, (elapsed, ang, hi)
        # the bent beam ends at the tip angle theta_t[-1]; the tip sphere sits on the beam end
        assert abs(tip_angle(a) - r["theta_t"][-1]) < 1e-3
        pts = np.asarray(a.own("/arm/beam").props["points"]).reshape(-1, 3)  # type: ignore[union-attr]
        assert np.allclose(a.own("/arm/tip").position, pts[-1], atol=1e-6)  # type: ignore[union-attr]
        assert a.own("/arm/tip").props["radius"] > 0.03  # 50 g > 30 g  # type: ignore[union-attr]
        ghost = a.own("/ghost")
        assert ghost is not None and ghost.visible and abs(hub_angle(ghost.wxyz) - 1.0) < 1e-6
        per_frame = (a.bytes - bytes_a0) / len(beam_updates)
        print(f"\nbytes per frame: {per_frame:.0f}")
        assert per_frame < 1024

        # B never saw A's nodes nor any update of its own arm
        assert a.owners() <= {"", owner_a}
        assert b.owners() <= {"", owner_b}
        b_arm_events = [e for e in b.events if e.at >= t_play and e.name.startswith(("/arm", "/ghost"))]
        assert b_arm_events == []
        assert hub_angle(b.own("/arm").wxyz) == 0.0  # type: ignore[union-attr]
        assert not b.own("/ghost").visible  # type: ignore[union-attr]
        await a.close()
        await b.close()

    run(main(), timeout=120)
    st = viewer.stats()
    assert st["frames"] >= 2 and st["client_frames"] >= 2


def test_reload_shows_the_tabs_last_run_and_replay(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _base, port = live
    tab = new_tab()
    r = make_run(duration=0.6, final=-0.8)
    assert viewer.replay(tab) is False  # nothing played yet
    assert viewer.replay("not a tab!") is False

    async def main() -> None:
        # played while no client is connected: kept for when one connects (the run is over by then)
        viewer.play(tab, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
        n = r["t"].shape[0]
        await wait_until_async(lambda: viewer.shown(tab)["index"] == n - 1, 60, "the run over, unwatched")  # type: ignore[index]
        c = await connect(port, tab)
        assert abs(hub_angle(c.own("/arm").wxyz) - r["theta_m"][-1]) < 1e-6  # type: ignore[union-attr]
        assert abs(tip_angle(c) - r["theta_t"][-1]) < 1e-3
        await c.close()

        # a reload is a new client with the same tab id: same arm, same final frame
        c2 = await connect(port, tab)
        assert abs(hub_angle(c2.own("/arm").wxyz) - r["theta_m"][-1]) < 1e-6  # type: ignore[union-attr]
        assert own_owner(c2) != own_owner(c)

        # replay: the run again from its start, in real time, back to the final frame
        t0 = time.monotonic()
        assert viewer.replay(tab) is True

        def final() -> bool:
            return abs(hub_angle(c2.own("/arm").wxyz) - r["theta_m"][-1]) < 1e-6 and any(  # type: ignore[union-attr]
                e.at >= t0 for e in c2.updates("/arm", "SetOrientationMessage")
            )

        await c2.wait_for(final, 30, "replay to finish")
        ups = c2.updates("/arm", "SetOrientationMessage", since=t0)
        assert len(ups) >= 2 and ups[-1].at - t0 >= r["t"][-2]  # replayed in real time
        # started from the run's start: the first frame shows no later sample than its arrival
        # time allows (theta_m decreases to final < 0)
        assert hub_angle(ups[0].payload) >= np.interp(ups[0].at - t0 + 0.02, r["t"], r["theta_m"]) - 1e-6
        await c2.close()

        # connecting mid-playback picks the playback up where it is
        r2 = make_run(duration=2.0, final=1.0)
        t_before = time.monotonic()
        viewer.play(tab, *r2.values())
        t_after = time.monotonic()
        await wait_until_async(lambda: viewer.shown(tab)["t"] >= 0.9, 60, "the run 0.9 s in")  # type: ignore[index]
        t_connect = time.monotonic()
        c3 = await connect(port, tab)
        t_connected = time.monotonic()
        start_angle = hub_angle(c3.own("/arm").wxyz)  # type: ignore[union-attr]
        # the pose at connect time: the sample at the elapsed time then (theta_m is monotone)
        lo = np.interp(t_connect - t_after, r2["t"], r2["theta_m"])
        hi = np.interp(t_connected - t_before + 0.02, r2["t"], r2["theta_m"])
        assert lo > 0.1 and lo - 1e-6 <= start_angle <= hi + 1e-6, (lo, start_angle, hi)
        await c3.wait_for(lambda: abs(hub_angle(c3.own("/arm").wxyz) - 1.0) < 1e-6, 30, "end")  # type: ignore[union-attr]
        await c3.close()

    run(main())


def test_disconnect_mid_playback_leaks_nothing(live: tuple[ArmViewer, str, int]) -> None:
    viewer, _base, port = live
    wait_until(lambda: viewer.stats()["clients"] == 0, 30, "previous clients gone")
    threads_before = set(threading.enumerate())
    tab = new_tab()

    async def main() -> None:
        clients = [await connect(port, tab) for _ in range(3)]  # e.g. a tab and two reloads racing
        viewer.play(tab, *make_run(duration=5.0, final=2.0).values())
        await clients[0].wait_for(
            lambda: len(clients[0].updates("/arm", "SetOrientationMessage")) >= 5, 30, "frames"
        )
        assert viewer.stats()["animating"] >= 1
        for c in clients:
            await c.close()

    run(main())
    wait_until(
        lambda: (
            viewer.stats()["clients"] == 0
            and viewer.stats()["animating"] == 0
            and viewer.stats()["bridges"] == 0
        ),
        5,
        "clients, animation and bridges dropped",
    )
    assert not viewer.bridge.tasks and not viewer._tab_of_conn
    assert viewer._server is not None and viewer._server.get_clients() == {}  # viser dropped them too
    assert viewer.stats()["playing"] >= 1  # the run goes on without a client, at no cost
    frames = viewer.stats()["frames"]
    time.sleep(0.3)  # an absence check: ten ticks' time
    assert viewer.stats()["frames"] == frames  # nothing rendered for a tab nobody watches
    wait_until(lambda: set(threading.enumerate()) <= threads_before, 30, "no new thread left")


def test_thirty_tabs_each_end_on_their_own_final_frame(live: tuple[ArmViewer, str, int]) -> None:
    """30 tabs playing at once: every arm ends on its final frame, frames stay small. (What a
    30-tab tick costs is measured by benchmarks/bench_viewer.py.)"""
    viewer, _base, port = live
    tabs = [new_tab() for _ in range(30)]
    r = make_run(duration=1.5, final=1.0, n=751)

    async def main() -> float:
        clients = await asyncio.gather(*(connect(port, tab) for tab in tabs))
        s0 = viewer.stats()
        b0 = sum(c.bytes for c in clients)
        for tab in tabs:
            viewer.play(tab, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
        for c in clients:  # every arm ends on its final frame (1.5 s runs; bounded for a loaded box)

            def at_final(c: ViserTestClient = c) -> bool:
                hub = c.own("/arm")
                return hub is not None and abs(hub_angle(hub.wxyz) - 1.0) < 1e-6

            await c.wait_for(at_final, 60, "final frame")
        s1 = viewer.stats()
        client_frames = s1["client_frames"] - s0["client_frames"]
        assert client_frames >= 30  # every tab's final frame at least
        per_client_frame = (sum(c.bytes for c in clients) - b0) / client_frames
        await asyncio.gather(*(c.close() for c in clients))
        return per_client_frame

    per_frame = run(main(), timeout=180)
    assert per_frame < 1024  # bytes: 17 beam points + the hub's quaternion, zstd-packed


# ------------------------------------------------------------------------------------ no server


def test_play_validates_and_tabs_are_bounded() -> None:
    viewer = ArmViewer(max_tabs=3)  # never started: play() only stores
    r = make_run()
    with pytest.raises(ValueError, match="tab"):
        viewer.play("bad tab", r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
    with pytest.raises(ValueError, match="theta_m"):
        viewer.play("t1", r["t"], r["theta_m"][:-1], r["theta_t"], r["theta_t_ref"])
    bad = r["theta_t"].copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="theta_t"):
        viewer.play("t1", r["t"], r["theta_m"], bad, r["theta_t_ref"])
    with pytest.raises(ValueError, match="t: must be non-decreasing"):
        viewer.play("t1", r["t"][::-1], r["theta_m"], r["theta_t"], r["theta_t_ref"])
    with pytest.raises(ValueError, match="tip_mass"):
        viewer.play("t1", r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"], tip_mass=-1)
    with pytest.raises(ValueError, match="length"):
        viewer.play("t1", r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"], length=0)
    assert viewer.stats()["tabs"] == 0

    for i in range(5):
        viewer.play(f"tab{i}", r["t"], r["theta_m"], r["theta_t"], None)  # no reference: no ghost
    assert viewer.stats()["tabs"] == 3
    assert viewer.replay("tab0") is False and viewer.replay("tab1") is False
    assert viewer.replay("tab4") is True

    # a long run is thinned for playback (>= 1/120 s apart), ending on the same final sample
    n = 1_000_001
    t = np.linspace(0.0, 100.0, n)
    viewer.play("long", t, np.sin(t), np.cos(t), np.zeros(n))
    run_ = viewer._tabs["long"].run
    assert run_ is not None and run_.n <= 16384 and run_.t[-1] == 100.0 and run_.theta_t[-1] == np.cos(100.0)


def test_start_stop_leaves_nothing_running() -> None:
    before = set(threading.enumerate())
    for _ in range(3):
        v = ArmViewer()
        v.start()
        assert v.running and v.port
        v.stop()
        assert not v.running and v.port is None

    # the whole app, shut down while a client watches a playback in progress
    cm = viewer_app()
    viewer, _base, port = cm.__enter__()
    exited = False

    async def main() -> None:
        nonlocal exited
        tab = new_tab()
        c = await connect(port, tab)
        viewer.play(tab, *make_run(duration=10.0).values())
        await c.wait_for(lambda: len(c.updates("/arm", "SetOrientationMessage")) >= 3, 30, "frames")
        await asyncio.to_thread(cm.__exit__, None, None, None)  # uvicorn shutdown, then viewer.stop()
        exited = True
        await c.wait_for(lambda: c.closed, 30, "the client to be closed by the shutdown")
        await c.close()

    try:
        run(main())
    finally:
        if not exited:
            cm.__exit__(None, None, None)
    assert not viewer.running and viewer.stats()["clients"] == 0 and viewer.stats()["bridges"] == 0
    wait_until(lambda: set(threading.enumerate()) <= before, 30, "threads to end")


# ------------------------------------------------------------------------------------ browser


@pytest.mark.browser
def test_headless_chromium_renders_each_tabs_arm(live: tuple[ArmViewer, str, int]) -> None:
    chromium = "/usr/bin/chromium"
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):  # in CI the browser must be there
        import playwright.sync_api as sync_api

        assert os.path.exists(chromium), "no /usr/bin/chromium (CI=true: browser tests must run)"
    else:
        sync_api = pytest.importorskip("playwright.sync_api")
        if not os.path.exists(chromium):
            pytest.skip("no /usr/bin/chromium")
    viewer, base, port = live
    tab_a, tab_b = new_tab(), new_tab()
    rot = (
        "() => { const r = window.__viserMutable?.nodeRefFromName?.['/arm']; return r ? r.rotation.z : NaN; }"
    )
    # (the hub frame's rotation about z in the browser's three.js scene)
    external: list[str] = []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=chromium,
            args=[
                "--no-sandbox",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                # two pages render at once: keep the one not in front from being throttled
                "--disable-renderer-backgrounding",
                "--disable-background-timer-throttling",
                "--disable-backgrounding-occluded-windows",
            ],
        )
        try:
            ctx = browser.new_context(viewport={"width": 400, "height": 300})
            ctx.on(
                "request",
                lambda r: None if r.url.startswith((base, "blob:", "data:")) else external.append(r.url),
            )
            pa, pb = ctx.new_page(), ctx.new_page()
            pa.goto(f"{base}/viser/?tab={tab_a}")
            pb.goto(f"{base}/viser/?tab={tab_b}")
            wait_until(
                lambda: tab_clients(viewer, tab_a) == tab_clients(viewer, tab_b) == 1, 120, "both pages"
            )
            q = urllib.parse.parse_qs(urllib.parse.urlsplit(pa.url).query)
            assert q["websocket"] == [f"ws://127.0.0.1:{port}/viser/ws/{tab_a}"]
            r = make_run(duration=0.5, final=1.2)
            viewer.play(tab_a, r["t"], r["theta_m"], r["theta_t"], r["theta_t_ref"])
            pa.wait_for_function(
                f"() => Math.abs(({rot})() - {r['theta_m'][-1]}) < 1e-6", polling=100, timeout=120_000
            )
            assert pb.evaluate(rot) == 0.0  # tab B's arm did not move
        finally:
            browser.close()
    assert external == []  # nothing calls out to the net
