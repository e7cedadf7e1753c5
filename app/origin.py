"""Cross-site websocket hijacking guard: browsers send Origin but apply no CORS to websockets."""

from __future__ import annotations

import urllib.parse
from collections.abc import Iterable, Mapping

LOOPBACK_NAMES = {"localhost", "127.0.0.1", "[::1]", "::1"}


def _name(netloc: str) -> str:
    return netloc.rsplit(":", 1)[0] if not netloc.endswith("]") else netloc


def origin_allowed(headers: Mapping[str, str], extra: Iterable[str] = ()) -> bool:
    """True if the request has no Origin (scripts, CLI), an Origin naming the same host as
    Host, both loopback (a dev server proxying to us), or one of the configured CORS origins."""
    origin = headers.get("origin")
    if not origin:
        return True
    if origin.rstrip("/") in {o.rstrip("/") for o in extra}:
        return True
    o = urllib.parse.urlsplit(origin).netloc.lower()
    h = headers.get("host", "").lower()
    if o == h:
        return True
    return _name(o) in LOOPBACK_NAMES and _name(h) in LOOPBACK_NAMES
