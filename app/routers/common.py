"""Helpers the routers share: settings limits and running work off the event loop."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import Request

from flexarm_core import Scenario, ScenarioError

from ..schemas import ScenarioModel, to_scenario
from ..settings import Settings

T = TypeVar("T")


def check_limits(sc: Scenario, settings: Settings, prefix: str = "") -> Scenario:
    """The server's limits, tighter than the library's, named by field."""
    if sc.duration > settings.max_duration:
        raise ScenarioError(f"{prefix}duration",
                            f"at most {settings.max_duration:g} s on this server, got {sc.duration:g}")
    if sc.n_samples > settings.max_samples:
        raise ScenarioError(f"{prefix}sample_time",
                            f"{sc.n_samples} samples (duration / sample_time); at most "
                            f"{settings.max_samples} on this server")
    return sc


def scenario_from(model: ScenarioModel | None, settings: Settings) -> Scenario:
    return check_limits(to_scenario(model or ScenarioModel()), settings)


async def off_loop(request_or_app: Any, fn: Callable[..., T], *args: Any) -> T:
    """Run CPU work on the app's bounded simulation pool, never on the event loop."""
    app = getattr(request_or_app, "app", request_or_app)
    return await asyncio.get_running_loop().run_in_executor(app.state.pool, fn, *args)


def settings_of(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings
