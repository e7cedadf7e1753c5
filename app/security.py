"""What a lab LAN needs in front of every route: a Host allow-list (DNS rebinding), an Origin
check on websockets (cross-site hijacking), and the security headers of every response (a strict
Content-Security-Policy, nosniff, framing by this origin only).

Both are pure ASGI middlewares, so they cover HTTP and websockets alike and never buffer a body.
"""

from __future__ import annotations

import base64
import hashlib
import ipaddress
import socket
from collections.abc import Iterable

import orjson
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .origin import origin_allowed

__all__ = ["HostAllowList", "SecurityHeaders", "csp", "host_name", "script_hash"]

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
_WILDCARD_BINDS = frozenset({"", "0.0.0.0", "::", "[::]"})


def host_name(host: str) -> str | None:
    """The name part of a Host header value, lower-case, without port or trailing dot; None if
    it is malformed."""
    h = host.strip().lower()
    if not h or any(c in h for c in "/\\@ \t?#"):
        return None
    if h.startswith("["):
        end = h.find("]")
        if end < 0 or (h[end + 1 :] and not h[end + 1 :].startswith(":")):
            return None
        name, port = h[1:end], h[end + 2 :]
    elif h.count(":") > 1:  # a bare IPv6 literal is not a valid Host
        return None
    else:
        name, _, port = h.partition(":")
    if port and (not port.isdigit() or len(port) > 5):
        return None
    return name.rstrip(".") or None


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


class HostAllowList:
    """Answer only to the names this server is reached by.

    A DNS-rebinding page reaches us under a name its author controls (``evil.example`` resolving
    to the lab server): the browser then sends that name in Host. Allowed are loopback names, IP
    literals (a browser only sends one when the user typed this server's address: a rebinding
    page cannot make it send one for another site), this machine's host name, the bind address
    and the configured names (``*.example.edu`` for subdomains; ``*`` turns the check off).
    Anything else gets 400 (HTTP) or a refused handshake (websocket: HTTP 403, never a 101).

    Websockets also need an acceptable Origin: none (scripts), this Host, or a CORS origin.
    """

    def __init__(self, app: ASGIApp, *, bind_host: str = "127.0.0.1", allowed: Iterable[str] = (),
                 cors_origins: Iterable[str] = ()) -> None:
        self.app = app
        names = {n.strip().lower().rstrip(".") for n in allowed if n.strip()}
        self.any = "*" in names
        self.suffixes = tuple(n[1:] for n in names if n.startswith("*.") and len(n) > 2)
        self.exact = {n for n in names if not n.startswith("*")} | set(LOOPBACK_NAMES)
        b = host_name(bind_host)
        if bind_host not in _WILDCARD_BINDS and b:
            self.exact.add(b)
        try:
            me = socket.gethostname().lower()
        except OSError:
            me = ""
        if me:
            self.exact |= {me, me.split(".")[0]}
        self.cors_origins = list(cors_origins)

    def allowed(self, host: str) -> bool:
        if self.any:
            return True
        name = host_name(host)
        if name is None:
            return False
        return (name in self.exact or _is_ip(name) or name.endswith(".localhost")
                or any(name.endswith(s) for s in self.suffixes))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        host = headers.get("host", "")
        if not self.allowed(host):
            detail = (f"Host: {host[:80]!r} is not a name this server answers to (add it to "
                      "FLEXARM_ALLOWED_HOSTS)") if host else "Host: header missing"
            await _refuse(scope, receive, send, 400, detail, "Host")
            return
        if kind == "websocket" and not origin_allowed(headers, self.cors_origins):
            await _refuse(scope, receive, send, 403,
                          "Origin: pages of other sites may not open websockets here", "Origin")
            return
        await self.app(scope, receive, send)


def _headers(scope: Scope) -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in scope.get("headers") or []:
        name = k.decode("latin-1").lower()
        if name not in out:  # the first of duplicates, as the routers read them
            out[name] = v.decode("latin-1")
        elif name == "host":  # two Host headers: ambiguous, refuse
            out[name] = ""
    return out


async def _refuse(scope: Scope, receive: Receive, send: Send, status: int, detail: str,
                  field: str) -> None:
    body = orjson.dumps({"detail": detail, "field": field})
    head = {"status": status, "headers": [(b"content-type", b"application/json"),
                                           (b"content-length", str(len(body)).encode()),
                                           (b"x-content-type-options", b"nosniff"),
                                           (b"content-security-policy",
                                            b"default-src 'none'; frame-ancestors 'none'")]}
    if scope["type"] == "http":
        await send({"type": "http.response.start", **head})
        await send({"type": "http.response.body", "body": body})
        return
    # a websocket refused before the handshake: an HTTP answer where the server can send one
    # (the ASGI denial-response extension), else a plain close (uvicorn answers 403)
    msg = await receive()
    if msg["type"] != "websocket.connect":
        return
    if "websocket.http.response" in (scope.get("extensions") or {}):
        await send({"type": "websocket.http.response.start", **head})
        await send({"type": "websocket.http.response.body", "body": body})
    else:
        await send({"type": "websocket.close", "code": 1008})


def script_hash(text: str | bytes) -> str:
    """The CSP source for one inline script or style element's content."""
    data = text.encode() if isinstance(text, str) else text
    return "'sha256-" + base64.b64encode(hashlib.sha256(data).digest()).decode() + "'"


def csp(host: str, *, scripts: Iterable[str] = (), styles: Iterable[str] = (),
        inline_styles: bool = False, wasm: bool = False, connect: Iterable[str] = (),
        eval_: bool = False) -> str:
    """The policy of every page: everything from this origin only; websockets to this origin
    only (``host`` is the allow-listed Host of the request); no plugins, no framing by others.
    ``scripts``/``styles`` add hashes of a page's inline elements; ``inline_styles`` allows
    style attributes and runtime-inserted style elements (CSS-in-JS), never inline scripts."""
    script_src = " ".join(["'self'", *scripts])
    if wasm:
        script_src += " 'wasm-unsafe-eval'"
    if eval_:
        script_src += " 'unsafe-eval'"
    style_src = " ".join(["'self'", *(["'unsafe-inline'"] if inline_styles else list(styles))])
    ws = f" ws://{host} wss://{host}" if host else ""
    ws += "".join(f" {c}" for c in connect)
    return "; ".join([
        "default-src 'self'",
        f"script-src {script_src}",
        f"style-src {style_src}",
        "img-src 'self' data: blob:",
        "font-src 'self' data:",
        f"connect-src 'self'{ws}",
        "worker-src 'self' blob:",
        "object-src 'none'",
        "base-uri 'self'",
        "form-action 'self'",
        "frame-ancestors 'self'",
    ])


class SecurityHeaders:
    """Headers on every HTTP response: nosniff, the CSP (a route that sets its own, e.g. with the
    hashes of its inline scripts, keeps it), framing by this origin only, no referrer to other
    sites, an isolated browsing context."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                hdrs = list(message.get("headers") or [])
                present = {k.lower() for k, _ in hdrs}
                host = _headers(scope).get("host", "")
                for k, v in _fixed(csp(host if host_name(host) else "")):
                    if k not in present:
                        hdrs.append((k, v))
                message = {**message, "headers": hdrs}
            await send(message)

        await self.app(scope, receive, with_headers)


def _fixed(policy: str) -> list[tuple[bytes, bytes]]:
    return [
        (b"x-content-type-options", b"nosniff"),
        (b"content-security-policy", policy.encode("latin-1")),
        (b"x-frame-options", b"SAMEORIGIN"),
        (b"referrer-policy", b"same-origin"),
        (b"cross-origin-opener-policy", b"same-origin"),
        (b"permissions-policy", b"camera=(), microphone=(), geolocation=(), payment=(), usb=()"),
    ]

