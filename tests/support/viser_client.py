"""A minimal headless viser client for tests: speaks viser's websocket protocol.

Server -> client frames (viser 1.1.x "hybrid" format):
    [8 B] msgpack size (LE u64) [8 B] zstd size (LE u64) [zstd(msgpack)] [pad to 8] [binary buffers]
where the msgpack is {"messages": [...], "timestampSec": f, "binaryBufferLengths": [...]} and numpy
arrays inside messages are placeholders {"__binary_index": i, "dtype": "<f4"} into the buffers
(each 8-byte aligned). Client -> server frames are plain msgpack of one message dict.

A client counts as connected on the server after its first ``ViewerCameraMessage``, which
``connect()`` sends. ``ViserTestClient`` keeps the scene it was told about, keyed by
(owner, name): owner "" is the broadcast scope, anything else a client-scoped variant.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field
from typing import Any

import msgpack
import numpy as np
import viser
import websockets
import websockets.asyncio.client
import zstandard

SUBPROTOCOL = f"viser-v{viser.__version__}"


def decode_frame(buf: bytes) -> list[dict[str, Any]]:
    """One websocket frame from viser -> its list of message dicts (arrays as numpy)."""
    msgpack_size = int.from_bytes(buf[0:8], "little")
    zstd_size = int.from_bytes(buf[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(buf[16 : 16 + zstd_size], max_output_size=msgpack_size)
    data = msgpack.unpackb(inner, raw=False, strict_map_key=False)
    lengths = data.get("binaryBufferLengths") or []
    offsets = []
    off = 16 + zstd_size
    for n in lengths:
        off += (8 - off % 8) % 8
        offsets.append(off)
        off += n

    def fix(obj: Any) -> Any:
        if isinstance(obj, dict):
            if "__binary_index" in obj and "dtype" in obj:
                i = obj["__binary_index"]
                dt = np.dtype(obj["dtype"])
                return np.frombuffer(buf, dtype=dt, count=lengths[i] // dt.itemsize, offset=offsets[i]).copy()
            return {k: fix(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [fix(v) for v in obj]
        return obj

    return [fix(m) for m in data["messages"]]


def camera_message() -> bytes:
    return msgpack.packb(
        {
            "type": "ViewerCameraMessage",
            "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.3, -0.9, 0.8],
            "fov": 0.9,
            "near": 0.01,
            "far": 100.0,
            "image_height": 480,
            "image_width": 640,
            "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0],
        }
    )


@dataclass
class Node:
    type: str
    props: dict[str, Any]
    wxyz: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    position: tuple[float, ...] = (0.0, 0.0, 0.0)
    visible: bool = True


@dataclass
class Event:
    at: float  # monotonic arrival time
    type: str
    owner: str
    name: str
    payload: Any


@dataclass
class ViserTestClient:
    url: str
    subprotocol: str | None = SUBPROTOCOL
    headers: dict[str, str] | None = None
    nodes: dict[tuple[str, str], Node] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    frames: int = 0
    bytes: int = 0
    closed: bool = False
    ws: websockets.asyncio.client.ClientConnection | None = None
    _task: asyncio.Task[None] | None = None

    async def connect(self, timeout: float = 5.0) -> ViserTestClient:
        self.ws = await websockets.asyncio.client.connect(
            self.url,
            subprotocols=[websockets.Subprotocol(self.subprotocol)] if self.subprotocol else None,
            additional_headers=self.headers,
            max_size=64 << 20,
            compression=None,
            open_timeout=timeout,
            close_timeout=2,
            ping_interval=None,
        )
        await self.ws.send(camera_message())
        self._task = asyncio.ensure_future(self._reader())
        return self

    async def _reader(self) -> None:
        assert self.ws is not None
        try:
            async for raw in self.ws:
                assert isinstance(raw, bytes)
                self.frames += 1
                self.bytes += len(raw)
                now = time.monotonic()
                for m in decode_frame(raw):
                    self._apply(now, m)
        except websockets.exceptions.ConnectionClosed:
            pass
        finally:
            self.closed = True

    def _apply(self, now: float, m: dict[str, Any]) -> None:
        typ = m.get("type", "")
        name = m.get("name")
        if name is None:
            return
        owner = m.get("owner", "")
        key = (owner, name)
        payload: Any = None
        if "props" in m:  # a node creation (scene node messages carry props)
            self.nodes[key] = Node(typ, dict(m["props"]))
            payload = m["props"]
        elif typ == "SetOrientationMessage":
            node = self.nodes.get(key)
            payload = tuple(m["wxyz"])
            if node is not None:
                node.wxyz = payload
        elif typ == "SetPositionMessage":
            node = self.nodes.get(key)
            payload = tuple(m["position"])
            if node is not None:
                node.position = payload
        elif typ == "SceneNodeUpdateMessage":
            node = self.nodes.get(key)
            payload = m["updates"]
            if node is not None:
                node.props.update(m["updates"])
        elif typ == "SetSceneNodeVisibilityMessage":
            node = self.nodes.get(key)
            payload = m["visible"]
            if node is not None:
                node.visible = bool(m["visible"])
        elif typ == "RemoveSceneNodeMessage":
            self.nodes.pop(key, None)
        self.events.append(Event(now, typ, owner, name, payload))

    # ------------------------------------------------------------------ queries

    def own(self, name: str) -> Node | None:
        """This client's own (client-scoped) variant of a node."""
        for (owner, n), node in self.nodes.items():
            if n == name and owner != "":
                return node
        return None

    def owners(self) -> set[str]:
        return {e.owner for e in self.events}

    def updates(self, name: str, typ: str, since: float = 0.0, owner: str | None = None) -> list[Event]:
        """Events of one type for a node (any scope unless ``owner``), arrived at or after ``since``."""
        return [
            e
            for e in self.events
            if e.name == name and e.type == typ and e.at >= since and (owner is None or e.owner == owner)
        ]

    async def wait_for(self, predicate: Any, timeout: float = 5.0, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if self.closed:
                raise AssertionError(f"connection closed while waiting for {what}")
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout}s waiting for {what}")
            await asyncio.sleep(0.01)

    async def close(self) -> None:
        if self.ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.ws.close(), 3)
        if self._task is not None:
            with contextlib.suppress(BaseException):
                await asyncio.wait_for(self._task, 3)

    async def __aenter__(self) -> ViserTestClient:
        return await self.connect()

    async def __aexit__(self, *exc: object) -> None:
        await self.close()


def tip_angle(client: ViserTestClient) -> float:
    """World angle of the tip of this client's arm: hub rotation applied to the local tip."""
    hub = client.own("/arm")
    beam = client.own("/arm/beam")
    assert hub is not None and beam is not None
    pts = np.asarray(beam.props["points"], dtype=np.float64).reshape(-1, 3)
    w, _, _, z = hub.wxyz
    theta_m = 2.0 * np.arctan2(z, w)
    return float(theta_m + np.arctan2(pts[-1, 1], pts[-1, 0]))


def hub_angle(wxyz: tuple[float, ...]) -> float:
    return float(2.0 * np.arctan2(wxyz[3], wxyz[0]))
