"""Cancel tokens and work budgets for the server's runs, over the core's compiled checks.

A token is set by DELETE, by a newer stream run, by a client that went away, or by shutdown; the
core polls it inside the compiled loop (every few hundred samples, and between the runs of a
batch) and returns early. Every token a request creates is registered with a ``Tokens`` set so
that shutdown can set them all: SIGTERM exits within seconds whatever is running.
"""

from __future__ import annotations

import inspect
import threading
import weakref
from typing import Any

import flexarm_core as core
from flexarm_core import Scenario, SimulationResult, batch_metrics, simulate

__all__ = ["CancelToken", "Tokens", "run_metrics", "run_simulation"]

_CoreToken: Any = getattr(core, "CancelToken", None)


def _accepts(fn: Any, name: str) -> bool:
    try:
        return name in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


_SIM_CANCEL = _accepts(simulate, "cancel")
_BATCH_CANCEL = _accepts(batch_metrics, "cancel")


class CancelToken:
    """Set once, read from any thread; ``core`` is what the core's functions poll."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.core: Any = _CoreToken() if _CoreToken is not None else self._event

    def set(self) -> None:
        self._event.set()
        if self.core is not self._event:
            self.core.set()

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
                t.set()
            self._live.add(t)
        return t

    def set_all(self) -> None:
        with self._lock:
            self.closed = True
            live = list(self._live)
        for t in live:
            t.set()


def run_simulation(sc: Scenario, cancel: CancelToken | None = None) -> SimulationResult:
    if cancel is not None and _SIM_CANCEL:
        return simulate(sc, cancel=cancel.core)  # type: ignore[call-arg,unused-ignore]
    return simulate(sc)


def run_metrics(scenarios: list[Scenario], cancel: CancelToken | None = None) -> list[dict[str, Any]]:
    if cancel is not None and _BATCH_CANCEL:
        return batch_metrics(scenarios, cancel=cancel.core)  # type: ignore[call-arg,unused-ignore]
    return batch_metrics(scenarios)
