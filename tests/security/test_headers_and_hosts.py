"""The real app on a loopback port: security headers on every answer, the Host allow-list (DNS
rebinding) on HTTP, the stream and the 3D bridge, the Origin check, the 3D page's one address,
and the error envelope of refusals. Raw sockets where httpx would normalise what a hostile
client sends."""

from __future__ import annotations

import asyncio
import json
import re
import urllib.parse
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import websockets
import websockets.asyncio.client
import websockets.exceptions

from tests.lab.util import raw_get
from tests.support.servers import LiveServer, live_server

# a server start (process pool, compiled kernels) is slow on a busy machine
pytestmark = pytest.mark.timeout(400)
SUBPROTOCOL = "viser-v1.1.1"


@pytest.fixture(scope="module")
def srv() -> Iterator[LiveServer]:
    with live_server(allowed_hosts=["lab.example", "*.campus.example"]) as s:
        yield s


def _csp(headers: Any) -> dict[str, str]:
    out = {}
    for part in headers["content-security-policy"].split(";"):
        name, _, value = part.strip().partition(" ")
        out[name] = value
    return out


def test_every_answer_carries_the_security_headers(srv: LiveServer) -> None:
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        page = http.get("/viser/?tab=hdrTab", follow_redirects=True)
        assets = re.findall(r'(?:src|href)="(/assets/[^"]+)"', http.get("/").text)
        answers = [
            http.get("/"), http.get("/docs"), http.get("/openapi.json"), http.get("/healthz"),
            http.get("/api/v1/presets"), http.get("/api/v1/fields"), page,
            http.get("/docs-static/swagger-ui-bundle.js"), http.get("/no/such/page"),
            http.post("/api/v1/simulate", json={"plant": {"tip_mass": -1}}),
            http.post("/api/v1/simulate", content=b"{", headers={"content-type": "application/json"}),
            http.post("/api/v1/simulate", json={"duration": 0.2}),
            http.post("/api/v1/simulate?format=csv", json={"duration": 0.2}),
            http.get("/api/v1/batch/nope"),
            http.get("/", headers={"Host": "evil.example"}),
            *(http.get(a) for a in assets[:3]),
        ]
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    for r in answers:
        where = f"{r.request.method} {r.request.url} -> {r.status_code}"
        assert r.headers.get("x-content-type-options") == "nosniff", where
        policy = _csp(r.headers)
        assert policy.get("frame-ancestors") in ("'self'", "'none'"), where
        assert policy.get("default-src") in ("'self'", "'none'"), where
        assert "'unsafe-inline'" not in policy.get("script-src", ""), where
        if r.status_code < 400 and policy["default-src"] == "'self'":
            # websockets to this origin only: the Host the browser used, nothing else
            connect = policy["connect-src"].split()
            assert set(connect) - {"'self'", f"ws://127.0.0.1:{srv.port}", f"wss://127.0.0.1:{srv.port}",
                                   "data:"} == set(), where
            assert r.headers.get("x-frame-options") == "SAMEORIGIN", where


def test_the_pages_inline_scripts_are_allowed_by_hash_only(srv: LiveServer) -> None:
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        docs = http.get("/docs")
        viser_page = http.get("/viser/?tab=hashTab", follow_redirects=True)
    for r in (docs, viser_page):
        scripts = _csp(r.headers)["script-src"].split()
        hashes = [s for s in scripts if s.startswith("'sha256-")]
        assert hashes and "'unsafe-inline'" not in scripts and "*" not in scripts
        assert all(s.startswith(("'self'", "'sha256-", "'wasm-unsafe-eval'", "'unsafe-eval'"))
                   for s in scripts), scripts
    # /docs runs no script but its two own files and its one inline initialiser
    assert _csp(docs.headers)["script-src"].count("'sha256-") == 1
    assert "https://" not in docs.text  # no CDN: Swagger UI comes from this server


def _raw(port: int, target: str, host: str | None) -> tuple[int, dict[str, str], bytes]:
    """One request with exactly this Host line (or none, HTTP/1.0), nothing normalised."""
    import socket

    head = f"GET {target} HTTP/1.{1 if host is not None else 0}\r\n"
    if host is not None:
        head += f"Host: {host}\r\nConnection: close\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall((head + "\r\n").encode("latin-1"))
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    top, _, body = data.partition(b"\r\n\r\n")
    lines = top.decode("latin-1").split("\r\n")
    hdrs = {k.strip().lower(): v.strip() for k, _, v in (h.partition(":") for h in lines[1:])}
    return int(lines[0].split()[1]), hdrs, body


@pytest.mark.parametrize("host", ["evil.example", "evil.example:80", "127.0.0.1.evil.example",
                                  "lab.example.evil.example", "campus.example.evil", None,
                                  "evil.example/x?y", "[::1", "a b", ""])
def test_http_with_a_foreign_host_is_refused(srv: LiveServer, host: str | None) -> None:
    status, hdrs, body = _raw(srv.port, "/api/v1/presets", host)
    assert status == 400, (host, status, body[:200])
    err = json.loads(body)
    assert err["field"] == "Host" and "Host" in err["detail"]
    assert hdrs.get("x-content-type-options") == "nosniff"
    assert b"paper" not in body


def test_two_host_headers_are_refused(srv: LiveServer) -> None:
    status, _, body = raw_get(srv.port, "/api/v1/presets", headers={"Host": "evil.example"})
    assert status == 400 and b"paper" not in body


@pytest.mark.parametrize("host", ["localhost", "127.0.0.1", "[::1]", "lab.example", "LAB.example.",
                                  "pc12.campus.example", "10.1.2.3", "192.168.0.20:8000"])
def test_the_names_the_server_is_reached_by_are_served(srv: LiveServer, host: str) -> None:
    name = host if ":" in host and not host.startswith("[") else f"{host}:{srv.port}"
    status, _, body = _raw(srv.port, "/api/v1/presets", name)
    assert status == 200, (host, body[:200])
    assert b"paper" in body


async def _handshake(port: int, path: str, host: str, origin: str | None, proto: str | None) -> int:
    """The HTTP status a handshake with this Host and Origin got (101 if it was upgraded)."""
    try:
        ws = await websockets.asyncio.client.connect(
            f"ws://{host}{path}", host="127.0.0.1", port=port,
            origin=websockets.Origin(origin) if origin else None,
            subprotocols=[websockets.Subprotocol(proto)] if proto else None,
            open_timeout=10, ping_interval=None)
    except websockets.exceptions.InvalidStatus as e:
        return int(e.response.status_code)
    await ws.close()
    return 101


@pytest.mark.parametrize("path,proto", [("/api/v1/stream?tab=rebind1", None),
                                        ("/viser/ws/rebind2", SUBPROTOCOL)])
def test_dns_rebinding_gets_no_websocket(srv: LiveServer, path: str, proto: str | None) -> None:
    evil = "http://evil.example"
    ours = f"127.0.0.1:{srv.port}"

    async def all_of() -> list[int]:
        return list(await asyncio.gather(
            _handshake(srv.port, path, "evil.example", evil, proto),  # rebound: Host = Origin
            _handshake(srv.port, path, "evil.example:80", "http://evil.example:80", proto),
            _handshake(srv.port, path, ours, evil, proto),  # a foreign page, our Host
            _handshake(srv.port, path, ours, "null", proto),  # a sandboxed frame, file:
            _handshake(srv.port, path, ours, f"http://{ours}", proto),
            _handshake(srv.port, path, f"lab.example:{srv.port}", f"http://lab.example:{srv.port}",
                       proto),
        ))

    statuses = asyncio.run(asyncio.wait_for(all_of(), 60))
    assert statuses[0] == 400 and statuses[1] == 400, statuses  # never a 101
    assert statuses[2] == 403 and statuses[3] == 403, statuses
    assert statuses[4] == 101 and statuses[5] == 101, statuses  # this origin, and a configured name


def test_the_3d_page_has_one_address_chosen_by_the_server(srv: LiveServer) -> None:
    ours = f"ws://127.0.0.1:{srv.port}/viser/ws/t"
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        for query in (f"tab=t&websocket=ws://127.0.0.1:1&websocket={ours}",
                      f"tab=t&websocket={ours}&websocket=ws://127.0.0.1:1",
                      "tab=t&websocket=ws://evil.example/x",
                      f"tab=t&hideViserLogo=&websocket={ours}&playbackPath=http://evil.example/a.viser",
                      f"tab=t&hideViserLogo=&websocket={ours}&darkMode=&logCamera="):
            r = http.get(f"/viser/?{query}")
            assert r.status_code == 307, (query, r.status_code)
            loc = urllib.parse.urlsplit(r.headers["location"])
            assert urllib.parse.parse_qsl(loc.query, keep_blank_values=True) == [
                ("tab", "t"), ("hideViserLogo", ""), ("websocket", ours)], query
            assert "text/html" not in r.headers.get("content-type", "")
        canonical = http.get(f"/viser/?tab=t&hideViserLogo=&websocket={urllib.parse.quote(ours)}")
        assert canonical.status_code == 200 and b"<html" in canonical.content[:200].lower()
        two_tabs = http.get("/viser/?tab=a&tab=b")
        assert two_tabs.status_code == 400 and two_tabs.json()["field"] == "tab"


def test_refusals_carry_the_error_envelope(srv: LiveServer) -> None:
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        for r, status, field in (
            (http.get("/api/v1/batch/abc"), 404, "id"),
            (http.get("/nope"), 404, "path"),
            (http.delete("/api/v1/presets"), 405, "method"),
            (http.post("/api/v1/simulate", content=b"[" * 100 + b"]" * 100,
                       headers={"content-type": "application/json"}), 400, "body"),
            (http.post("/api/v1/simulate", json={"duration": 61}), 422, "duration"),
            (http.post("/api/v1/simulate", json={"duration": 60, "sample_time": 1e-4}), 422, "sample_time"),
        ):
            assert r.status_code == status, r.text
            body = r.json()
            assert isinstance(body["detail"], str) and body["field"] == field, body
    # the limit cited is this server's, not the library's
    r = httpx.post(f"{srv.url}/api/v1/simulate", json={"duration": 60, "sample_time": 1e-4}, timeout=30)
    assert "200001" in r.json()["detail"] and "1000001" not in r.json()["detail"]
