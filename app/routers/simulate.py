"""One run, as JSON or CSV, streamed.

Each client gets its turn (FLEXARM_SIMULATIONS_PER_CLIENT at once, the rest of its requests
wait), every run is bounded by the core's work budget and cancelled if the client hangs up or
the server stops, and the answer is streamed in pieces encoded off the event loop.
"""

from __future__ import annotations

import asyncio
import weakref
from collections.abc import Iterator
from typing import Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from flexarm_core import SIGNALS

from ..answers import StreamedAnswer
from ..cancel import budget_of, run_simulation
from ..errors import ApiError, responses
from ..payloads import result_csv_pieces, result_json_pieces
from ..schemas import ScenarioModel, SimulationAnswer
from ..workers import simulate_csv, simulate_json
from .common import client_of, off_loop, scenario_from, settings_of

router = APIRouter(prefix="/api/v1", tags=["simulate"])

N_SIGNALS = len(SIGNALS)  # arrays held by a result (float64 each)
# results up to this many bytes of arrays (~58k samples) are made whole in a worker process;
# larger ones are streamed in pieces from a thread, cancellable when the client hangs up
WHOLE_IN_WORKER = 4 << 20


@router.post("/simulate", response_model=SimulationAnswer,
             responses={200: {"content": {"text/csv": {"schema": {"type": "string"}}},
                              "description": "The signals of SPEC 4 and the metrics "
                                             "(``metrics.aborted`` says why a run stopped early)"},
                        **responses(400, 413, 422, 429, 503)})
async def simulate(
    request: Request,
    scenario: ScenarioModel | None = None,
    format: Literal["json", "csv"] | None = Query(None, description="csv for CSV; or Accept: text/csv"),
) -> Response:
    """Simulate a scenario: the signals of SPEC 4 (one sample per control period) and metrics."""
    settings = settings_of(request)
    sc = scenario_from(scenario, settings)
    want_csv = format == "csv" or (format is None and "text/csv" in request.headers.get("accept", ""))
    st = request.app.state
    client = client_of(request)
    size = sc.n_samples * N_SIGNALS * 8
    await st.gate.enter(client)
    held = {"gate": True, "bytes": 0}

    def release() -> None:  # idempotent: the answer's end, an error, or a lost answer
        if held["bytes"]:
            st.answers.give(held["bytes"])
            held["bytes"] = 0
        if held["gate"]:
            held["gate"] = False
            st.gate.leave(client)

    try:
        if not await st.answers.take(size, wait=settings.http_send_timeout):
            raise ApiError(503, f"server: answers in flight hold {st.answers.used >> 20} MiB (the "
                           "server's FLEXARM_MAX_ANSWER_BYTES); try again shortly", None,
                           headers={"retry-after": "5"})
        held["bytes"] = size
        pieces: Iterator[bytes]
        if size <= WHOLE_IN_WORKER:
            # a class-sized run: simulated and encoded in a worker process (app/workers.py), on
            # any core; the GIL would serialise the encoding in threads. The answer is one piece.
            # A client that hangs up does not stop it: it is short, and bounded by the budgets.
            fn = simulate_csv if want_csv else simulate_json
            pieces = iter([await st.procs.run(fn, sc)])
        else:
            token = st.tokens.new()
            budget = budget_of(settings)
            work = asyncio.ensure_future(off_loop(
                request, lambda: run_simulation(sc, token, budget=budget, seconds=settings.run_seconds)))
            try:
                result = await asyncio.shield(work)
            except asyncio.CancelledError:  # the client went away: stop the run too
                token.set()
                raise
            pieces = result_csv_pieces(result) if want_csv else result_json_pieces(result)
        headers = {"content-disposition": 'attachment; filename="run.csv"'} if want_csv else None
        # the turn and the bytes are held until the answer is sent: a client that stops reading
        # holds its own share, never another's
        answer = StreamedAnswer(pieces, media_type="text/csv" if want_csv else "application/json",
                                send_timeout=settings.http_send_timeout, headers=headers,
                                on_close=release, size_hint=size)
        weakref.finalize(answer, release)  # never sent (a failure in between): still released
        return answer
    except BaseException:
        release()
        raise
