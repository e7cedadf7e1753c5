"""Typed dependencies: what the lifespan (app/main.py) builds, reached by routers as
``Annotated[..., Depends()]`` parameters instead of untyped ``app.state`` look-ups.

Usage: ``async def route(settings: SettingsDep, viewer: ViewerDep) -> ...`` (HTTP and websocket
routes alike: the getters take an ``HTTPConnection``)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Annotated

from fastapi import Depends
from starlette.requests import HTTPConnection

from .jobs import JobManager
from .settings import Settings
from .viewer import ArmViewer

__all__ = [
    "JobsDep",
    "PoolDep",
    "SettingsDep",
    "ViewerDep",
    "get_jobs",
    "get_pool",
    "get_settings",
    "get_viewer",
]


def get_settings(conn: HTTPConnection) -> Settings:
    """The app's settings (set by create_app)."""
    settings: Settings = conn.app.state.settings
    return settings


def get_pool(conn: HTTPConnection) -> ThreadPoolExecutor:
    """The bounded thread pool that runs simulations off the event loop."""
    pool: ThreadPoolExecutor = conn.app.state.pool
    return pool


def get_jobs(conn: HTTPConnection) -> JobManager:
    """The batch jobs."""
    jobs: JobManager = conn.app.state.jobs
    return jobs


def get_viewer(conn: HTTPConnection) -> ArmViewer | None:
    """The 3D viewer, or None in an app built without it (``create_app(with_viewer=False)``)."""
    viewer: ArmViewer | None = getattr(conn.app.state, "viewer", None)
    return viewer


SettingsDep = Annotated[Settings, Depends(get_settings)]
PoolDep = Annotated[ThreadPoolExecutor, Depends(get_pool)]
JobsDep = Annotated[JobManager, Depends(get_jobs)]
ViewerDep = Annotated[ArmViewer | None, Depends(get_viewer)]
