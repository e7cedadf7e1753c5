"""Cancel tokens and work budgets for the server's runs, over the core's compiled checks.

A token is set by DELETE, by a newer stream run, by a client that went away, by a run's time
limit, or by shutdown; the core polls it inside the compiled loop (every few hundred samples,
and between the runs of a batch) and returns early with ``aborted`` saying so. Every token a
request creates is registered with a ``Tokens`` set so that shutdown can set them all: SIGTERM
exits within seconds whatever is running.

Two budgets bound a run: the core's work budget (plant work per sample, counted inside the
loop) and a wall-clock limit (FLEXARM_RUN_SECONDS, through the same token), whichever comes
first. A run stopped by either is still an answer: its samples up to the stop, its metrics, and
``metrics.aborted`` naming the cause.
"""

from __future__ import annotations

import threading
import weakref
from typing import Any

from flexarm_core import CancelToken as CoreToken
from flexarm_core import Scenario, SimulationResult, WorkBudget, batch_metrics, simulate

__all__ = ["CancelToken", "Tokens", "budget_of", "run_metrics", "run_simulation"]


class CancelToken:
    """Set once, read from any thread; ``core`` is what the compiled loop polls."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.core = CoreToken()
        self.reason: str | None = None  # why it was set, when not by its owner

    def set(self, reason: str | None = None) -> None:
        if not self._event.is_set():
            self.reason = reason
        self._event.set()
        self.core.cancel()

    def is_set(self) -> bool:
        return self._event.is_set()


class Tokens:
    """The live tokens of a server (weakly held): shutdown sets every one."""

    def __init__(self) -> None:
        self._live: weakref.WeakSet[CancelToken] = weakref.WeakSet()
        self._lock = threading.Lock()
        self.closed = False

    def new(self) -> CancelToken:
        t = CancelToken()
        with self._lock:
            if self.closed:
                t.set("the server is shutting down")
            self._live.add(t)
        return t

    def set_all(self) -> None:
        with self._lock:
            self.closed = True
            live = list(self._live)
        for t in live:
            t.set("the server is shutting down")


def budget_of(settings: Any) -> WorkBudget:
    return WorkBudget(float(settings.run_work_base), float(settings.run_work_per_sample))


def run_simulation(sc: Scenario, cancel: CancelToken | None = None, *,
                   budget: WorkBudget | None = None, seconds: float | None = None) -> SimulationResult:
    """One run under the budgets; a run stopped by its time limit says so in ``aborted``."""
    token = cancel or CancelToken()
    timer = None
    if seconds is not None:
        timer = threading.Timer(seconds, token.set,
                                kwargs={"reason": f"time budget exceeded: over {seconds:g} s of "
                                                  "computing (the server's FLEXARM_RUN_SECONDS)"})
        timer.daemon = True
        timer.start()
    try:
        r = simulate(sc, budget=budget, cancel=token.core)
    finally:
        if timer is not None:
            timer.cancel()
    aborted = r.metrics.get("aborted")
    if aborted and token.reason and str(aborted).startswith("cancelled"):
        r.metrics["aborted"] = f"{token.reason} ({aborted})"
    return r


def run_metrics(scenarios: list[Scenario], cancel: CancelToken | None = None, *,
                budget: WorkBudget | None = None) -> list[dict[str, Any]]:
    return batch_metrics(scenarios, budget=budget, cancel=cancel.core if cancel else None)
