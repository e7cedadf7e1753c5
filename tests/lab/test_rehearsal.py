"""The Dockerfile's steps, rehearsed without Docker (there is no engine on the build machines).

What the image does, and what this test does instead:

1. stage `frontend`: `npm ci && npm run build` -> app/static. Here: the repo's app/static, which
   `make test` builds first; if app/static/index.html is missing the test FAILS (never skips).
2. stage `wheel`: `pip wheel --no-deps .` with the built app/static. Here: the same command from
   the repo into a temporary directory; the wheel must hold the dashboard and no source-tree
   extras (tests, frontend sources).
3. stage `runtime`: `pip install <wheel>` into a clean Python, warm numba's cache into
   NUMBA_CACHE_DIR, `flexarm serve --host 0.0.0.0 --port 8000`. Here: a fresh `python -m venv`
   (no --system-site-packages) in a temporary directory, `pip install <wheel>` with its
   dependencies resolved from the package index exactly as in the image (pip's cache makes a
   re-run fast; the first run downloads), the same warm-up command with NUMBA_CACHE_DIR in the
   temporary directory, then `flexarm serve` from that venv on a free loopback port.

The property that matters: the installed package runs with no source tree anywhere: every command
runs from an empty temporary working directory with PYTHONPATH unset, `app.__file__` and
`flexarm_core.__file__` must lie inside the venv, and the repo must not be on sys.path. The server
must then answer /healthz, serve the dashboard and every asset index.html references (byte for
byte the wheel's), serve the viser client at /viser/ and bridge its websocket, stream a run, use
the warmed numba cache (nothing recompiled: the cache directory is unchanged by serving), and exit
cleanly on SIGTERM (what `docker stop` sends). Takes ~1.5 min here: ~35 s of pip, ~40 s of numba
compiling once (the price the image pays at build time, not at start)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import httpx
import msgpack
import pytest
import websockets
import websockets.asyncio.client

from tests.support.ports import free_port
from tests.support.servers import ROOT

pytestmark = pytest.mark.timeout(1500)  # a wheel, a fresh venv from the index, a first compile

WARM = ("import flexarm_core as f; f.simulate(); f.batch_metrics([f.Scenario()]); "
        "f.sampled_poles_fast(f.Scenario())")  # as in the Dockerfile


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP", "PYTHONSAFEPATH")}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PYTHONDONTWRITEBYTECODE="1", **extra)
    return env


def _run(cmd: list[str], timeout: float, cwd: Path, env: dict[str, str]) -> str:
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    what = " ".join(map(str, cmd))
    assert p.returncode == 0, f"{what} failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p.stdout


def _snapshot(d: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(d)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in d.rglob("*") if p.is_file()}


def test_the_wheel_installs_into_a_fresh_venv_and_serves_everything(tmp_path: Path) -> None:
    index = ROOT / "app" / "static" / "index.html"
    if not index.is_file():
        pytest.fail("app/static/index.html is missing: the dashboard is not built. Run `make test` (it "
                    "builds it) or `cd frontend && npm ci && npm run build`; the image builds it in its "
                    "`frontend` stage.")
    timings: dict[str, float] = {}
    home = tmp_path / "home"  # an empty working directory: nothing importable in it
    home.mkdir()
    env = _clean_env(NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))

    # (b) the wheel, as the image's `wheel` stage builds it
    t0 = time.monotonic()
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-cache-dir", "--wheel-dir", str(dist),
          str(ROOT)], 180, home, env)
    wheels = sorted(dist.glob("flexarm-*.whl"))
    assert len(wheels) == 1, wheels
    names = set(zipfile.ZipFile(wheels[0]).namelist())
    timings["wheel"] = time.monotonic() - t0
    assert "app/static/index.html" in names
    assets = re.findall(r'(?:src|href)="/(assets/[^"]+)"', index.read_text())
    assert assets and all(f"app/static/{a}" in names for a in assets), assets
    assert "app/viewer/__init__.py" in names and "flexarm_core/kernel.py" in names
    assert not any(n.startswith(("tests/", "frontend/", "benchmarks/")) for n in names)
    assert not any("__pycache__" in n or n.endswith((".nbi", ".nbc")) for n in names)

    # (c) a fresh venv with the locked dependencies (hashes checked) and the wheel, nothing else
    t0 = time.monotonic()
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], 120, home, env)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--require-hashes", "-r",
          str(ROOT / "requirements.lock")], 900, home, env)
    _run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", str(wheels[0])], 400, home, env)
    _run([str(py), "-m", "pip", "check"], 120, home, env)  # the lock holds every dependency
    timings["install"] = time.monotonic() - t0
    where = json.loads(_run([str(py), "-c", "import json, sys, app, flexarm_core, viser; print(json.dumps("
                             "[app.__file__, flexarm_core.__file__, viser.__file__, sys.path, sys.prefix]))"],
                            120, home, env))
    app_file, core_file, viser_file, path, prefix = where
    for f in (app_file, core_file, viser_file):
        assert Path(f).resolve().is_relative_to(venv.resolve()), f"{f} is not inside the fresh venv"
    assert Path(prefix).resolve() == venv.resolve()
    assert not any(p and Path(p).resolve().is_relative_to(ROOT.resolve()) for p in path), path
    site = Path(app_file).parent.parent
    assert (site / "app" / "static" / "index.html").read_bytes() == index.read_bytes()

    # warm numba's cache as the image does (as the runtime user, into NUMBA_CACHE_DIR)
    t0 = time.monotonic()
    _run([str(py), "-c", WARM], 300, home, env)
    timings["warm"] = time.monotonic() - t0
    cache = tmp_path / "numba-cache"
    warmed = _snapshot(cache)
    assert any(k.endswith(".nbi") for k in warmed), "numba wrote no cache index"

    # the image's CMD, on a free loopback port, from the venv's console script
    port = free_port()
    log = tmp_path / "serve.log"
    t0 = time.monotonic()
    with log.open("wb") as err:
        proc = subprocess.Popen([str(venv / "bin" / "flexarm"), "serve", "--host", "127.0.0.1", "--port",
                                 str(port)], cwd=home, env=env, stdout=subprocess.DEVNULL, stderr=err)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 300
        while True:
            assert proc.poll() is None, f"flexarm serve exited: {log.read_text()[-3000:]}"
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{base}/healthz", timeout=2).json().get("status") == "ok":
                    break
            assert time.monotonic() < deadline, "flexarm serve did not become healthy"
            time.sleep(0.1)
        timings["start"] = time.monotonic() - t0
        _check_served(base, port, site, assets)
        assert _snapshot(cache) == warmed, "serving recompiled numba kernels: the warm-up missed some"
    finally:
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
            raise
        timings["stop"] = time.monotonic() - t0
    text = log.read_text()
    assert rc in (0, -signal.SIGTERM), text[-3000:]  # uvicorn re-raises SIGTERM after a clean exit
    assert "Traceback" not in text, text[-3000:]
    assert timings["stop"] < 10
    print("rehearsal timings [s]:", {k: round(v, 1) for k, v in timings.items()})


def _check_served(base: str, port: int, site: Path, assets: list[str]) -> None:
    with httpx.Client(base_url=base, timeout=15) as http:
        h = http.get("/healthz").json()
        assert h["status"] == "ok" and h["viewer"]["running"] is True
        r = http.get("/")
        assert r.status_code == 200 and r.content == (site / "app" / "static" / "index.html").read_bytes()
        for a in assets:
            r = http.get(f"/{a}")
            assert r.status_code == 200 and r.content == (site / "app" / "static" / a).read_bytes(), a
            kind = "javascript" if a.endswith(".js") else "css" if a.endswith(".css") else ""
            assert kind in r.headers["content-type"], (a, r.headers["content-type"])
        # the viser client from the venv's own viser package, pointed at our bridge
        r = http.get("/viser/?tab=rehearsal1", follow_redirects=True)
        assert r.status_code == 200 and "text/html" in r.headers["content-type"]
        assert r.content == (site / "viser" / "client" / "build" / "index.html").read_bytes()
        assert f"websocket=ws%3A%2F%2F127.0.0.1%3A{port}%2Fviser%2Fws%2Frehearsal1" in str(r.url)

    async def sockets() -> tuple[list[dict[str, Any]], int]:
        ws_base = base.replace("http://", "ws://")
        # a run streamed: compiled kernels, design, encoding all work from the installed wheel
        async with websockets.asyncio.client.connect(f"{ws_base}/api/v1/stream?tab=rehearsal1",
                                                     open_timeout=10, ping_interval=None) as ws:
            await ws.send(json.dumps({"type": "run", "id": "r", "scenario": {"duration": 1.0}}))
            frames = []
            async with asyncio.timeout(30):
                while not frames or frames[-1]["type"] not in ("done", "error"):
                    frames.append(json.loads(await ws.recv()))
        # the 3D view's websocket through the bridge: the viser protocol answers
        proto = websockets.Subprotocol(f"viser-v{_viser_version(site)}")
        async with websockets.asyncio.client.connect(f"{ws_base}/viser/ws/rehearsal1", subprotocols=[proto],
                                                     max_size=64 << 20, compression=None,
                                                     open_timeout=10, ping_interval=None) as v:
            await v.send(msgpack.packb({"type": "ViewerCameraMessage", "wxyz": [1.0, 0, 0, 0],
                                        "position": [0.3, -0.9, 0.8], "fov": 0.9, "near": 0.01,
                                        "far": 100.0, "image_height": 480, "image_width": 640,
                                        "look_at": [0, 0, 0], "up_direction": [0, 0, 1]}))
            got = 0
            async with asyncio.timeout(15):
                while got < 2:
                    raw = await v.recv()
                    assert isinstance(raw, bytes)
                    got += 1
        return frames, got

    frames, got = asyncio.run(sockets())
    assert frames[0]["type"] == "started" and frames[-1]["type"] == "done", frames[-1]
    assert got == 2


def _viser_version(site: Path) -> str:
    dist = next(site.glob("viser-*.dist-info"))
    return dist.name.removeprefix("viser-").removesuffix(".dist-info")


def test_the_dockerfile_does_what_this_rehearsal_does() -> None:
    """No Docker engine here: keep the image's steps and this rehearsal from drifting apart."""
    text = (ROOT / "Dockerfile").read_text()
    joined = re.sub(r"\\\n", "", text)  # continuation lines, as Docker reads them
    froms = re.findall(r"^FROM\s+(\S+)", joined, re.M)
    assert len(froms) == 4, froms  # frontend, wheel, venv (lock + wheel), runtime
    for image in froms:
        _, _, tag = image.partition(":")
        assert tag and tag != "latest" and re.search(r"\d+\.\d+", tag), f"{image}: pin a versioned tag"
    assert "npm ci" in joined and "npm run build" in joined
    assert "pip wheel --no-cache-dir --no-deps" in joined
    assert "COPY requirements.lock" in joined
    assert "--no-deps --require-hashes -r /tmp/requirements.lock" in joined
    assert "install --no-deps /wheels/flexarm-*.whl" in joined
    assert "COPY --from=frontend /src/app/static/ app/static/" in joined
    assert WARM in joined, "the image warms numba differently from WARM"
    assert re.search(r"^USER\s+10001", joined, re.M) and "NUMBA_CACHE_DIR=/var/cache/flexarm/numba" in joined
    assert re.search(r"^EXPOSE\s+8000\s*$", joined, re.M)
    assert re.search(r"^HEALTHCHECK .*urllib.*http://127\.0\.0\.1:8000/healthz", joined, re.M)
    cmd = re.search(r"^CMD\s+(\[.*\])\s*$", joined, re.M)
    assert cmd and json.loads(cmd.group(1)) == ["flexarm", "serve", "--host", "0.0.0.0", "--port", "8000"]
    ignore = (ROOT / ".dockerignore").read_text().splitlines()
    assert "*" in ignore and "app/static/" in ignore and "frontend/node_modules/" in ignore
