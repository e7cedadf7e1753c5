"""The 3D view (SPEC 6): a viser server on loopback, one arm per dashboard tab, served same-origin.

``ArmViewer`` owns a :class:`viser.ViserServer` bound to ``127.0.0.1`` (its own thread and event
loop) and a FastAPI router that puts it behind the app's origin:

- ``GET /viser/?tab=<id>`` returns the viser client page from the installed package. The page
  reads its websocket address from ``?websocket=``; a request without the right one is redirected
  (307) to the same page with ``websocket=ws(s)://<Host>/viser/ws/<id>`` added (built from the
  request's Host header, so it works behind ``0.0.0.0``/Docker port mapping) and ``hideViserLogo``.
- ``WS /viser/ws/<id>`` (also ``/viser/ws?tab=<id>``) bridges bytes to the loopback viser. It opens
  the upstream connection at ``ws://127.0.0.1:<port>/flexarm-tab/<id>``: the tab id travels in
  the upstream request path, and a hook run inside viser's websocket handler reads it from the
  very connection object that is being registered. That is how a viser client is linked to its
  tab: no ordering assumptions, no first message, nothing shared between connections.

Each tab's arm is a set of client-scoped scene nodes (``client.scene.add_*``), rebuilt for every
connection of that tab (a reload is a new client) and dropped on disconnect. ``play()`` stores a
run for a tab and a single playback thread animates, at ~30 Hz, only the tabs that are playing
and have a client; a tab without a client keeps its run (shown when a client connects) and costs
nothing per frame. Tabs are kept in a bounded LRU.
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import importlib.resources
import io
import math
import re
import secrets
import threading
import time
import urllib.parse
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import viser
import websockets
import websockets.asyncio.client
import websockets.exceptions
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import JSONResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from flexarm_core import beam_shape

from .origin import origin_allowed

__all__ = ["TAB_PATTERN", "ArmViewer"]

TAB_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
"""A tab id: a random token chosen by the browser (URL-safe, at most 64 characters)."""
_TAB_RE = re.compile(TAB_PATTERN)
_UPSTREAM_PREFIX = "/flexarm-tab/"
_UPSTREAM_PATH_RE = re.compile(r"^/flexarm-tab/([A-Za-z0-9_-]{1,64})$")
# host, IPv4, [IPv6] with an optional port: anything else in Host is refused, never echoed
_HOST_RE = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)(:[0-9]{1,5})?$")

# scene geometry [m]
_ARM_Z = 0.03  # beam plane above the table top
_TABLE_SIZE = 1.4
_HUB_RADIUS = 0.035
_BEAM_POINTS = 17  # samples of beam_shape sent per frame (a cubic: 17 points are plenty)
_SPLINE_SEGMENTS = 96
_BEAM_THICKNESS = 0.012
_REST_TIP_MASS = 0.03
_REST_LENGTH = 0.5

# run storage: long runs are thinned to at most this many samples (>= 1/120 s apart)
_KEEP_ALL_SAMPLES = 4096
_MAX_KEPT_SAMPLES = 16384
_MIN_KEPT_DT = 1.0 / 120.0


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    """wxyz of a rotation by ``angle`` about +z (the table normal)."""
    half = 0.5 * float(angle)
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def _tip_radius(mass: float) -> float:
    """Display radius [m] of the tip mass: grows as the cube root of the mass (3 cm at 30 g)."""
    if mass <= 0.0:
        return 0.008
    return float(min(max(0.03 * (mass / 0.03) ** (1.0 / 3.0), 0.008), 0.09))


def valid_tab(tab: object) -> bool:
    return isinstance(tab, str) and _TAB_RE.match(tab) is not None


def _tab_from_upstream_path(path: str) -> str | None:
    m = _UPSTREAM_PATH_RE.match(urllib.parse.urlsplit(path).path)
    return m.group(1) if m else None


# --------------------------------------------------------------------------------------------
# runs, poses, per-tab and per-client state


@dataclass(frozen=True)
class _Run:
    t: np.ndarray  # float64, non-decreasing
    theta_m: np.ndarray  # float64
    theta_t: np.ndarray
    theta_ref: np.ndarray | None
    tip_mass: float
    length: float

    @property
    def n(self) -> int:
        return int(self.t.shape[0])


@dataclass(frozen=True)
class _Pose:
    hub_wxyz: tuple[float, float, float, float]
    beam: np.ndarray  # (_BEAM_POINTS, 3) float32, in the hub frame
    tip: tuple[float, float, float]  # in the hub frame
    ref_wxyz: tuple[float, float, float, float]
    ghost_visible: bool
    tip_radius: float
    length: float


def _pose(theta_m: float, theta_t: float, theta_ref: float | None, tip_mass: float, length: float) -> _Pose:
    # beam_shape in the hub frame: rotation 0, relative tip angle theta_t - theta_m (exact:
    # beam_shape is the hub rotation applied to this local shape)
    local = beam_shape(0.0, theta_t - theta_m, length, _BEAM_POINTS)
    pts = np.zeros((_BEAM_POINTS, 3), dtype=np.float32)
    pts[:, :2] = local
    return _Pose(
        hub_wxyz=_quat_z(theta_m),
        beam=pts,
        tip=(float(local[-1, 0]), float(local[-1, 1]), 0.0),
        ref_wxyz=_quat_z(theta_ref if theta_ref is not None else 0.0),
        ghost_visible=theta_ref is not None,
        tip_radius=_tip_radius(tip_mass),
        length=length,
    )


_REST_POSE = _pose(0.0, 0.0, None, _REST_TIP_MASS, _REST_LENGTH)


def _run_pose(run: _Run, i: int) -> _Pose:
    ref = None if run.theta_ref is None else float(run.theta_ref[i])
    return _pose(float(run.theta_m[i]), float(run.theta_t[i]), ref, run.tip_mass, run.length)


class _ClientScene:
    """The client-scoped nodes of one viser client (one browser connection of one tab)."""

    def __init__(self, client: viser.ClientHandle, pose: _Pose) -> None:
        self.client = client
        sc = client.scene
        self.hub = sc.add_frame("/arm", show_axes=False, position=(0.0, 0.0, _ARM_Z), wxyz=pose.hub_wxyz)
        # cylinders are modelled along z in viser: the hub stands on the table
        sc.add_cylinder("/arm/hub", radius=_HUB_RADIUS, height=0.05, color=(70, 74, 82), radial_segments=40)
        # the clamp makes the hub angle visible even when the beam is straight
        sc.add_box("/arm/clamp", color=(150, 155, 165), dimensions=(0.06, 0.026, 0.03), position=(0.03, 0, 0))
        self.beam = sc.add_spline_catmull_rom(
            "/arm/beam",
            pose.beam,
            thickness=_BEAM_THICKNESS,
            color=(40, 110, 210),
            segments=_SPLINE_SEGMENTS,
        )
        self.tip = sc.add_icosphere(
            "/arm/tip", radius=pose.tip_radius, color=(220, 60, 50), subdivisions=3, position=pose.tip
        )
        self.ghost = sc.add_frame(
            "/ghost",
            show_axes=False,
            position=(0.0, 0.0, _ARM_Z),
            wxyz=pose.ref_wxyz,
            visible=pose.ghost_visible,
        )
        self.ghost_beam = sc.add_box(
            "/ghost/beam",
            color=(40, 190, 90),
            dimensions=(pose.length, 0.008, 0.004),
            position=(pose.length / 2, 0.0, 0.0),
            opacity=0.35,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.ghost_tip = sc.add_icosphere(
            "/ghost/tip",
            radius=pose.tip_radius,
            color=(40, 190, 90),
            opacity=0.35,
            position=(pose.length, 0.0, 0.0),
            cast_shadow=False,
            receive_shadow=False,
        )
        self.tip_radius = pose.tip_radius
        self.length = pose.length
        self._hub_wxyz = pose.hub_wxyz
        self._tip = pose.tip
        self._ref_wxyz = pose.ref_wxyz
        self._ghost_visible = pose.ghost_visible

    def alive(self) -> bool:
        # private, read-only: a disconnected client's buffer is closed before viser runs the
        # disconnect callbacks; skipping it avoids a "queued on a closed connection" warning
        buf = getattr(getattr(self.client, "_websock_connection", None), "get_message_buffer", None)
        try:
            return buf is None or not buf().done
        except Exception:
            return True

    def apply(self, pose: _Pose) -> None:
        """One frame: this client's changed values in one atomic window. Unchanged values are
        skipped here with a cheap tuple compare (viser's own check costs an np.allclose each),
        so a held frame or a constant reference costs nothing."""
        with self.client.atomic():
            if pose.hub_wxyz != self._hub_wxyz:
                self.hub.wxyz = self._hub_wxyz = pose.hub_wxyz
            self.beam.points = pose.beam  # viser skips an unchanged array
            if pose.tip != self._tip:
                self.tip.position = self._tip = pose.tip
            if pose.ghost_visible and pose.ref_wxyz != self._ref_wxyz:
                self.ghost.wxyz = self._ref_wxyz = pose.ref_wxyz
            if pose.ghost_visible != self._ghost_visible:
                self.ghost.visible = self._ghost_visible = pose.ghost_visible
            if pose.tip_radius != self.tip_radius:
                self.tip.radius = pose.tip_radius
                self.ghost_tip.radius = pose.tip_radius
                self.tip_radius = pose.tip_radius
            if pose.length != self.length:
                self.ghost_beam.dimensions = (pose.length, 0.008, 0.004)
                self.ghost_beam.position = (pose.length / 2, 0.0, 0.0)
                self.ghost_tip.position = (pose.length, 0.0, 0.0)
                self.length = pose.length


@dataclass
class _Tab:
    run: _Run | None = None
    started: float = 0.0  # monotonic time of play()/replay()
    playing: bool = False  # False once the final frame was shown (or there is no run)
    last_index: int = -1  # index of the last pose sent to this tab's clients
    clients: dict[int, _ClientScene] = field(default_factory=dict)
    touched: float = field(default_factory=time.monotonic)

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

    def pose_at(self, now: float) -> _Pose:
        if self.run is None:
            return _REST_POSE
        i, _ = self.index_at(now) if self.playing else (self.run.n - 1, True)
        return _run_pose(self.run, i)


def _as_series(name: str, value: Any, n: int | None) -> np.ndarray:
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


def _thin(t: np.ndarray) -> np.ndarray | None:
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


# --------------------------------------------------------------------------------------------
# the viewer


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
        self._upstream_host = "[::1]" if self.host == "::1" else "127.0.0.1"
        self.requested_port = int(port)
        self.fps = float(fps)
        self.max_tabs = int(max_tabs)
        self.tab_ttl = float(tab_ttl)
        self.max_bridges = int(max_bridges)
        self.max_client_message = int(max_client_message)
        self.max_server_message = int(max_server_message)
        self.prefix = prefix.rstrip("/")
        self.quiet = quiet

        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._tabs: OrderedDict[str, _Tab] = OrderedDict()  # LRU: oldest first
        self._active: set[str] = set()  # tabs playing AND with a client: the only per-frame work
        self._tab_of_conn: dict[int, str] = {}  # viser client id -> tab (from the upstream path)
        self._server: viser.ViserServer | None = None
        self._port: int | None = None
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._sleep = threading.Event()
        self._bridges = 0
        self._bridge_tasks: set[asyncio.Task[Any]] = set()
        self._html: bytes | None = None
        self._html_gz: bytes | None = None
        # playback accounting
        self._frames = 0  # playback ticks that did work
        self._updates = 0  # client frames pushed
        self._frame_seconds = 0.0
        self._frame_cpu_seconds = 0.0
        self.router = self._make_router()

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
            ws = server._websock_server  # private: see _on_ws_open
            if not hasattr(ws, "_live_connections"):
                raise RuntimeError("viser changed: cannot link clients to tabs (no _live_connections)")
            server.gui.configure_theme(show_share_button=False, show_logo=False, control_width="small")
            server.gui.main_panel.minimize()  # an embedded view: the panel starts as a bar
            server.scene.set_up_direction("+z")
            server.initial_camera.position = (0.18, -0.72, 0.68)
            server.initial_camera.look_at = (0.1, 0.12, 0.0)
            server.initial_camera.up = (0.0, 0.0, 1.0)
            # the air table, shared by every client
            server.scene.add_box(
                "/table",
                color=(228, 231, 236),
                dimensions=(_TABLE_SIZE, _TABLE_SIZE, 0.02),
                position=(0.0, 0.0, -0.01),
                cast_shadow=False,
            )
            server.scene.add_grid(
                "/table/grid",
                width=_TABLE_SIZE,
                height=_TABLE_SIZE,
                plane="xy",
                cell_size=0.05,
                section_size=0.25,
                cell_color=(200, 204, 210),
                section_color=(150, 155, 165),
                position=(0.0, 0.0, 0.0105),
                shadow_opacity=0.2,
            )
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
    ) -> None:
        """Play a run in real time on the arm of ``tab``, replacing any playback of that tab.

        Arrays of equal length (t non-decreasing, seconds; angles in rad). Returns at once; the
        playback thread shows, every ~1/30 s, the sample at the wall-clock time elapsed since this
        call and holds the final one. Raises ValueError naming the bad field.
        """
        if not valid_tab(tab):
            raise ValueError("tab: must be 1-64 characters of A-Z a-z 0-9 _ -")
        t_arr = _as_series("t", t, None)
        n = t_arr.shape[0]
        if n > 1 and bool((t_arr[1:] < t_arr[:-1]).any()):
            raise ValueError("t: must be non-decreasing")
        tm = _as_series("theta_m", theta_m, n)
        tt = _as_series("theta_t", theta_t, n)
        tr = None if theta_t_ref is None else _as_series("theta_t_ref", theta_t_ref, n)
        try:
            mass = float(tip_mass)
            ln = float(length)
        except (TypeError, ValueError) as exc:
            raise ValueError("tip_mass/length: must be numbers") from exc
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError("tip_mass: must be a finite number >= 0")
        if not (math.isfinite(ln) and 0.0 < ln <= 10.0):
            raise ValueError("length: must be in (0, 10] m")
        keep = _thin(t_arr)
        if keep is not None:
            t_arr, tm, tt = t_arr[keep], tm[keep], tt[keep]
            tr = None if tr is None else tr[keep]
        else:  # own copies: the caller may reuse its buffers
            t_arr, tm, tt = t_arr.copy(), tm.copy(), tt.copy()
            tr = None if tr is None else tr.copy()
        run = _Run(t_arr, tm, tt, tr, mass, ln)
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
                "bridges": self._bridges,
                "frames": frames,
                "client_frames": updates,
                "frame_ms": (1000.0 * cpu / frames) if frames else 0.0,  # CPU of one tick
                "frame_wall_ms": (1000.0 * secs / frames) if frames else 0.0,
            }

    # ---------------------------------------------------------------- tab bookkeeping (lock held)

    def _tab(self, tab: str) -> _Tab:
        now = time.monotonic()
        st = self._tabs.get(tab)
        if st is None:
            st = self._tabs[tab] = _Tab()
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

    def _restart(self, tab: str, st: _Tab) -> None:
        st.started = time.monotonic()
        st.playing = True
        st.last_index = -1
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
        raw = getattr(ws, "_live_connections", {}).get(conn.client_id)
        request = getattr(raw, "request", None)
        tab = _tab_from_upstream_path(getattr(request, "path", "") or "")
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
            pose = st.pose_at(now)
            scene = _ClientScene(client, pose)
            st.clients[client.client_id] = scene
            if st.playing:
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
                work = self._due(time.monotonic())
            # outside the lock: play()/connects never wait for a frame being pushed
            pushed = 0
            for run, i, scenes in work:
                pose = _run_pose(run, i)
                for scene in scenes:
                    if not scene.alive():  # disconnected under us: its callback drops it
                        continue
                    try:
                        scene.apply(pose)
                        pushed += 1
                    except Exception:  # a client torn down under us
                        pass
            with self._lock:
                self._frame_seconds += time.perf_counter() - t0
                self._frame_cpu_seconds += time.thread_time() - c0
                self._frames += 1
                self._updates += pushed
            now = time.monotonic()
            deadline = max(deadline + period, now) if deadline else now + period
            if self._sleep.wait(max(0.0, deadline - now)):
                return

    def _due(self, now: float) -> list[tuple[_Run, int, list[_ClientScene]]]:
        """One tick's work (lock held): for every animating tab whose sample changed, the run,
        the sample index at ``now`` and the tab's clients. A tab reaching its final sample stops
        animating (the final frame is in this tick's work and then held)."""
        work = []
        for tab in list(self._active):
            st = self._tabs.get(tab)
            if st is None or st.run is None or not st.clients or not st.playing:
                self._active.discard(tab)
                continue
            i, final = st.index_at(now)
            if i != st.last_index:
                work.append((st.run, i, list(st.clients.values())))
                st.last_index = i
            if final:
                st.playing = False
                self._active.discard(tab)
        return work

    # ---------------------------------------------------------------- HTTP + websocket bridge

    def _make_router(self) -> APIRouter:
        router = APIRouter(include_in_schema=False)
        p = self.prefix
        router.add_api_route(p, self._page, methods=["GET"])
        router.add_api_route(p + "/", self._page, methods=["GET"])
        router.add_api_websocket_route(p + "/ws", self._bridge_query)
        router.add_api_websocket_route(p + "/ws/{tab}", self._bridge_path)
        return router

    async def _load_html(self) -> tuple[bytes, bytes]:
        if self._html is None or self._html_gz is None:

            def load() -> tuple[bytes, bytes]:
                path = importlib.resources.files("viser") / "client" / "build" / "index.html"
                html = path.read_bytes()
                return html, gzip.compress(html, compresslevel=6, mtime=0)

            html, html_gz = await run_in_threadpool(load)
            self._html, self._html_gz = html, html_gz
            return html, html_gz
        return self._html, self._html_gz

    def ws_url(self, request: Request, tab: str) -> str | None:
        """ws(s)://<Host><root_path>/viser/ws/<tab> for this request (None if Host is unusable)."""
        host = request.headers.get("host", "")
        if not _HOST_RE.match(host):
            return None
        scheme = "wss" if request.url.scheme in ("https", "wss") else "ws"
        root = request.scope.get("root_path", "").rstrip("/")
        return f"{scheme}://{host}{root}{self.prefix}/ws/{tab}"

    async def _page(self, request: Request) -> Response:
        q = request.query_params
        tab = q.get("tab")
        if tab is None or tab == "":
            tab = secrets.token_urlsafe(12)  # a viewer of its own (nothing will play on it)
        elif not valid_tab(tab):
            return JSONResponse({"detail": "tab: must be 1-64 characters of A-Z a-z 0-9 _ -"}, 400)
        want = self.ws_url(request, tab)
        if want is None:
            return JSONResponse({"detail": "Host: missing or malformed header"}, 400)
        if q.get("websocket") != want or q.get("tab") != tab or "hideViserLogo" not in q:
            params = [(k, v) for k, v in q.multi_items() if k not in ("tab", "websocket", "hideViserLogo")]
            params = [("tab", tab), ("hideViserLogo", ""), *params, ("websocket", want)]
            root = request.scope.get("root_path", "").rstrip("/")
            return RedirectResponse(
                f"{root}{self.prefix}/?{urllib.parse.urlencode(params)}",
                status_code=307,
                headers={"Cache-Control": "no-store"},
            )
        html, html_gz = await self._load_html()
        headers = {
            "Cache-Control": "no-cache",
            "X-Content-Type-Options": "nosniff",
            "Vary": "Accept-Encoding",
        }
        if "gzip" in request.headers.get("accept-encoding", ""):
            headers["Content-Encoding"] = "gzip"
            return Response(html_gz, media_type="text/html; charset=utf-8", headers=headers)
        return Response(html, media_type="text/html; charset=utf-8", headers=headers)

    async def _bridge_query(self, websocket: WebSocket) -> None:
        await self._bridge(websocket, websocket.query_params.get("tab", ""))

    async def _bridge_path(self, websocket: WebSocket, tab: str) -> None:
        await self._bridge(websocket, tab)

    @staticmethod
    def _origin_ok(websocket: WebSocket) -> bool:
        """Refuse cross-site pages (websocket hijacking)."""
        return origin_allowed(websocket.headers)

    async def _bridge(self, websocket: WebSocket, tab: str) -> None:
        """Pump bytes between the browser and the loopback viser for one tab."""
        if not valid_tab(tab) or not self._origin_ok(websocket):
            await websocket.close(code=1008)
            return
        offered = websocket.scope.get("subprotocols") or []
        proto = next((p for p in offered if isinstance(p, str) and p.startswith("viser-v")), None)
        port = self._port
        if proto is None:
            await websocket.close(code=1002)
            return
        if port is None or self._bridges >= self.max_bridges:
            await websocket.close(code=1013)  # try again later
            return
        self._bridges += 1
        task = asyncio.current_task()
        if task is not None:
            self._bridge_tasks.add(task)
        try:
            try:
                upstream = await websockets.asyncio.client.connect(
                    f"ws://{self._upstream_host}:{port}{_UPSTREAM_PREFIX}{tab}",
                    subprotocols=[websockets.Subprotocol(proto)],
                    max_size=self.max_server_message,
                    compression=None,
                    open_timeout=5,
                    close_timeout=1,
                    ping_interval=None,
                )
            except (TimeoutError, OSError, websockets.exceptions.WebSocketException):
                await websocket.close(code=1011)
                return
            try:
                await websocket.accept(subprotocol=upstream.subprotocol or proto)
                await self._pump(websocket, upstream)
            finally:
                await upstream.close()
        finally:
            self._bridges -= 1
            if task is not None:
                self._bridge_tasks.discard(task)

    async def _pump(self, websocket: WebSocket, upstream: websockets.asyncio.client.ClientConnection) -> None:
        close_code, close_reason = 1000, ""

        async def browser_to_viser() -> None:
            nonlocal close_code, close_reason
            while True:
                msg = await websocket.receive()
                if msg["type"] == "websocket.disconnect":
                    return
                data = msg.get("bytes")
                if data is None:  # viser speaks binary msgpack only
                    close_code, close_reason = 1003, "binary frames only"
                    return
                if len(data) > self.max_client_message:
                    close_code, close_reason = 1009, "message too big"
                    return
                await upstream.send(data)

        async def viser_to_browser() -> None:
            nonlocal close_code, close_reason
            try:
                async for data in upstream:
                    if isinstance(data, bytes):
                        await websocket.send_bytes(data)
                    else:
                        await websocket.send_text(data)
            except websockets.exceptions.ConnectionClosed:
                pass
            code = upstream.close_code
            if code is not None and code not in (1000, 1005, 1006):
                close_code, close_reason = code, upstream.close_reason or ""
            elif close_code == 1000:
                close_code = 1001  # viser went away (e.g. shutdown): the client will reconnect

        tasks = [asyncio.ensure_future(browser_to_viser()), asyncio.ensure_future(viser_to_browser())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for tk in tasks:
                tk.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)  # reap both pumps, nothing leaks
            if websocket.application_state == WebSocketState.CONNECTED and (
                websocket.client_state == WebSocketState.CONNECTED
            ):
                with contextlib.suppress(RuntimeError, WebSocketDisconnect, OSError):
                    await websocket.close(code=close_code, reason=close_reason[:120])
