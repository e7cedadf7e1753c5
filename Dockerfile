# syntax=docker/dockerfile:1
# flexarm for a teaching lab: one container, one port (8000) for the dashboard, the API and the
# 3D view (viser listens on loopback inside the container; browsers reach it through /viser/).
#
#   docker build -t flexarm .
#   docker run --rm -p 8000:8000 flexarm            # then open http://<host>:8000/
#
# Settings are FLEXARM_* environment variables (app/settings.py), e.g.
#   docker run -p 8000:8000 -e FLEXARM_MAX_STREAMS=64 -e FLEXARM_SIMULATE_WORKERS=4 flexarm
# Run one container per machine (one uvicorn worker: the jobs and the 3D view live in-process).
# tests/lab/test_rehearsal.py performs these same steps without Docker (wheel, fresh venv, serve).
# The Python dependencies come from requirements.lock (every version pinned, every file's hash
# checked; `make lock` regenerates it), the same lock `make install` uses.

# ---------------------------------------------------------------- (a) the dashboard (Vite build)
FROM node:22.12.0-bookworm-slim AS frontend
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
# vite.config.js writes to ../app/static, i.e. /src/app/static
RUN npm run build && test -f /src/app/static/index.html

# ---------------------------------------------------------------- (b) the wheel, with the dashboard in it
FROM python:3.11.11-slim-bookworm AS wheel
WORKDIR /src
COPY pyproject.toml README.md ./
COPY flexarm_core/ flexarm_core/
COPY app/ app/
COPY --from=frontend /src/app/static/ app/static/
# pip builds in an isolated environment with the backend pyproject.toml asks for (hatchling);
# the check fails the build if the dashboard did not make it into the wheel
RUN pip wheel --no-cache-dir --no-deps --wheel-dir /dist . \
    && python -c "import glob, sys, zipfile; \
names = zipfile.ZipFile(glob.glob('/dist/flexarm-*.whl')[0]).namelist(); \
sys.exit(0 if 'app/static/index.html' in names else 'app/static/index.html is not in the wheel')"

# ---------------------------------------------------------------- (c) the environment: lock + wheel
# A virtual environment without pip: the locked dependencies (--require-hashes: a changed file
# fails the build), then the wheel alone (--no-deps: nothing unlocked sneaks in). The test suites
# the packages ship are dropped (~60 MB); nothing else of this stage reaches the runtime.
FROM python:3.11.11-slim-bookworm AS venv
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
COPY requirements.lock /tmp/requirements.lock
RUN --mount=type=bind,from=wheel,source=/dist,target=/wheels \
    python -m venv --without-pip /opt/flexarm \
    && pip --python /opt/flexarm/bin/python install --no-deps --require-hashes -r /tmp/requirements.lock \
    && pip --python /opt/flexarm/bin/python install --no-deps /wheels/flexarm-*.whl \
    && find /opt/flexarm/lib -depth -type d -name tests -path '*/site-packages/*/tests' \
        -exec rm -rf {} + \
    && /opt/flexarm/bin/python -c "import numpy, scipy, numba, control, viser, fastapi, app, flexarm_core"

# ---------------------------------------------------------------- (d) the runtime: the environment only
FROM python:3.11.11-slim-bookworm AS runtime
# NUMBA_CACHE_DIR: numba's compiled kernels (~20-40 s to build) are cached there at image build
# time; the directory belongs to the runtime user, so numba finds it writable and loads the cache
# (numba skips a cache directory it cannot write to, and would then recompile at every start).
# OPENBLAS_NUM_THREADS=1: OpenBLAS's own thread pool makes every controller design's tiny solves
# 20-200x slower when the cores are busy (flexarm serve sets this default itself; spelled out).
# MALLOC_ARENA_MAX=2: glibc gives each of the ~15 threads its own arena otherwise (-17 MiB RSS
# under benchmarks/load_class.py, same latency).
# The listening address and port are CMD's (--host/--port win over FLEXARM_HOST/FLEXARM_PORT);
# the other FLEXARM_* settings below are the defaults, spelled out to be overridden with -e
# (FLEXARM_WS_DEFLATE=true compresses the run stream: 2.6x fewer bytes, far more server CPU).
ENV PATH=/opt/flexarm/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    NUMBA_CACHE_DIR=/var/cache/flexarm/numba \
    OPENBLAS_NUM_THREADS=1 \
    MALLOC_ARENA_MAX=2 \
    FLEXARM_WS_DEFLATE=false \
    FLEXARM_VISER_PORT=0 \
    FLEXARM_MAX_STREAMS=256 \
    FLEXARM_WS_SEND_TIMEOUT=10 \
    FLEXARM_SIMULATE_WORKERS=8

RUN groupadd --system --gid 10001 flexarm \
    && useradd --system --no-log-init --uid 10001 --gid 10001 --create-home --home-dir /home/flexarm \
        --shell /usr/sbin/nologin flexarm \
    && mkdir -p /var/cache/flexarm/numba /var/lib/flexarm \
    && chown -R 10001:10001 /var/cache/flexarm /var/lib/flexarm

# only the environment goes into this stage: no source tree, no wheel, no pip cache
COPY --from=venv /opt/flexarm /opt/flexarm

USER 10001:10001
WORKDIR /home/flexarm
# warm numba's cache as the runtime user: the kernels the server's start-up runs (simulate,
# batch_metrics) and the design path; a container then starts in ~2 s instead of compiling
RUN python -c "import flexarm_core as f; f.simulate(); f.batch_metrics([f.Scenario()]); \
f.sampled_poles_fast(f.Scenario())" \
    && test -n "$(find /var/cache/flexarm/numba -name '*.nbi' -print -quit)"

# lab sessions: the hand-ins' SQLite database lives here (FLEXARM_DATA_DIR); keep it on a
# volume so a new container keeps the class's work (or set FLEXARM_DATABASE_URL=postgresql://...)
ENV FLEXARM_DATA_DIR=/var/lib/flexarm
VOLUME ["/var/lib/flexarm"]
EXPOSE 8000
# healthy once /healthz says "ok" (it answers "starting" while the kernels load)
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import json, sys, urllib.request; \
r = urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4); \
sys.exit(0 if json.load(r).get('status') == 'ok' else 1)"]
# uvicorn handles SIGTERM itself (graceful shutdown, at most 5 s)
STOPSIGNAL SIGTERM
CMD ["flexarm", "serve", "--host", "0.0.0.0", "--port", "8000"]
