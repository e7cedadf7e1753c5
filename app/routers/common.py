"""Helpers the routers share: the server's limits, who the client is, and running work off the
event loop."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import Request
from starlette.requests import HTTPConnection

from flexarm_core import Scenario, ScenarioError

from ..schemas import ScenarioModel, to_scenario
from ..settings import Settings

T = TypeVar("T")


def n_samples(duration: float, sample_time: float) -> int:
    """Samples at t = 0, Ts, ..., duration (as ``Scenario.n_samples`` counts them)."""
    return int(math.floor(duration / sample_time + 1e-9)) + 1


def check_size(duration: float, sample_time: float, settings: Settings, prefix: str = "") -> None:
    """The server's size limits, tighter than the library's, named by field: checked before the
    library builds the scenario, so the limit cited is this server's."""
    if duration > settings.max_duration:
        raise ScenarioError(f"{prefix}duration",
                            f"at most {settings.max_duration:g} s on this server, got {duration:g}")
    n = n_samples(duration, sample_time)
    if n > settings.max_samples:
        raise ScenarioError(f"{prefix}sample_time",
                            f"{n} samples (duration / sample_time); at most "
                            f"{settings.max_samples} on this server")


def check_limits(sc: Scenario, settings: Settings, prefix: str = "") -> Scenario:
    check_size(sc.duration, sc.sample_time, settings, prefix)
    return sc


def scenario_from(model: ScenarioModel | None, settings: Settings, prefix: str = "") -> Scenario:
    model = model or ScenarioModel()
    check_size(model.duration, model.sample_time, settings, prefix)
    try:
        return to_scenario(model)
    except ScenarioError as e:
        if prefix:
            raise ScenarioError(f"{prefix}{e.field}", e.message) from None
        raise


async def off_loop(request_or_app: Any, fn: Callable[..., T], *args: Any) -> T:
    """Run CPU work on the app's bounded simulation pool, never on the event loop."""
    app = getattr(request_or_app, "app", request_or_app)
    return await asyncio.get_running_loop().run_in_executor(app.state.pool, fn, *args)


def settings_of(request: HTTPConnection) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def client_of(conn: HTTPConnection) -> str:
    """The client a request or websocket counts against (FLEXARM_TRUSTED_PROXIES aware)."""
    return str(conn.app.state.clients.of(conn.scope))


__all__ = [
    "Request",
    "check_limits",
    "check_size",
    "client_of",
    "n_samples",
    "off_loop",
    "scenario_from",
    "settings_of",
]
