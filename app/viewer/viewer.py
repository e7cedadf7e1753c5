"""The 3D view (SPEC 6): a viser server on loopback, one arm per dashboard tab, served same-origin.

``ArmViewer`` owns a :class:`viser.ViserServer` bound to ``127.0.0.1`` (its own thread and event
loop) and a :class:`~app.viewer.bridge.ViserBridge` that puts it behind the app's origin
(``/viser/`` and ``/viser/ws/<tab>``). The bridge opens the upstream connection at
``/flexarm-tab/<id>``, and a hook run inside viser's websocket handler reads the tab id from the
very connection object that is being registered. That is how a viser client is linked to its tab:
no ordering assumptions, no first message, nothing shared between connections.

Each tab's arm is a set of client-scoped scene nodes (``client.scene.add_*``), rebuilt for every
connection of that tab (a reload is a new client) and dropped on disconnect. ``play()`` stores a
run for a tab and a single playback thread animates, at ~30 Hz, only the tabs that are playing
and have a client; a tab without a client keeps its run (shown when a client connects) and costs
nothing per frame. Tabs are kept in a bounded LRU.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from collections import OrderedDict
from typing import Any

import viser

from ..armrun import Run, make_run
from ..tabs import TAB_RULE, valid_tab
from .bridge import ViserBridge, tab_from_upstream_path
from .playback import Tab, due, push
from .scene import CAMERA_PRESETS, MAX_SCALE, ClientScene, build_shared_scene
from .viser_internals import connection_path, websock_server

__all__ = ["ArmViewer"]


class ArmViewer:
    """Per-tab 3D arm on a loopback viser server, with a same-origin page and websocket bridge.

    Thread-safety: ``play``, ``replay``, ``stats`` may be called from any thread or from the event
    loop; they take one short lock and never wait on viser or the network.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        fps: float = 30.0,
        max_tabs: int = 256,
        tab_ttl: float = 3600.0,
        max_bridges: int = 128,
        max_client_message: int = 1 << 20,
        max_server_message: int = 16 << 20,
        prefix: str = "/viser",
        quiet: bool = True,
    ) -> None:
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError("host: the viser server must stay on loopback (127.0.0.1)")
        if not 1.0 <= fps <= 120.0:
            raise ValueError("fps: must be in [1, 120]")
        self.host = "127.0.0.1" if host == "localhost" else host
        self.requested_port = int(port)
        self.fps = float(fps)
        self.max_tabs = int(max_tabs)
        self.tab_ttl = float(tab_ttl)
        self.quiet = quiet

        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._tabs: OrderedDict[str, Tab] = OrderedDict()  # LRU: oldest first
        self._active: set[str] = set()  # tabs playing AND with a client: the only per-frame work
        self._tab_of_conn: dict[int, str] = {}  # viser client id -> tab (from the upstream path)
        self._server: viser.ViserServer | None = None
        self._port: int | None = None
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._sleep = threading.Event()
        # playback accounting
        self._frames = 0  # playback ticks that did work
        self._updates = 0  # client frames pushed
        self._frame_seconds = 0.0
        self._frame_cpu_seconds = 0.0
        self.bridge = ViserBridge(
            lambda: self._port,
            upstream_host="[::1]" if self.host == "::1" else "127.0.0.1",
            prefix=prefix,
            max_bridges=max_bridges,
            max_client_message=max_client_message,
            max_server_message=max_server_message,
        )
        self.router = self.bridge.router
        """The routes of the page and the bridge, to include in the app."""

    # ---------------------------------------------------------------- lifecycle

    @property
    def port(self) -> int | None:
        """Loopback port of the viser server (None when not running)."""
        return self._port

    @property
    def running(self) -> bool:
        return self._server is not None

    def start(self) -> None:
        """Start viser (its own thread and loop) and the playback thread. Idempotent."""
        if self._server is not None:
            return
        out = io.StringIO() if self.quiet else None
        with contextlib.redirect_stdout(out) if out is not None else contextlib.nullcontext():
            server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        try:
            ws = websock_server(server)  # private: see _on_ws_open
            build_shared_scene(server)
            ws.on_client_connect(self.bridge.upstream_guard(ws))  # only our bridge connects
            ws.on_client_connect(lambda conn: self._on_ws_open(ws, conn))
            ws.on_client_disconnect(self._on_ws_close)
            server.on_client_connect(self._on_client_connect)
            server.on_client_disconnect(self._on_client_disconnect)
        except BaseException:
            self._stop_server(server)
            raise
        with self._lock:
            self._stopping = False
            self._server = server
            self._port = server.get_port()
        self._sleep.clear()
        self._thread = threading.Thread(
            target=self._playback_loop, name="flexarm-viewer-playback", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop the playback thread and viser; nothing is left running. Runs are kept."""
        with self._lock:
            server, self._server = self._server, None
            self._stopping = True
            self._active.clear()
            for st in self._tabs.values():
                st.clients.clear()
            self._tab_of_conn.clear()
            self._cond.notify_all()
        self._sleep.set()
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout=5.0)
        if server is not None:
            self._stop_server(server)
        self._port = None

    def _stop_server(self, server: viser.ViserServer) -> None:
        out = io.StringIO() if self.quiet else None
        with contextlib.redirect_stdout(out) if out is not None else contextlib.nullcontext():
            server.stop()

    # ---------------------------------------------------------------- public API

    def play(
        self,
        tab: str,
        t: Any,
        theta_m: Any,
        theta_t: Any,
        theta_t_ref: Any = None,
        tip_mass: float = 0.03,
        length: float = 0.5,
        modal: Any = None,
        shapes: Any = None,
    ) -> None:
        """Play a run in real time on the arm of ``tab``, replacing any playback of that tab.

        Arrays of equal length (t non-decreasing, seconds; angles in rad). Returns at once; the
        playback thread shows, every ~1/30 s, the sample at the wall-clock time elapsed since this
        call and holds the final one. modal (N, n) and shapes (N, BEAM_POINTS): the truer arm's
        modal coordinates [m] and mode shapes on the drawn points, for the multi-mode bend
        (SPEC 8; None: the one-mode cubic). Raises ValueError naming the bad field.
        """
        if not valid_tab(tab):
            raise ValueError(f"tab: must be {TAB_RULE}")
        self.play_run(tab, make_run(t, theta_m, theta_t, theta_t_ref, tip_mass, length, modal, shapes))

    def play_run(self, tab: str, run: Run) -> None:
        """`play` of a run already validated and thinned (app/armrun.make_run; a stream's
        worker builds it, so the event loop only stores it)."""
        if not valid_tab(tab):
            raise ValueError(f"tab: must be {TAB_RULE}")
        if not isinstance(run, Run):
            raise ValueError("run: must be an app.armrun.Run (see make_run)")
        with self._lock:
            st = self._tab(tab)
            st.run = run
            self._restart(tab, st)

    def replay(self, tab: str) -> bool:
        """Replay the last run of ``tab`` from its start; False if the tab has none."""
        if not valid_tab(tab):
            return False
        with self._lock:
            st = self._tabs.get(tab)
            if st is None or st.run is None:
                return False
            self._tabs.move_to_end(tab)
            self._restart(tab, st)
            return True

    def seek(self, tab: str, t: float) -> bool:
        """Show the sample of ``tab``'s run nearest to ``t`` [s] (the plots' cursor) and hold it;
        playback stops. One slot per tab, the latest wins: however fast the cursor moves, the
        playback thread draws at most one frame per tick. False if the tab has no run.
        Raises ValueError naming ``t`` if it is not a finite number."""
        if not valid_tab(tab):
            raise ValueError(f"tab: must be {TAB_RULE}")
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            raise ValueError("t: must be a finite number of seconds")
        with self._lock:
            st = self._tabs.get(tab)
            if st is None or st.run is None:
                return False
            self._tabs.move_to_end(tab)
            st.seek = float(t)
            self._wake(tab, st)
            return True

    def view(self, tab: str, *, scale: float | None = None, camera: str | None = None) -> None:
        """How ``tab``'s arm is drawn: ``scale`` the deflection exaggeration in [1, MAX_SCALE]
        (1: true), ``camera`` a preset of CAMERA_PRESETS moved to once (the user may orbit away;
        asking it again moves back). Kept per tab, applied to clients connecting later. Raises
        ValueError naming the field."""
        if not valid_tab(tab):
            raise ValueError(f"tab: must be {TAB_RULE}")
        if scale is not None and (isinstance(scale, bool) or not isinstance(scale, int | float)
                                  or not math.isfinite(scale) or not 1.0 <= scale <= MAX_SCALE):
            raise ValueError(f"scale: must be a number in [1, {MAX_SCALE:g}]")
        if camera is not None and camera not in CAMERA_PRESETS:
            raise ValueError(f"camera: must be one of {', '.join(sorted(CAMERA_PRESETS))}")
        with self._lock:
            st = self._tab(tab)
            if scale is not None and float(scale) != st.scale:
                st.scale = float(scale)
                st.dirty = True
            if camera is not None:
                st.camera = camera
                st.camera_seq += 1
            self._wake(tab, st)

    def shown(self, tab: str) -> dict[str, Any] | None:
        """What ``tab``'s arm shows now: time [s] and index of the sample, scale, camera, and
        whether it is playing (None without a run)."""
        with self._lock:
            st = self._tabs.get(tab)
            if st is None or st.run is None:
                return None
            now = time.monotonic()
            i = st.index_at(now)[0] if st.playing else st.held_index()
            return {"t": float(st.run.t[i]), "index": i, "scale": st.scale, "camera": st.camera,
                    "playing": st.playing}

    def stats(self) -> dict[str, Any]:
        """Counters: connected clients (linked to a tab), tabs kept, tabs playing (a run not yet
        at its final frame), tabs animating (playing with a client: the per-frame work), bridges
        open, playback ticks and client frames pushed, mean CPU and wall time of one tick."""
        with self._lock:
            now = time.monotonic()
            clients = sum(len(st.clients) for st in self._tabs.values())
            # a run without a client is not ticked: whether it is over is read off the clock
            playing = sum(1 for st in self._tabs.values() if st.playing and not st.index_at(now)[1])
            frames, updates = self._frames, self._updates
            secs, cpu = self._frame_seconds, self._frame_cpu_seconds
            return {
                "running": self._server is not None,
                "port": self._port,
                "clients": clients,
                "tabs": len(self._tabs),
                "playing": playing,
                "animating": len(self._active),
                "bridges": self.bridge.count,
                "frames": frames,
                "client_frames": updates,
                "frame_ms": (1000.0 * cpu / frames) if frames else 0.0,  # CPU of one tick
                "frame_wall_ms": (1000.0 * secs / frames) if frames else 0.0,
            }

    # ---------------------------------------------------------------- tab bookkeeping (lock held)

    def _tab(self, tab: str) -> Tab:
        now = time.monotonic()
        st = self._tabs.get(tab)
        if st is None:
            st = self._tabs[tab] = Tab()
            self._evict(now, keep=tab)
        else:
            self._tabs.move_to_end(tab)
        st.touched = now
        return st

    def _evict(self, now: float, keep: str) -> None:
        """Drop tabs without clients that are idle for longer than tab_ttl, then the least
        recently used ones beyond max_tabs (tabs with a connected client are never dropped)."""
        idle = [
            k
            for k, st in self._tabs.items()
            if k != keep and not st.clients and now - st.touched > self.tab_ttl
        ]
        for key in idle:
            del self._tabs[key]
            self._active.discard(key)
        excess = len(self._tabs) - self.max_tabs
        if excess > 0:
            for key in [k for k, st in self._tabs.items() if k != keep and not st.clients][:excess]:
                del self._tabs[key]
                self._active.discard(key)

    def _restart(self, tab: str, st: Tab) -> None:
        st.started = time.monotonic()
        st.playing = True
        st.seek = None
        st.held = None
        st.last_index = -1
        self._wake(tab, st)

    def _wake(self, tab: str, st: Tab) -> None:
        """Make ``tab`` active (its next frame drawn at the next tick) if it has a client."""
        if st.clients:
            self._active.add(tab)
            self._cond.notify()

    # ---------------------------------------------------------------- viser callbacks (viser loop)

    def _on_ws_open(self, ws: Any, conn: Any) -> None:
        """Infra-level connect hook: runs inside viser's websocket handler right after the
        handshake, before the connection's first message is read. ``_live_connections`` maps the
        client id to *this* connection (set just before the hooks run), so the request path -
        and the tab id the bridge put in it - belongs to exactly this client. Connections
        without a tab path (e.g. someone opening the raw loopback port) get no arm."""
        tab = tab_from_upstream_path(connection_path(ws, conn))
        if tab is not None:
            with self._lock:
                self._tab_of_conn[conn.client_id] = tab

    def _on_ws_close(self, conn: Any) -> None:
        with self._lock:
            self._tab_of_conn.pop(conn.client_id, None)

    async def _on_client_connect(self, client: viser.ClientHandle) -> None:
        # async: runs inline on viser's loop (no thread pool), after the client's first camera
        # message; builds this client's arm at the tab's current pose
        with self._lock:
            tab = self._tab_of_conn.get(client.client_id)
            if tab is None or self._stopping:
                return
            st = self._tab(tab)
            now = time.monotonic()
            if st.playing and st.run is not None and st.index_at(now)[1]:
                st.playing = False  # finished while nobody watched: hold the final frame
            if st.seek is not None and st.run is not None:  # a cursor moved while nobody watched
                st.held, st.seek, st.playing = st.seek_index(st.seek), None, False
            pose = st.pose_at(now)
            scene = ClientScene(client, pose)
            st.clients[client.client_id] = scene
            if st.playing or st.camera_seq != scene.camera_seq:
                self._active.add(tab)
                self._cond.notify()

    async def _on_client_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            tab = self._tab_of_conn.get(client.client_id)
            st = self._tabs.get(tab) if tab is not None else None
            if tab is None or st is None:
                return
            st.clients.pop(client.client_id, None)
            st.touched = time.monotonic()
            if not st.clients:
                self._active.discard(tab)

    # ---------------------------------------------------------------- playback thread

    def _playback_loop(self) -> None:
        period = 1.0 / self.fps
        deadline = 0.0
        while True:
            with self._lock:
                while not self._stopping and not self._active:
                    self._cond.wait()  # idle: no timer, no cost
                    deadline = 0.0
                if self._stopping:
                    return
                t0, c0 = time.perf_counter(), time.thread_time()
                work = due(self._tabs, self._active, time.monotonic())
            # outside the lock: play()/connects never wait for a frame being pushed
            pushed = push(work)
            with self._lock:
                self._frame_seconds += time.perf_counter() - t0
                self._frame_cpu_seconds += time.thread_time() - c0
                self._frames += 1
                self._updates += pushed
            now = time.monotonic()
            deadline = max(deadline + period, now) if deadline else now + period
            if self._sleep.wait(max(0.0, deadline - now)):
                return
