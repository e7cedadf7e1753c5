"""The application factory: routers, limits, error handlers, and the lifespan that owns the
simulation pool, the batch jobs, the 3D viewer and the start-up state (app/startup.py)."""

from __future__ import annotations

import asyncio
import gc
import logging
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from flexarm_core import Scenario, __version__, batch_metrics, simulate

from . import docs, errors, lab
from .answers import AnswerBudget
from .cancel import Tokens, budget_of, run_metrics
from .cluster import DaskBatch
from .jobs import JobManager
from .limits import BodyLimit, ClientGate, ClientIdentity, ClientSlots
from .routers import batch, design, frontend, health, scenarios, stream
from .routers import export as export_router
from .routers import map as map_router
from .routers import simulate as simulate_router
from .security import HostAllowList, SecurityHeaders
from .settings import Settings
from .startup import StartupGate, StartupState
from .sweepcache import SharedSweeps
from .workers import SimPool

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
        app.state.pool = ThreadPoolExecutor(settings.simulate_workers, thread_name_prefix="flexarm-sim")
        # streams' and /simulate's CPU work on every core (app/workers.py), warm before serving
        app.state.procs = SimPool(settings)
        if warm_in_background:  # serving at once; /api/ answers 503 until both are warm
            procs = app.state.procs

            def warm() -> None:
                _warm_kernels()
                procs.start()

            startup.run_in_background(warm)
        else:
            startup.run_now(_warm_kernels)
            await asyncio.to_thread(app.state.procs.start)
        app.state.tokens = Tokens()
        # FLEXARM_DASK_SCHEDULER: batch chunks on that Dask cluster (app/cluster.py), else here
        app.state.cluster = (DaskBatch(settings.dask_scheduler, settings.dask_chunk)
                             if settings.dask_scheduler else None)
        batch_on: dict[str, Any] = (
            {"run": lambda scs, token: run_metrics(scs, token, budget=budget_of(settings))}
            if app.state.cluster is None else {"run": app.state.cluster.chunk_runner(),
                                     "max_chunk": 8 * settings.dask_chunk,
                                     "min_chunk": settings.dask_chunk})
        app.state.jobs = JobManager(
            settings.max_running_jobs, max_active=settings.max_active_jobs,
            per_client=settings.max_jobs_per_client, max_stored=settings.max_stored_jobs,
            per_client_stored=settings.max_stored_jobs_per_client,
            max_stored_runs=settings.max_stored_runs, ttl=settings.job_ttl, **batch_on)
        app.state.sweeps = SharedSweeps(settings.max_stored_jobs)  # identical sweeps, one job
        app.state.gate = ClientGate(settings.simulations_per_client,
                                    settings.max_requests_per_client - settings.simulations_per_client)
        app.state.answers = AnswerBudget(settings.max_answer_bytes)
        app.state.stream_slots = ClientSlots("streams", settings.max_streams_per_client,
                                             settings.max_streams, "FLEXARM_MAX_STREAMS_PER_CLIENT")
        app.state.streams = 0
        app.state.loop = asyncio.get_running_loop()
        app.state.viewer = viewer
        app.state.lab = lab.open_lab(settings)  # exercises, hand-ins database (migrated)
        if viewer is not None:
            viewer.start()
        # the start-up objects (numba, numpy, python-control, the app) live for good: keep the
        # cyclic collector from walking them on every full collection, which otherwise costs a
        # request more than its design does (benchmarks/bench_core.py, design_us_cpu*)
        gc.freeze()
        try:
            yield
        finally:
            if app.state.viewer is not None:
                app.state.viewer.stop()
            # SIGTERM exits within seconds whatever runs: every run's token is set (the core
            # stops within a few hundred samples), queued work is dropped, nothing is joined
            # without a bound
            app.state.tokens.set_all()
            app.state.jobs.shutdown(timeout=2.0)
            app.state.pool.shutdown(wait=False, cancel_futures=True)
            app.state.lab.close()
            app.state.procs.shutdown()
            if app.state.cluster is not None:
                app.state.cluster.close()

    # /docs and /redoc are served by app/docs.py from local assets (offline labs)
    app = FastAPI(title="flexarm", version=__version__, description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None, redoc_url=None,
                  responses=errors.responses(400, 422))
    app.state.settings = settings
    app.state.startup = startup
    app.state.clients = ClientIdentity(settings.trusted_proxies, settings.client_ip_header)
    docs.mount(app)
    errors.install(app)
    for r in (health.router, scenarios.router, design.router, simulate_router.router,
              batch.router, stream.router, map_router.router):
        app.include_router(r)
    app.include_router(export_router.router)
    lab.install(app)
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
    # outermost: headers on every answer (the refusals below included), then the Host check
    app.add_middleware(HostAllowList, bind_host=settings.host, allowed=settings.allowed_hosts,
                       cors_origins=settings.cors_origins)
    app.add_middleware(SecurityHeaders)
    return app


def app_factory() -> Any:
    """For `uvicorn --factory app.main:app_factory`."""
    return create_app()
