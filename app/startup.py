"""Start-up state: the server answers at once while the simulation kernels compile.

numba compiles the sampled-data loop on a first start (~30 s; later starts load its cache in a
second or two). ``flexarm serve`` does that in a background thread: /healthz answers
``{"status": "starting"}`` meanwhile, the API answers 503 with a detail saying why and a
Retry-After (its websocket closes with 1013, "try again later"), and the dashboard, its assets,
the docs and the 3D view are served as usual. One line on stderr says what is going on."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any, Literal

import orjson
from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = ["STARTING_DETAIL", "StartupGate", "StartupState"]

STARTING_DETAIL = "starting: compiling simulation kernels (first start only, ~30 s); retry shortly"
# paths that need the kernels; everything else (/, /assets, /docs, /viser, /healthz) is served
_GATED_PREFIXES = ("/api/",)
_SAY_AFTER = 1.0  # [s] a start that takes longer than this is compiling: say so


class StartupState:
    """Whether the kernels are ready; set once by the warm-up thread, read by every request."""

    def __init__(self) -> None:
        self.status: Literal["starting", "ok", "failed"] = "starting"
        self.detail: str | None = STARTING_DETAIL
        self.seconds: float | None = None  # how long the warm-up took
        self._said = False

    @property
    def ready(self) -> bool:
        return self.status == "ok"

    def run_in_background(self, warm: Callable[[], Any], say: Callable[[str], None] | None = None) -> None:
        """Run ``warm`` (compile/load the kernels) in a daemon thread: a shutdown during a first
        compile does not wait for it (numba writes its cache files atomically)."""
        say = say or _say
        t0 = time.monotonic()

        def job() -> None:
            try:
                warm()
            except BaseException as e:  # reported by /healthz and every gated route
                self.detail = f"failed: the simulation kernels did not build ({type(e).__name__}: {e})"
                self.status = "failed"
                say(f"flexarm: {self.detail}")
                return
            self.seconds = round(time.monotonic() - t0, 2)
            self.detail = None
            self.status = "ok"
            if self._said:
                say(f"flexarm: simulation kernels ready after {self.seconds:g} s; serving")

        def announce() -> None:
            if self.status == "starting":
                self._said = True
                say("flexarm: compiling simulation kernels (first start only, ~30 s); the dashboard "
                    "is up meanwhile, /healthz says \"starting\" until they are ready")

        threading.Thread(target=job, name="flexarm-warmup", daemon=True).start()
        timer = threading.Timer(_SAY_AFTER, announce)
        timer.daemon = True
        timer.start()

    def run_now(self, warm: Callable[[], Any]) -> None:
        """Warm in the caller (the app is ready when this returns): in-process test apps."""
        t0 = time.monotonic()
        warm()
        self.seconds = round(time.monotonic() - t0, 2)
        self.detail = None
        self.status = "ok"


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class StartupGate:
    """ASGI middleware: 503 (HTTP) / close 1013 (websocket) on /api/ until the kernels are ready."""

    def __init__(self, app: ASGIApp, state: StartupState) -> None:
        self.app = app
        self.state = state

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        st = self.state
        if st.ready or scope["type"] not in ("http", "websocket") or not scope["path"].startswith(
                _GATED_PREFIXES):
            await self.app(scope, receive, send)
            return
        detail = st.detail or STARTING_DETAIL
        if scope["type"] == "websocket":
            # accept, then close with 1013 "try again later" and the reason (a close before the
            # accept would only be an HTTP 403 to the browser)
            if (await receive())["type"] == "websocket.connect":
                await send({"type": "websocket.accept"})
                await send({"type": "websocket.close", "code": 1013, "reason": detail[:120]})
            return
        body = orjson.dumps({"detail": detail, "field": None})
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        if st.status == "starting":
            headers.append((b"retry-after", b"5"))
        await send({"type": "http.response.start", "status": 503, "headers": headers})
        await send({"type": "http.response.body", "body": body})
