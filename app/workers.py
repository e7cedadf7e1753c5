"""A pool of worker processes, one per core, for the CPU work of streams and REST.

Threads cannot share the cores here: validating a scenario (pydantic), designing the
controller (python-control) and encoding ~200 KB of JSON per run hold the GIL, so a thread pool
ran every stream on one core while the other idled (issue 13). Processes do not share a GIL.
Each worker warms the numba kernels when it starts (loaded from numba's on-disk cache), so the
first run of a class pays nothing. The viewer lives in the parent (viser's server is there):
a stream task sends back, besides the encoded frames, the run each tab's 3D arm plays, ready
to store (app/armrun.py).

Workers are started with ``spawn``: forking the server would copy uvicorn's and viser's
threads' locks in whatever state they are. A worker that dies (killed, out of memory) is
replaced; the calls it held fail with BrokenProcessPool and are run once more.
"""

from __future__ import annotations

import gc
import os
import threading
import time
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

from flexarm_core import Scenario, ScenarioError, batch_metrics, modal_beam, simulate

from .armrun import BEAM_POINTS, Run, finite_prefix, make_run
from .cancel import budget_of, run_simulation
from .errors import validation_payload
from .frames import decode_chunk
from .payloads import dumps, encode_stream, result_csv, result_payload
from .procpool import Done, ProcPool
from .schemas import ScenarioModel, to_scenario
from .settings import Settings
from .streamqueue import StreamQueue

__all__ = ["SimPool", "StreamError", "StreamRun", "parse_scenario", "stream_task"]

TIMED_SAMPLES = 20_001  # runs longer than this (40 s at 2 ms) also get the time budget
_settings: Settings | None = None  # this worker's copy of the server's limits


@dataclass(frozen=True)
class StreamRun:
    """A simulated, encoded run, as a worker hands it back.

    Attributes
    ----------
    frames : list of bytes
        ``started`` (JSON), the chunks (JSON text or app.frames binary), ``done`` (JSON).
    binary : bool
        Whether the chunk frames are binary websocket messages.
    t : ndarray or None
        Sample times [s], for the realtime pace; None in a binary run (`times` reads them off
        the frames: they are not sent twice).
    arm : app.armrun.Run or None
        The run as the tab's 3D arm plays it (validated, thinned, the truer arm's bend summed),
        built here so that the event loop only stores it; None if not asked for or if nothing
        of it is finite.
    arm_error : str or None
        Why the 3D arm refused the run (the run's frames still go out).
    """

    frames: list[bytes]
    binary: bool
    t: np.ndarray | None
    arm: Run | None = None
    arm_error: str | None = None

    def times(self) -> np.ndarray:
        """The sample times [s] of the run."""
        if self.t is not None:
            return self.t
        chunks = [decode_chunk(f).signals["t"] for f in self.frames[1:-1]]
        return np.concatenate(chunks) if chunks else np.zeros(0)


@dataclass(frozen=True)
class StreamError:
    """A run refused before simulating: ``detail`` names ``field`` (a path like scenario.plant.tip_mass)."""

    detail: str
    field: str


def parse_scenario(raw: Any, settings: Settings) -> Scenario | StreamError:
    """A stream's ``scenario`` member -> a Scenario within the server's limits, or the error."""
    from .routers.common import check_limits  # the REST routes' own limits, one source

    try:
        model = ScenarioModel.model_validate(raw if raw is not None else {})
        return check_limits(to_scenario(model), settings)
    except ValidationError as e:
        p = validation_payload(list(e.errors()))
        fld = "scenario" if p["field"] == "body" else f"scenario.{p['field']}"
        msg = p["errors"][0]["message"] if p["errors"] else "invalid"
        return StreamError(f"{fld}: {msg}", fld)
    except ScenarioError as e:
        return StreamError(f"scenario.{e.field}: {e.message}", f"scenario.{e.field}")


def stream_task(raw: Any, run_id: str | int, chunk: int, fmt: str,
                arm: bool = False) -> StreamRun | StreamError:
    """Validate, simulate and encode one stream run (in a worker); ``arm``: build the run the
    tab's 3D arm plays too."""
    assert _settings is not None, "stream_task runs in a SimPool worker"
    sc = parse_scenario(raw, _settings)
    if isinstance(sc, StreamError):
        return sc
    r, frames = encode_stream(sc, run_id, chunk, None, budget_of(_settings), _time_limit(sc),
                              fmt=fmt)
    played, why = _arm_run(sc, r) if arm else (None, None)
    return StreamRun(frames, fmt == "binary", None if fmt == "binary" else r.t.copy(), played, why)


def _arm_run(sc: Scenario, r: Any) -> tuple[Run | None, str | None]:
    """The finite part of ``r`` as the 3D arm plays it (the truer arm bent by its modes)."""
    n = finite_prefix(r.t, r.theta_m, r.theta_t, r.theta_t_ref)
    if n == 0:
        return None, None
    modal = shapes = None
    if r.plant_state is not None:  # the truer arm (SPEC 8): the 3D view bends it by its modes
        modal = r.modal[:, :n]
        shapes = modal_beam(sc.plant).shapes(np.linspace(0.0, sc.plant.length, BEAM_POINTS))
    try:
        return make_run(r.t[:n], r.theta_m[:n], r.theta_t[:n], r.theta_t_ref[:n],
                        sc.plant.tip_mass, sc.plant.length, modal, shapes), None
    except ValueError as e:
        return None, str(e)


def _time_limit(sc: Scenario) -> float | None:
    """The time budget of a run in a worker: only for long runs. The work budget bounds every
    run already; the time limit's timer thread cost ~10 ms per run on a loaded machine (half of
    a class-sized run's cost), for runs that take a few ms."""
    assert _settings is not None, "runs in a SimPool worker"
    return _settings.run_seconds if sc.n_samples > TIMED_SAMPLES else None


def _run(sc: Scenario) -> Any:
    """One run under the server's work and time budgets (app/cancel.py)."""
    assert _settings is not None, "runs in a SimPool worker"
    return run_simulation(sc, None, budget=budget_of(_settings), seconds=_time_limit(sc))


def simulate_json(sc: Scenario) -> bytes:
    """POST /simulate's JSON body."""
    return dumps(result_payload(_run(sc)))


def simulate_csv(sc: Scenario) -> bytes:
    """POST /simulate's CSV body."""
    return result_csv(_run(sc)).encode()


def metrics_chunk(scenarios: list[Scenario]) -> list[dict[str, Any]]:
    """A batch job's chunk: metrics only."""
    return batch_metrics(scenarios)


def _init(settings: Settings) -> None:
    global _settings
    _settings = settings
    # a server killed with SIGKILL cannot stop its workers: they notice and leave by themselves
    parent = os.getppid()
    threading.Thread(target=_exit_with, args=(parent,), daemon=True, name="flexarm-orphan").start()
    # warm the compiled kernels and the design path: the first run of a class pays nothing
    simulate(Scenario())
    batch_metrics([Scenario()])
    encode_stream(Scenario(), "warm", settings.stream_chunk, fmt="binary")
    gc.freeze()  # as the server does (app/main.py): full collections skip the start-up objects


def _exit_with(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def processes_for(settings: Settings) -> int:
    """Worker count: the setting, or every core this process may run on."""
    if settings.sim_processes > 0:
        return settings.sim_processes
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class SimPool:
    """The server's worker processes (app/procpool.py: the event loop talks to each over a
    socket, no executor threads). A call whose worker died under it runs once more; a dead
    worker is replaced."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.processes = processes_for(settings)
        # one BLAS thread per worker: the workers are the parallelism (see app/cli.py); spawned
        # children read this from the environment when numpy loads
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        self._pool = ProcPool(self.processes, _init, (settings,))
        # stream runs reach the pool through a fair, latest-wins line; as many in the pool as
        # it takes calls (one computing and one queued per worker): a run still in the line
        # can be replaced by its client's next one, a run in a worker cannot
        self.streams = StreamQueue(self, self.processes * self._pool.pipeline)

    @property
    def restarts(self) -> int:
        """Workers replaced after dying."""
        return self._pool.restarts

    def start(self, timeout: float = 300.0) -> list[int]:
        """Spawn every worker now and wait until each has warmed up; their pids."""
        return self._pool.start(timeout)

    def pids(self) -> list[int]:
        return self._pool.pids()

    def submit(self, fn: Any, args: tuple[Any, ...], done: Done) -> None:
        """`fn(*args)` in a worker, ``done(ok, value)`` on the event loop with its answer
        (app/procpool.py); a call whose worker died under it runs once more."""

        def first(ok: bool, value: Any) -> None:
            if not ok and isinstance(value, BrokenProcessPool):
                try:
                    self._pool.submit(fn, args, again)
                except Exception as e:  # shut down meanwhile
                    done(False, e)
                return
            done(ok, value)

        def again(ok: bool, value: Any) -> None:
            if not ok and isinstance(value, BrokenProcessPool):
                value = RuntimeError("simulation workers keep dying; try again later")
            done(ok, value)

        self._pool.submit(fn, args, first)

    async def run(self, fn: Any, *args: Any) -> Any:
        """`fn(*args)` in a worker, awaited without blocking the event loop. A call whose
        worker died under it runs once more on another worker."""
        for attempt in (1, 2):
            try:
                return await self._pool.run(fn, *args)
            except BrokenProcessPool:
                if attempt == 2:
                    raise RuntimeError("simulation workers keep dying; try again later") from None
        raise AssertionError("unreachable")

    def shutdown(self) -> None:
        self._pool.shutdown()
