"""The application factory: routers, limits, error handlers, and the lifespan that owns the
simulation pool, the batch jobs, the 3D viewer and the start-up state (app/startup.py)."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from flexarm_core import Scenario, __version__, batch_metrics, simulate

from . import errors
from .jobs import JobManager
from .limits import BodyLimit
from .routers import batch, design, frontend, health, scenarios, stream
from .routers import simulate as simulate_router
from .settings import Settings
from .startup import StartupGate, StartupState

log = logging.getLogger("flexarm")

DESCRIPTION = """GPI control of a single-link flexible arm (Becedas, Feliu, Sira-Ramírez).

Design the two-stage GPI controller, simulate the sampled-data loop against the true plant
(stick-slip friction, saturation, quantised and noisy sensors), sweep parameters in batch
jobs, and stream runs over a websocket. Every scenario field is optional; defaults are the
paper's platform. Bad input gets a 4xx whose `field` names the offending path."""


def _warm_kernels() -> None:
    """Compile (first start) or load from numba's cache the kernels every run uses."""
    simulate(Scenario())
    batch_metrics([Scenario()])


def create_app(settings: Settings | None = None, *, with_viewer: bool = True,
               warm_in_background: bool = False) -> FastAPI:
    """The app. ``warm_in_background`` (``flexarm serve``): the server answers while the kernels
    compile (/healthz "starting", the API 503); otherwise the lifespan's start-up waits for them
    (in-process test apps are ready when ``with TestClient(app)`` returns)."""
    settings = settings or Settings()
    startup = StartupState()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if warm_in_background:
            startup.run_in_background(_warm_kernels)
        else:
            startup.run_now(_warm_kernels)
        app.state.pool = ThreadPoolExecutor(settings.simulate_workers, thread_name_prefix="flexarm-sim")
        app.state.jobs = JobManager(settings.max_running_jobs, settings.max_stored_jobs,
                                    settings.job_ttl)
        app.state.streams = 0
        app.state.loop = asyncio.get_running_loop()
        app.state.viewer = viewer
        if viewer is not None:
            viewer.start()
        try:
            yield
        finally:
            if app.state.viewer is not None:
                app.state.viewer.stop()
            app.state.jobs.shutdown()
            app.state.pool.shutdown(wait=True, cancel_futures=True)

    # /docs and /redoc are served by app/routers/frontend.py from local assets (offline labs)
    app = FastAPI(title="flexarm", version=__version__, description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.startup = startup
    errors.install(app)
    for r in (health.router, scenarios.router, design.router, simulate_router.router,
              batch.router, stream.router):
        app.include_router(r)
    viewer = None
    if with_viewer:
        from .viewer import ArmViewer

        # viser only ever listens on loopback; browsers reach it through /viser/ on our port
        viewer = ArmViewer(host="127.0.0.1", port=settings.viser_port)
        app.include_router(viewer.router)
    frontend.mount(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(StartupGate, state=startup)
    if settings.cors_origins:  # none by default: the dashboard is same-origin
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "DELETE"], allow_headers=["*"])
    return app


def app_factory() -> Any:
    """For `uvicorn --factory app.main:app_factory`."""
    return create_app()
