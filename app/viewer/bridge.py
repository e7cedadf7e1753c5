"""The 3D view behind the app's origin: the viser client page at ``/viser/`` and a websocket
bridge at ``/viser/ws/<tab>`` to the loopback viser server.

- ``GET /viser/?tab=<id>`` returns the viser client page from the installed package. The page
  reads its websocket address from ``?websocket=`` (the first one, and other parameters such as
  ``playbackPath`` too), so the page is served only at its one canonical address,
  ``?tab=<id>&hideViserLogo=&websocket=ws(s)://<Host>/viser/ws/<id>`` (built from the request's
  allow-listed Host, so it works behind ``0.0.0.0``/Docker port mapping): anything else -
  another or a second ``websocket``, any other parameter - is redirected (307) there, dropped.
  The page carries a CSP that lets it load and connect to this origin only (app/viewer/page.py).
- ``WS /viser/ws/<id>`` (also ``/viser/ws?tab=<id>``) bridges bytes to the loopback viser. It opens
  the upstream connection at ``ws://127.0.0.1:<port>/flexarm-tab/<id>``: the tab id travels in the
  upstream request path (:func:`tab_from_upstream_path` reads it back on viser's side), with
  a per-process secret header and no Origin; viser's side closes any other connection at once
  (:meth:`ViserBridge.upstream_guard`): a page in a lab browser cannot reach the loopback port.
  Each client (address) may hold FLEXARM_MAX_BRIDGES_PER_CLIENT bridges; a refused one is
  accepted and closed with 1013 (try again later), as the README documents.
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import importlib.resources
import re
import secrets
import urllib.parse
from collections.abc import Callable
from typing import Any

import websockets
import websockets.asyncio.client
import websockets.exceptions
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import JSONResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from ..limits import ClientLimitError, ClientSlots
from ..origin import origin_allowed
from ..tabs import TAB_RULE, valid_tab
from .page import PagePolicy, page_policy
from .viser_internals import connection_headers, connection_of

__all__ = ["UPSTREAM_PREFIX", "ViserBridge", "tab_from_upstream_path"]

UPSTREAM_PREFIX = "/flexarm-tab/"
SECRET_HEADER = "x-flexarm-bridge"
_UPSTREAM_PATH_RE = re.compile(r"^/flexarm-tab/([A-Za-z0-9_-]{1,64})$")
# host, IPv4, [IPv6] with an optional port: anything else in Host is refused, never echoed
_HOST_RE = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)(:[0-9]{1,5})?$")


def tab_from_upstream_path(path: str) -> str | None:
    """The tab id in an upstream request path (None if it is not one of the bridge's)."""
    m = _UPSTREAM_PATH_RE.match(urllib.parse.urlsplit(path).path)
    return m.group(1) if m else None


class ViserBridge:
    """The page and the websocket bridge (``router``) for a viser server on the loopback port
    ``upstream_port()`` returns (None: not running, bridges are refused with 1013)."""

    def __init__(
        self,
        upstream_port: Callable[[], int | None],
        *,
        upstream_host: str = "127.0.0.1",
        prefix: str = "/viser",
        max_bridges: int = 128,
        max_client_message: int = 1 << 20,
        max_server_message: int = 16 << 20,
    ) -> None:
        self._upstream_port = upstream_port
        self._upstream_host = upstream_host
        self.prefix = prefix.rstrip("/")
        self.max_bridges = int(max_bridges)
        self.max_client_message = int(max_client_message)
        self.max_server_message = int(max_server_message)
        self.count = 0  # bridges open
        self.tasks: set[asyncio.Task[Any]] = set()  # their handler tasks
        self._html: bytes | None = None
        self._html_gz: bytes | None = None
        self._policy: PagePolicy | None = None
        self.secret = secrets.token_urlsafe(32)  # only our bridge knows it (never leaves the process)
        self._slots: ClientSlots | None = None
        self.router = self._make_router()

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

            def load() -> tuple[bytes, bytes, PagePolicy]:
                path = importlib.resources.files("viser") / "client" / "build" / "index.html"
                html = path.read_bytes()
                return html, gzip.compress(html, compresslevel=6, mtime=0), page_policy(html)

            html, html_gz, policy = await run_in_threadpool(load)
            self._html, self._html_gz, self._policy = html, html_gz, policy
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
        tabs = q.getlist("tab")
        if len(tabs) > 1:
            return _refusal(400, "tab: given more than once", "tab")
        tab = tabs[0] if tabs else ""
        if tab == "":
            tab = secrets.token_urlsafe(12)  # a viewer of its own (nothing will play on it)
        elif not valid_tab(tab):
            return _refusal(400, f"tab: must be {TAB_RULE}", "tab")
        want = self.ws_url(request, tab)
        if want is None:
            return _refusal(400, "Host: missing or malformed header", "Host")
        canonical = [("tab", tab), ("hideViserLogo", ""), ("websocket", want)]
        if sorted(q.multi_items()) != sorted(canonical):
            # the one address the server chooses; every other parameter is dropped
            root = request.scope.get("root_path", "").rstrip("/")
            return RedirectResponse(
                f"{root}{self.prefix}/?{urllib.parse.urlencode(canonical)}",
                status_code=307,
                headers={"Cache-Control": "no-store"},
            )
        html, html_gz = await self._load_html()
        assert self._policy is not None
        headers = {
            "Cache-Control": "no-cache",
            "X-Content-Type-Options": "nosniff",
            "Vary": "Accept-Encoding",
            "Content-Security-Policy": self._policy.header(request.headers.get("host", "")),
        }
        if "gzip" in request.headers.get("accept-encoding", ""):
            headers["Content-Encoding"] = "gzip"
            return Response(html_gz, media_type="text/html; charset=utf-8", headers=headers)
        return Response(html, media_type="text/html; charset=utf-8", headers=headers)

    def upstream_guard(self, ws_server: Any) -> Callable[[Any], Any]:
        """A connect hook for viser's websocket server: a connection that is not one of our
        bridges (no secret header, or any Origin: a browser page) is closed before viser sends
        it anything (its messages start after the connect hooks)."""

        async def guard(conn: Any) -> None:
            headers = connection_headers(ws_server, conn)
            ok = (headers is not None and headers.get("origin") is None
                  and secrets.compare_digest(headers.get(SECRET_HEADER) or "", self.secret))
            if not ok:
                raw = connection_of(ws_server, conn)
                if raw is not None:
                    with contextlib.suppress(Exception):
                        await raw.close(1008, "only the flexarm server's bridge may connect")

        return guard

    def _client_slots(self, websocket: WebSocket) -> ClientSlots:
        if self._slots is None:
            settings = getattr(websocket.app.state, "settings", None)
            per_client = getattr(settings, "max_bridges_per_client", self.max_bridges)
            self._slots = ClientSlots("3D views", int(per_client), self.max_bridges,
                                      "FLEXARM_MAX_BRIDGES_PER_CLIENT")
        return self._slots

    @staticmethod
    def _client(websocket: WebSocket) -> str:
        clients = getattr(websocket.app.state, "clients", None)
        if clients is not None:
            return str(clients.of(websocket.scope))
        return str(websocket.client.host) if websocket.client else "unknown"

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
        port = self._upstream_port()
        if proto is None:
            await websocket.close(code=1002)
            return
        if port is None:
            await websocket.accept(subprotocol=proto)
            await websocket.close(code=1013, reason="3D view: not running; try again later")
            return
        client = self._client(websocket)
        slots = self._client_slots(websocket)
        try:
            slots.acquire(client)
        except ClientLimitError as e:
            # accepted, then closed with 1013 (try again later), as the README says
            await websocket.accept(subprotocol=proto)
            await websocket.close(code=1013, reason=e.detail[:120])
            return
        self.count += 1
        task = asyncio.current_task()
        if task is not None:
            self.tasks.add(task)
        try:
            try:
                upstream = await websockets.asyncio.client.connect(
                    f"ws://{self._upstream_host}:{port}{UPSTREAM_PREFIX}{tab}",
                    subprotocols=[websockets.Subprotocol(proto)],
                    additional_headers={SECRET_HEADER: self.secret},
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
            self.count -= 1
            slots.release(client)
            if task is not None:
                self.tasks.discard(task)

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


def _refusal(status: int, detail: str, field: str) -> JSONResponse:
    return JSONResponse({"detail": detail, "field": field,
                         "errors": [{"field": field, "message": detail}]}, status)
