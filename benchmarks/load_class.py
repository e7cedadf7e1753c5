"""A class of 30 or 100: many students changing parameters at once, each with the 3D view open.

Starts `python -m app serve` on a free loopback port (or uses --url), then for --seconds:

- --clients websocket clients on /api/v1/stream?tab=<id>, each sending a new run every --interval
  seconds. --values arbitrary (the default): plant.tip_mass and controller.outer_pole drawn at
  full precision within the sliders' ranges, as number boxes and scripts send them (every run a
  fresh controller design); --values slider: a drag, a random walk on the dashboard's slider steps
  (0.001 kg, 0.5 rad/s). --format binary (the default, as the dashboard asks) or json chunks.
  Latest wins on the server: a run still in flight
  when the next one arrives is superseded. Measured: request-to-`done` of the runs that complete,
  the runs superseded (sent, never done), and every error (error frames, malformed or out-of-order
  frames, a done of the wrong id, a dropped socket);
- --tabs viser clients on the /viser/ws/<id> bridge (the same tab ids as the stream clients, so
  every run also plays on its tab's 3D arm), reading frames continuously;
- a probe socket sending `ping` every 0.1 s: the event loop's responsiveness under load.

The server's RSS (VmRSS of /proc/<pid>/status) before, right after and after --idle seconds of
idle, its CPU time over the load, and its threads are reported. Prints JSON; with --check the exit
status is 1 when a target is missed (zero errors, p95 request-to-done <= --p95-target ms, memory
flat: the RSS after idle within --rss-slack MiB of the RSS a third into the load, once the working
set is built; with --passes N the class runs N times and the last pass may add <= slack/4 MiB).
The machine's CPU use by other processes meanwhile is reported too: the figures mean little when
something else is eating the cores.

The server's RSS and CPU include its worker processes (app/workers.py). One load generator stands
in for a class of machines: the server is started with per-client stream and 3D-view limits
raised to the class size (FLEXARM_MAX_STREAMS_PER_CLIENT, FLEXARM_MAX_BRIDGES_PER_CLIENT).

Usage: python benchmarks/load_class.py [--clients 100 --seconds 30 --interval 0.1 --tabs 30
       --p95-target 150 --completed-target 0.9 --check]
tests/lab/test_load.py runs `run_load` in a short form with full frame validation.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import json
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import msgpack
import orjson
import websockets
import websockets.asyncio.client
import websockets.exceptions

ROOT = Path(__file__).resolve().parents[1]
VISER_SUBPROTOCOL = "viser-v1.1.1"  # pyproject pins viser==1.1.1; the bridge refuses others
# orjson writes keys in insertion order: every run frame starts {"type":"...","id":...
BIN_MAGIC = b"FXCH"  # the binary chunk frame of app/frames.py (its header, parsed here by hand)
BIN_HEAD = struct.Struct("<4sBBHIIHH")
HEAD_RE = re.compile(rb'^\{"type":"([a-z]+)","id":("(?:[^"\\]|\\.)*"|null|-?[0-9]+)')
SLIDERS = {  # path: (min, max, step, start) as in frontend/src/controls.js, ranges kept sane
    "plant.tip_mass": (0.005, 0.2, 0.001, 0.03),
    "controller.outer_pole": (4.0, 30.0, 0.5, 12.0),
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def pct(v: list[float], q: float) -> float | None:
    if not v:
        return None
    s = sorted(v)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))]


def summary_ms(v: list[float]) -> dict[str, float | None]:
    def ms(x: float | None) -> float | None:
        return None if x is None else round(1000.0 * x, 2)

    return {"n": len(v), "p50": ms(pct(v, 0.5)), "p95": ms(pct(v, 0.95)), "p99": ms(pct(v, 0.99)),
            "max": ms(max(v) if v else None), "mean": ms(sum(v) / len(v) if v else None)}


# ------------------------------------------------------------------------------ server process


def family(pid: int) -> list[int]:
    """``pid`` and its descendants (the server's worker processes)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for t in os.listdir(f"/proc/{p}/task"):
                kids = Path(f"/proc/{p}/task/{t}/children").read_text().split()
                todo.extend(int(k) for k in kids)
        except OSError:
            continue
    return out


def rss_mib(pid: int) -> float | None:
    """RSS of the server and its worker processes [MiB]."""
    vals = [r for r in (_rss_one(p) for p in family(pid)) if r is not None]
    return round(sum(vals), 1) if vals else None


def _rss_one(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return round(int(line.split()[1]) / 1024.0, 1)
    except OSError:
        return None
    return None


def threads_of(pid: int) -> int | None:
    try:
        return len(os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return None


def cpu_seconds(pid: int) -> float | None:
    """CPU time of the server and its worker processes [s]."""
    vals = [c for c in (_cpu_one(p) for p in family(pid)) if c is not None]
    return sum(vals) if vals else None


def _cpu_one(pid: int) -> float | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def machine_busy_seconds() -> tuple[float, float] | None:
    """(busy, total) CPU seconds of the whole machine so far, from /proc/stat."""
    try:
        vals = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError):
        return None
    tick = os.sysconf("SC_CLK_TCK")
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)  # idle + iowait
    return (sum(vals) - idle) / tick, sum(vals) / tick


class ServerProcess:
    """`python -m app serve` on a free loopback port, stopped with SIGINT (uvicorn's graceful
    shutdown), killed if it does not exit in time."""

    def __init__(self, env: dict[str, str] | None = None, port: int | None = None) -> None:
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        full_env = {**os.environ, **(env or {})}
        # stderr to a file, never a pipe: a chatty server must not block on a full pipe
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (closed in stop())
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(self.port),
             "--log-level", "warning"],
            cwd=ROOT, env=full_env, stdout=subprocess.DEVNULL, stderr=self._log)
        self.exit_seconds: float | None = None
        self.stderr = ""

    @property
    def pid(self) -> int:
        return self.proc.pid

    def wait_healthy(self, timeout: float = 300.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self._drain()}")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{self.url}/healthz", timeout=2).status_code == 200:
                    return
            time.sleep(0.1)
        raise RuntimeError(f"server not healthy after {timeout:.0f} s")

    def _drain(self) -> str:
        with contextlib.suppress(ValueError, OSError):
            self._log.seek(0)
            self.stderr = self._log.read().decode(errors="replace")
        return self.stderr[-4000:]

    def stop(self, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            t0 = time.monotonic()
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
                self.exit_seconds = round(time.monotonic() - t0, 2)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self._drain()
        self._log.close()
        return int(self.proc.returncode)

    def __enter__(self) -> ServerProcess:
        try:
            self.wait_healthy()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


# ------------------------------------------------------------------------------ clients


@dataclass
class StreamStats:
    tab: str
    sent: int = 0
    completed: int = 0
    errors: list[str] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)
    frames: int = 0
    bytes: int = 0
    last_sent: str | None = None
    last_done: str | None = None  # id of the last run that completed


def _seq(run_id: str) -> int:
    return int(run_id.rsplit("-", 1)[1])


class StreamClient:
    """One dashboard tab's run stream. In `validate` mode every frame is parsed and checked
    (offsets contiguous, lengths as announced, ids in order, nothing of an older run after a
    newer one started); otherwise only the frame's head is read for chunks (to keep the load
    generator, which shares the machine, cheap) and other frames are parsed in full."""

    def __init__(self, base_ws: str, tab: str, rng: random.Random, validate: bool,
                 values: str = "slider", fmt: str = "json") -> None:
        self.url = f"{base_ws}/api/v1/stream?tab={tab}"
        self.st = StreamStats(tab)
        self.rng = rng
        self.validate = validate
        self.arbitrary = values == "arbitrary"
        self.fmt = fmt
        self.values = {k: v[3] for k, v in SLIDERS.items()}
        self.sent_at: dict[str, float] = {}
        self.newest_started = -1  # sequence number of the newest run that started
        self.expect: dict[str, list[int]] = {}  # run id -> [next offset, n]
        self.signals: dict[str, int] = {}  # run id -> signal count its started frame announced
        self.ws: websockets.asyncio.client.ClientConnection | None = None
        self.idle = asyncio.Event()  # set when the last sent run is settled
        self.idle.set()

    def _err(self, msg: str) -> None:
        if len(self.st.errors) < 20:
            self.st.errors.append(msg)
        else:
            self.st.errors.append("...")

    def scenario(self) -> dict[str, Any]:
        """The next parameters: arbitrary values in the sliders' ranges, or a drag (a few
        steps of the slider)."""
        out: dict[str, Any] = {}
        for path, (lo, hi, step, _) in SLIDERS.items():
            group, name = path.split(".")
            if self.arbitrary:  # full precision: no two runs share a controller design
                out.setdefault(group, {})[name] = self.rng.uniform(lo, hi)
                continue
            v = self.values[path] + step * self.rng.randint(-4, 4)
            v = round(min(hi, max(lo, v)) / step) * step
            self.values[path] = v
            group, name = path.split(".")
            out.setdefault(group, {})[name] = round(v, 6)
        return out

    async def connect(self) -> None:
        self.ws = await websockets.asyncio.client.connect(
            self.url, max_size=16 << 20, open_timeout=20, close_timeout=3, ping_interval=None)

    async def send_run(self) -> None:
        assert self.ws is not None
        run_id = f"{self.st.tab}-{self.st.sent}"
        msg = {"type": "run", "id": run_id, "scenario": self.scenario(), "pace": "fast",
               "format": self.fmt}
        self.sent_at[run_id] = time.perf_counter()
        self.st.last_sent = run_id
        self.st.sent += 1
        self.idle.clear()
        await self.ws.send(orjson.dumps(msg).decode())

    async def reader(self) -> None:
        assert self.ws is not None
        try:
            while True:
                raw = await self.ws.recv(decode=False)
                now = time.perf_counter()
                self.st.frames += 1
                self.st.bytes += len(raw)
                self._frame(raw, now)
        except websockets.exceptions.ConnectionClosedOK:
            pass
        except websockets.exceptions.ConnectionClosed as e:
            self._err(f"socket closed: {e}")
        finally:
            self.idle.set()

    def _frame(self, raw: bytes, now: float) -> None:
        if raw[:4] == BIN_MAGIC:
            self._binary(raw)
            return
        head = HEAD_RE.match(raw[:200])
        if head is None:
            kind, rid = None, None
        else:
            kind = head.group(1).decode()
            rid = orjson.loads(head.group(2))
        if kind == "chunk" and not self.validate:
            return
        try:
            m = orjson.loads(raw)
        except orjson.JSONDecodeError as e:
            self._err(f"invalid JSON frame: {e}")
            return
        if not isinstance(m, dict):
            self._err(f"frame is not an object: {raw[:80]!r}")
            return
        kind, rid = m.get("type"), m.get("id")
        if kind == "error":
            self._err(f"error frame: {m.get('field')}: {m.get('detail')}")
            if rid == self.st.last_sent:
                self.idle.set()
            return
        if kind not in ("started", "chunk", "done"):
            self._err(f"unexpected frame type {kind!r}")
            return
        if not isinstance(rid, str) or rid not in self.sent_at:
            self._err(f"{kind} of an id never sent: {rid!r}")
            return
        seq = _seq(rid)
        if kind == "started":
            if seq <= self.newest_started:
                self._err(f"started {rid} after a newer run started")
            self.newest_started = seq
            self.expect[rid] = [0, int(m["n"])]
            if self.fmt == "binary":
                self.signals[rid] = len(m.get("signals") or ())
            return
        if seq < self.newest_started:
            self._err(f"{kind} of {rid} after newer run {self.newest_started} started")
            return
        if kind == "chunk":
            exp = self.expect.get(rid)
            if exp is None or m["offset"] != exp[0]:
                self._err(f"chunk of {rid} at offset {m['offset']}, expected {exp and exp[0]}")
                return
            lengths = {len(m[k]) for k in m if isinstance(m[k], list)}
            if len(lengths) != 1:
                self._err(f"chunk of {rid}: signals of different lengths {lengths}")
                return
            exp[0] += lengths.pop()
            return
        # done
        exp = self.expect.pop(rid, None)
        if self.validate and (exp is None or exp[0] != exp[1]):
            self._err(f"done of {rid} after {exp and exp[0]} of {exp and exp[1]} samples")
        if not isinstance(m.get("metrics"), dict):
            self._err(f"done of {rid} without metrics")
        self.st.completed += 1
        self.st.last_done = rid
        self.st.latencies.append(now - self.sent_at[rid])
        for old in [k for k in self.expect if _seq(k) < seq]:
            del self.expect[old]
        for old in [k for k in self.signals if _seq(k) <= seq]:
            del self.signals[old]
        if rid == self.st.last_sent:
            self.idle.set()

    def _binary(self, raw: bytes) -> None:
        """A binary chunk (app/frames.py): the header is read, the arrays only in validate mode."""
        if self.fmt != "binary":
            self._err("binary chunk on a json stream")
            return
        try:
            _, ver, dtype, nsig, off, n, ilen, nlen = BIN_HEAD.unpack_from(raw)
            rid = orjson.loads(raw[BIN_HEAD.size : BIN_HEAD.size + ilen])
        except (struct.error, orjson.JSONDecodeError) as e:
            self._err(f"malformed binary chunk: {e}")
            return
        if not isinstance(rid, str) or rid not in self.sent_at:
            self._err(f"binary chunk of an id never sent: {rid!r}")
            return
        if _seq(rid) < self.newest_started:
            self._err(f"chunk of {rid} after newer run {self.newest_started} started")
            return
        exp = self.expect.get(rid)
        if exp is None or off != exp[0]:
            self._err(f"chunk of {rid} at offset {off}, expected {exp and exp[0]}")
            return
        if self.validate:
            start = BIN_HEAD.size + ilen + nlen
            start += -start % 8
            want = self.signals.get(rid)
            if (ver, dtype, nsig) != (1, 1, want) or len(raw) != start + 8 * n * nsig:
                self._err(f"binary chunk of {rid}: bad layout ({ver}, {dtype}, {nsig}, {len(raw)} bytes)")
                return
        exp[0] += n

    async def close(self) -> None:
        if self.ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.ws.close(), 5)


def camera_message() -> bytes:
    """The first message a viser client sends; viser counts a client as connected after it."""
    return msgpack.packb({
        "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.3, -0.9, 0.8],
        "fov": 0.9, "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640,
        "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]})


@dataclass
class TabStats:
    tab: str
    frames: int = 0
    bytes: int = 0
    errors: list[str] = field(default_factory=list)
    raw: list[bytes] = field(default_factory=list)  # the first frames, kept when asked


class ViserTab:
    """A browser's 3D view: the viser client protocol through the /viser/ws/<tab> bridge. It reads
    every frame (counting them); decoding is left to the caller (see tests/lab/test_load.py)."""

    def __init__(self, base_ws: str, tab: str, keep: int = 0) -> None:
        self.url = f"{base_ws}/viser/ws/{tab}"
        self.st = TabStats(tab)
        self.keep = keep
        self.ws: websockets.asyncio.client.ClientConnection | None = None
        self.closing = False

    async def connect(self) -> None:
        self.ws = await websockets.asyncio.client.connect(
            self.url, subprotocols=[websockets.Subprotocol(VISER_SUBPROTOCOL)], max_size=64 << 20,
            compression=None, open_timeout=20, close_timeout=3, ping_interval=None)
        await self.ws.send(camera_message())

    async def reader(self) -> None:
        assert self.ws is not None
        try:
            async for raw in self.ws:
                self.st.frames += 1
                self.st.bytes += len(raw)
                if len(self.st.raw) < self.keep and isinstance(raw, bytes):
                    self.st.raw.append(raw)
        except websockets.exceptions.ConnectionClosed as e:
            if not self.closing:
                self.st.errors.append(f"viser socket closed: {e}")
        else:
            if not self.closing:
                self.st.errors.append("viser socket closed by the server")

    async def close(self) -> None:
        self.closing = True
        if self.ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.ws.close(), 5)


async def _probe(base_ws: str, stop: asyncio.Event, out: list[float], errors: list[str]) -> None:
    """Ping the stream endpoint every 0.1 s: how long the server's loop takes to answer."""
    async with websockets.asyncio.client.connect(f"{base_ws}/api/v1/stream?tab=probe",
                                                 open_timeout=20, ping_interval=None) as ws:
        i = 0
        while not stop.is_set():
            t0 = time.perf_counter()
            await ws.send(json.dumps({"type": "ping", "id": f"p{i}"}))
            try:
                async with asyncio.timeout(10):
                    m = json.loads(await ws.recv())
            except TimeoutError:
                errors.append("probe: no pong within 10 s")
                return
            if m.get("type") != "pong" or m.get("id") != f"p{i}":
                errors.append(f"probe: unexpected {m!r:.80}")
            out.append(time.perf_counter() - t0)
            i += 1
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), 0.1)


# ------------------------------------------------------------------------------ the load


async def run_load(base_url: str, *, clients: int = 30, seconds: float = 30.0, interval: float = 0.1,
                   tabs: int = 30, seed: int = 0, validate: bool = False, keep_viser_frames: int = 0,
                   drain: float = 15.0, linger: float = 0.0, tab_seed: int | None = None,
                   values: str = "slider", fmt: str = "json") -> dict[str, Any]:
    """Run the class against a server at `base_url`; returns the figures and the clients.
    `linger`: seconds the 3D views stay open after the last run completed (a run restarts its
    tab's playback, so during the drags the arms mostly show the start of each run)."""
    base_ws = base_url.replace("http://", "ws://", 1)
    rng = random.Random(seed)
    # the tab ids (the students) from their own seed: a second pass can be the same class again
    id_rng = random.Random(seed if tab_seed is None else tab_seed)
    ids = [f"lab{i}x{id_rng.getrandbits(48):012x}" for i in range(max(clients, tabs))]
    streams = [StreamClient(base_ws, ids[i], random.Random(rng.getrandbits(64)), validate,
                            values, fmt) for i in range(clients)]
    views = [ViserTab(base_ws, ids[i], keep_viser_frames) for i in range(tabs)]
    setup_errors: list[str] = []
    probe_rtt: list[float] = []
    probe_errors: list[str] = []

    async def open_all() -> None:
        await asyncio.gather(*(v.connect() for v in views), *(s.connect() for s in streams))

    try:
        await asyncio.wait_for(open_all(), 60)
    except Exception as e:  # counted, then the figures show what did connect
        setup_errors.append(f"connect: {type(e).__name__}: {e}")
    readers = [asyncio.ensure_future(c.reader()) for c in (*streams, *views) if c.ws is not None]
    stop = asyncio.Event()
    probe = asyncio.ensure_future(_probe(base_ws, stop, probe_rtt, probe_errors))
    await asyncio.sleep(0.5)  # the viser clients get their arms

    async def drag(c: StreamClient, phase: float) -> None:
        if c.ws is None:
            return
        await asyncio.sleep(phase)
        t0 = time.perf_counter()
        k = 0
        while True:
            target = t0 + k * interval
            now = time.perf_counter()
            if target - t0 >= seconds:
                return
            if target > now:
                await asyncio.sleep(target - now)
            try:
                await c.send_run()
            except websockets.exceptions.ConnectionClosed as e:
                c._err(f"send failed: {e}")
                return
            k = max(k + 1, int((time.perf_counter() - t0) / interval))  # a late sender skips, never bursts

    t_start = time.perf_counter()
    await asyncio.gather(*(drag(c, interval * i / max(1, clients)) for i, c in enumerate(streams)))
    load_seconds = time.perf_counter() - t_start
    # the last run of every client must complete (nothing supersedes it)
    drain_t0 = time.perf_counter()
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(asyncio.gather(*(c.idle.wait() for c in streams)), drain)
    drain_seconds = time.perf_counter() - drain_t0
    stop.set()
    if linger > 0:
        await asyncio.sleep(linger)
    with contextlib.suppress(BaseException):
        await asyncio.wait_for(probe, 12)
    if probe.done() and not probe.cancelled() and probe.exception() is not None:
        probe_errors.append(f"probe: {probe.exception()!r}")
    await asyncio.gather(*(c.close() for c in (*streams, *views)))
    for r in readers:
        with contextlib.suppress(BaseException):
            await asyncio.wait_for(r, 5)

    errors = [*setup_errors, *probe_errors]
    for s in streams:
        errors += [f"{s.st.tab}: {e}" for e in s.st.errors]
        if s.st.sent and s.st.last_done != s.st.last_sent:
            errors.append(f"{s.st.tab}: last run {s.st.last_sent} did not complete "
                          f"(last done {s.st.last_done})")
    for v in views:
        errors += [f"{v.st.tab}: {e}" for e in v.st.errors]
    lat = [x for s in streams for x in s.st.latencies]
    sent = sum(s.st.sent for s in streams)
    completed = sum(s.st.completed for s in streams)
    return {
        "errors": len(errors),
        "error_samples": errors[:10],
        "runs": {"sent": sent, "completed": completed, "superseded": sent - completed,
                 "completed_fraction": round(completed / sent, 4) if sent else None,
                 "per_second": round(sent / load_seconds, 1) if load_seconds else None},
        "request_to_done_ms": summary_ms(lat),
        "probe_ping_ms": summary_ms(probe_rtt),
        "stream": {"frames": sum(s.st.frames for s in streams),
                   "MiB": round(sum(s.st.bytes for s in streams) / 2**20, 1)},
        "viser": {"tabs": len(views), "connected": sum(v.ws is not None for v in views),
                  "frames": sum(v.st.frames for v in views),
                  "MiB": round(sum(v.st.bytes for v in views) / 2**20, 2),
                  "min_frames_per_tab": min((v.st.frames for v in views), default=0)},
        "load_seconds": round(load_seconds, 2),
        "drain_seconds": round(drain_seconds, 2),
        "_streams": streams,
        "_views": views,
    }


async def _measured(srv: ServerProcess | None, base_url: str, args: argparse.Namespace) -> dict[str, Any]:
    pid = srv.pid if srv is not None else None
    before = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)} if pid else {}
    cpu0, t0 = (cpu_seconds(pid) if pid else None), time.perf_counter()
    own0 = time.process_time()
    mach0 = machine_busy_seconds()
    timeline: list[float] = []

    async def sample_rss() -> None:  # the server's RSS once a second during the load
        while pid:
            r = rss_mib(pid)
            if r is not None:
                timeline.append(r)
            await asyncio.sleep(1.0)

    sampler = asyncio.ensure_future(sample_rss())
    try:
        out = await run_load(base_url, clients=args.clients, seconds=args.seconds,
                             interval=args.interval, tabs=args.tabs, seed=args.seed,
                             validate=args.validate, values=args.values, fmt=args.format)
    finally:
        sampler.cancel()
    wall = time.perf_counter() - t0
    own = time.process_time() - own0
    out["load_generator_cpu_percent_of_one_core"] = round(100.0 * own / wall, 1)
    mach1 = machine_busy_seconds()
    srv_cpu = ((cpu_seconds(pid) or cpu0) - cpu0) if pid and cpu0 is not None else 0.0
    if mach0 and mach1:
        # the machine is shared: what everything else took meanwhile (it skews the figures)
        busy = mach1[0] - mach0[0]
        out["machine"] = {"busy_percent_of_one_core": round(100.0 * busy / wall, 1),
                          "others_percent_of_one_core": round(100.0 * max(0.0, busy - own - srv_cpu)
                                                              / wall, 1),
                          "cores": os.cpu_count()}
    server: dict[str, Any] = {}
    if pid:
        cpu1 = cpu_seconds(pid)
        after = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)}
        await asyncio.sleep(args.idle)
        idle = {"rss_mib": rss_mib(pid), "threads": threads_of(pid)}
        # the same class (tab ids) again, dragging other values: a leak would show as RSS growing
        # pass after pass (bounded caches fill up, then stay)
        again = []
        for k in range(1, args.passes):
            o = await run_load(base_url, clients=args.clients, seconds=args.seconds,
                               interval=args.interval, tabs=args.tabs, seed=args.seed + k,
                               tab_seed=args.seed, values=args.values, fmt=args.format)
            again.append({"errors": o["errors"], "p95_ms": o["request_to_done_ms"]["p95"],
                          "completed": o["runs"]["completed"], "rss_mib_after": rss_mib(pid)})
            out["errors"] += o["errors"]
            out["error_samples"] += o["error_samples"][:5]
        if again:
            await asyncio.sleep(args.idle)
            idle["rss_mib_after_all_passes"] = rss_mib(pid)
            out["more_passes"] = again
        server = {"before": before, "after": after, "after_idle": idle,
                  "rss_mib_during": {"max": max(timeline, default=None),
                                     "warm": timeline[len(timeline) // 3] if timeline else None,
                                     "every_5s": timeline[::5]},
                  "cpu_percent_of_one_core": (round(100.0 * (cpu1 - cpu0) / wall, 1)
                                              if cpu0 is not None and cpu1 is not None else None),
                  "cores": os.cpu_count()}
    async with httpx.AsyncClient(timeout=10) as http:
        try:
            health = (await http.get(f"{base_url}/healthz")).json()
        except httpx.HTTPError as e:
            health = {"error": repr(e)}
    server["healthz_after"] = health
    out["server"] = server
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=30, help="stream clients (dashboard tabs)")
    ap.add_argument("--seconds", type=float, default=30.0, help="how long they drag")
    ap.add_argument("--interval", type=float, default=0.1, help="seconds between runs of one client")
    ap.add_argument("--tabs", type=int, default=30, help="viser clients (3D views)")
    ap.add_argument("--idle", type=float, default=10.0, help="idle seconds before the last RSS reading")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--passes", type=int, default=1, help="run the class this many times (memory check)")
    ap.add_argument("--validate", action="store_true", help="parse and check every frame")
    ap.add_argument("--url", help="use a running server instead of starting one (no RSS/CPU figures)")
    ap.add_argument("--values", choices=("arbitrary", "slider"), default="arbitrary",
                    help="parameter values: arbitrary floats (number boxes, scripts) or slider steps")
    ap.add_argument("--format", choices=("binary", "json"), default="binary",
                    help="chunk frames asked for (the dashboard asks binary)")
    ap.add_argument("--p95-target", type=float, default=150.0, help="p95 request-to-done target [ms]")
    ap.add_argument("--completed-target", type=float, default=0.9,
                    help="fraction of runs that must complete (not superseded)")
    ap.add_argument("--rss-slack", type=float, default=16.0,
                    help="allowed RSS growth after the warm-up (a third into the load) [MiB]")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)
    if not (1 <= args.clients <= 500 and 0 <= args.tabs <= 500 and 0 < args.seconds <= 600
            and 0.01 <= args.interval <= 10 and 1 <= args.passes <= 10):
        ap.error("clients 1-500, tabs 0-500, seconds (0, 600], interval [0.01, 10], passes 1-10")

    srv = None
    if args.url:
        base_url = args.url.rstrip("/")
    else:
        # one load generator is the whole class: its per-client limits are the class size
        size = str(max(args.clients, args.tabs) + 8)
        srv = ServerProcess(env={"FLEXARM_MAX_STREAMS_PER_CLIENT": size,
                                 "FLEXARM_MAX_BRIDGES_PER_CLIENT": size})
        srv.__enter__()
        base_url = srv.url
    try:
        out = asyncio.run(_measured(srv, base_url, args))
    finally:
        if srv is not None:
            rc = srv.stop()
    out.pop("_streams"), out.pop("_views")
    if srv is not None:
        out["server"]["exit_code"] = rc
        out["server"]["exit_seconds"] = srv.exit_seconds
    p95 = out["request_to_done_ms"]["p95"]
    srv_fig = out["server"]
    rss_ok = True
    if srv is not None and srv_fig["before"].get("rss_mib") and srv_fig["after_idle"].get("rss_mib"):
        # the working set builds up in the first seconds (thread stacks, malloc arenas, socket
        # buffers, the bounded caches); "flat" is what comes after: from a third into the first
        # pass to the end (after idle, after every pass)
        warm = srv_fig["rss_mib_during"]["warm"] or srv_fig["after"]["rss_mib"]
        last = srv_fig["after_idle"].get("rss_mib_after_all_passes") or srv_fig["after_idle"]["rss_mib"]
        srv_fig["rss_mib_growth"] = {"working_set": round(warm - srv_fig["before"]["rss_mib"], 1),
                                     "after_warm_up": round(last - warm, 1)}
        rss_ok = last - warm <= args.rss_slack
        if out.get("more_passes"):
            # several passes: the allocator's high-water mark steps up once more on the second
            # one (new peaks), then it stays; flat = the last pass added at most slack/4
            after = [srv_fig["after"]["rss_mib"], *(p["rss_mib_after"] for p in out["more_passes"])]
            steps = [round(b - a, 1) for a, b in itertools.pairwise(after)]
            srv_fig["rss_mib_growth"]["per_pass"] = steps
            rss_ok = steps[-1] <= args.rss_slack / 4
    out["config"] = {k: getattr(args, k) for k in ("clients", "seconds", "interval", "tabs", "seed",
                                                   "passes", "validate", "values", "format")}
    out["targets"] = {"zero_errors": out["errors"] == 0,
                      f"p95_le_{args.p95_target:g}ms": p95 is not None and p95 <= args.p95_target,
                      "memory_flat": rss_ok,
                      f"completed_ge_{args.completed_target:g}": (
                          (out["runs"]["completed_fraction"] or 0.0) >= args.completed_target)}
    out["pass"] = all(out["targets"].values())
    print(json.dumps(out, indent=2))
    return 0 if out["pass"] or not args.check else 1


if __name__ == "__main__":
    sys.exit(main())
