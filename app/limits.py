"""Request limits: bodies bounded before any parsing, and per-client shares of what the server
holds (streams, 3D bridges, simulations in flight), so that one client cannot lock a class out."""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import threading
from collections import Counter
from collections.abc import AsyncIterator, Iterable, Mapping
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_JSON_DEPTH = 32


class BodyLimit:
    """Refuse request bodies over `max_bytes` with 413, whether announced or streamed, and
    JSON nested deeper than any scenario needs with 400, before the app parses anything."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None:
            try:
                too_big = int(declared) > self.max_bytes
            except ValueError:
                too_big = True
            if too_big:
                await _reply(send, 413, f"body: larger than {self.max_bytes} bytes")
                return
        # read the whole (bounded) body, then replay it to the app
        chunks: list[bytes] = []
        size = 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            body = msg.get("body", b"")
            size += len(body)
            if size > self.max_bytes:
                await _reply(send, 413, f"body: larger than {self.max_bytes} bytes")
                return
            chunks.append(body)
            if not msg.get("more_body", False):
                break
        data = b"".join(chunks)
        if json_depth_exceeds(data, MAX_JSON_DEPTH):
            await _reply(send, 400, f"body: JSON nested deeper than {MAX_JSON_DEPTH} levels")
            return
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": data, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


def json_depth_exceeds(data: bytes | str, limit: int) -> bool:
    """True if brackets nest deeper than `limit` (strings skipped); linear, no recursion."""
    if isinstance(data, str):
        data = data.encode("utf-8", "replace")
    if data.count(b"[") + data.count(b"{") <= limit:  # the usual case: nothing to scan
        return False
    depth = 0
    in_str = False
    esc = False
    for ch in data:
        if in_str:
            if esc:
                esc = False
            elif ch == 0x5C:  # backslash
                esc = True
            elif ch == 0x22:
                in_str = False
        elif ch == 0x22:
            in_str = True
        elif ch in (0x5B, 0x7B):
            depth += 1
            if depth > limit:
                return True
        elif ch in (0x5D, 0x7D):
            depth -= 1
    return False


async def _reply(send: Send, status: int, detail: str) -> None:
    import orjson

    body = orjson.dumps({"detail": detail, "field": "body"})
    headers: list[Any] = [(b"content-type", b"application/json"),
                          (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


# ------------------------------------------------------------------------------ who is a client


class ClientLimitError(Exception):
    """One client holds its share already (429 / websocket close 1013)."""

    def __init__(self, detail: str, field: str | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.field = field


class ClientIdentity:
    """Who a request is from: its TCP peer address, or, when the peer is a trusted reverse proxy,
    the address that proxy names in its header (the right-most entry not itself a trusted proxy,
    so a client cannot pick its identity by sending the header itself)."""

    def __init__(self, trusted_proxies: Iterable[str] = (), header: str = "x-forwarded-for") -> None:
        self.nets = [ipaddress.ip_network(p.strip(), strict=False) for p in trusted_proxies if p.strip()]
        self.header = header.lower().encode("latin-1")

    def _trusted(self, addr: str) -> bool:
        try:
            ip = ipaddress.ip_address(addr)
        except ValueError:
            return False
        return any(ip in n for n in self.nets)

    def of(self, scope: Scope | Mapping[str, Any]) -> str:
        client = scope.get("client")
        peer = str(client[0]) if client else "unknown"
        if not self.nets or not self._trusted(peer):
            return peer
        values = [v.decode("latin-1") for k, v in scope.get("headers") or [] if k.lower() == self.header]
        hops = [h.strip() for v in values for h in v.split(",") if h.strip()]
        for hop in reversed(hops):
            if not self._trusted(hop):
                try:
                    return str(ipaddress.ip_address(hop.strip("[]")))
                except ValueError:
                    return peer  # a garbled header: the proxy itself is the client
        return peer


class ClientSlots:
    """Counted slots per client with a per-client and a total cap; thread-safe."""

    def __init__(self, what: str, per_client: int, total: int, setting: str) -> None:
        self.what = what
        self.per_client = per_client
        self.total = total
        self.setting = setting
        self._held: Counter[str] = Counter()
        self._lock = threading.Lock()

    def acquire(self, client: str) -> None:
        with self._lock:
            if self._held[client] >= self.per_client:
                raise ClientLimitError(f"{self.what}: this client already holds {self.per_client} "
                                       f"(the server's {self.setting}); close one and retry")
            if sum(self._held.values()) >= self.total:
                raise ClientLimitError(f"{self.what}: the server is full ({self.total}); try again later")
            self._held[client] += 1

    def release(self, client: str) -> None:
        with self._lock:
            self._held[client] -= 1
            if self._held[client] <= 0:
                del self._held[client]

    def held(self, client: str | None = None) -> int:
        with self._lock:
            return self._held[client] if client is not None else sum(self._held.values())


class ClientGate:
    """Simulations in flight per client: at most ``running`` of one client compute at once (the
    rest wait their turn, so eight heavy requests of one client take two of the pool's threads,
    not all of them) and at most ``waiting`` more queue; beyond that a 429 right away."""

    def __init__(self, running: int, waiting: int) -> None:
        self.running = running
        self.waiting = waiting
        self._sems: dict[str, asyncio.Semaphore] = {}
        self._count: Counter[str] = Counter()

    async def enter(self, client: str) -> None:
        """Wait for this client's turn; ClientLimitError if it has too many in flight."""
        if self._count[client] >= self.running + self.waiting:
            raise ClientLimitError(f"requests: this client has {self._count[client]} simulations "
                                   "in flight (the server's FLEXARM_MAX_REQUESTS_PER_CLIENT); "
                                   "wait for them")
        self._count[client] += 1
        sem = self._sems.setdefault(client, asyncio.Semaphore(self.running))
        try:
            await sem.acquire()
        except BaseException:
            self._drop(client)
            raise

    def leave(self, client: str) -> None:
        sem = self._sems.get(client)
        if sem is not None:
            sem.release()
        self._drop(client)

    def _drop(self, client: str) -> None:
        self._count[client] -= 1
        if self._count[client] <= 0:
            del self._count[client]
            self._sems.pop(client, None)

    def in_flight(self, client: str | None = None) -> int:
        return self._count[client] if client is not None else sum(self._count.values())

    @contextlib.asynccontextmanager
    async def turn(self, client: str) -> AsyncIterator[None]:
        await self.enter(client)
        try:
            yield
        finally:
            self.leave(client)
