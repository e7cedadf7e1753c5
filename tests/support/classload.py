"""A class of students as load: stream clients changing parameters (a new run every interval,
latest wins; slider steps or arbitrary values; JSON or binary chunks), 3D views reading their
tab's viser frames, a ping probe. ``run_load`` drives them against a server URL and returns
figures and, with ``validate``, every frame checked. Used by benchmarks/load_class.py (the
figures) and tests/lab/test_load.py (the correctness, short form)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import random
import re
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import orjson
import websockets
import websockets.asyncio.client
import websockets.exceptions

from .viser_client import SUBPROTOCOL, camera_message

# orjson writes keys in insertion order: every run frame starts {"type":"...","id":...
BIN_MAGIC = b"FXCH"  # the binary chunk frame of app/frames.py (its header, parsed here by hand)
BIN_HEAD = struct.Struct("<4sBBHIIHH")
HEAD_RE = re.compile(rb'^\{"type":"([a-z]+)","id":("(?:[^"\\]|\\.)*"|null|-?[0-9]+)')
SLIDERS = {  # path: (min, max, step, start) as in frontend/src/controls.js, ranges kept sane
    "plant.tip_mass": (0.005, 0.2, 0.001, 0.03),
    "controller.outer_pole": (4.0, 30.0, 0.5, 12.0),
}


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


# ------------------------------------------------------------------------------ server process figures


def family(pid: int) -> list[int]:
    """``pid`` and its descendants (the server's worker processes, app/workers.py)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for t in os.listdir(f"/proc/{p}/task"):
                todo.extend(int(k) for k in Path(f"/proc/{p}/task/{t}/children").read_text().split())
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


def machine_busy_seconds() -> tuple[float, float, float] | None:
    """(busy, total, steal) CPU seconds of the whole machine so far, from /proc/stat. Busy
    includes steal: the time a virtual machine's host gave its cores to someone else."""
    try:
        vals = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError):
        return None
    tick = os.sysconf("SC_CLK_TCK")
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)  # idle + iowait
    steal = vals[7] if len(vals) > 7 else 0
    return (sum(vals) - idle) / tick, sum(vals) / tick, steal / tick


# ------------------------------------------------------------------------------ clients


@dataclass
class StreamStats:
    tab: str
    sent: int = 0
    started: int = 0  # runs the server computed and began to send (a started frame came)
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
                 values: str = "slider", fmt: str = "json", chunk: int | None = None) -> None:
        self.url = f"{base_ws}/api/v1/stream?tab={tab}"
        self.chunk = chunk  # samples per chunk frame asked (None: the server's default)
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
        if self.chunk is not None:
            msg["chunk"] = self.chunk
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
            self.st.started += 1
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
        """A binary chunk (app/frames.py): the header is read, the layout checked in validate mode."""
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
            self.url, subprotocols=[websockets.Subprotocol(SUBPROTOCOL)], max_size=64 << 20,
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
                   values: str = "slider", fmt: str = "json",
                   chunk: int | None = None) -> dict[str, Any]:
    """Run the class against a server at `base_url`; returns the figures and the clients.
    `linger`: seconds the 3D views stay open after the last run completed (a run restarts its
    tab's playback, so during the drags the arms mostly show the start of each run)."""
    base_ws = base_url.replace("http://", "ws://", 1)
    rng = random.Random(seed)
    # the tab ids (the students) from their own seed: a second pass can be the same class again
    id_rng = random.Random(seed if tab_seed is None else tab_seed)
    ids = [f"lab{i}x{id_rng.getrandbits(48):012x}" for i in range(max(clients, tabs))]
    streams = [StreamClient(base_ws, ids[i], random.Random(rng.getrandbits(64)), validate,
                            values, fmt, chunk) for i in range(clients)]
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
        "runs": {"sent": sent, "started": sum(s.st.started for s in streams),
                 "completed": completed, "superseded": sent - completed,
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
