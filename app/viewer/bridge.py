"""The 3D view behind the app's origin: the viser client page at ``/viser/`` and a websocket
bridge at ``/viser/ws/<tab>`` to the loopback viser server.

- ``GET /viser/?tab=<id>`` returns the viser client page from the installed package. The page
  reads its websocket address from ``?websocket=``; a request without the right one is redirected
  (307) to the same page with ``websocket=ws(s)://<Host>/viser/ws/<id>`` added (built from the
  request's Host header, so it works behind ``0.0.0.0``/Docker port mapping) and ``hideViserLogo``.
- ``WS /viser/ws/<id>`` (also ``/viser/ws?tab=<id>``) bridges bytes to the loopback viser. It opens
  the upstream connection at ``ws://127.0.0.1:<port>/flexarm-tab/<id>``: the tab id travels in the
  upstream request path (:func:`tab_from_upstream_path` reads it back on viser's side).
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

from ..origin import origin_allowed
from ..tabs import TAB_RULE, valid_tab

__all__ = ["UPSTREAM_PREFIX", "ViserBridge", "tab_from_upstream_path"]

UPSTREAM_PREFIX = "/flexarm-tab/"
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
            return JSONResponse({"detail": f"tab: must be {TAB_RULE}"}, 400)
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
        port = self._upstream_port()
        if proto is None:
            await websocket.close(code=1002)
            return
        if port is None or self.count >= self.max_bridges:
            await websocket.close(code=1013)  # try again later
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
