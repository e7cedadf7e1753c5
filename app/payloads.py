"""Core objects -> JSON-ready dicts (the shapes of SPEC 5), and run encoding for the wire."""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache
from typing import Any

import numpy as np
import orjson

from flexarm_core import (
    SIGNALS,
    GPIDesign,
    Scenario,
    SimulationResult,
    design_gpi,
    margins,
    sampled_poles_fast,
)

from .frames import run_frames

_JSON_OPTS = orjson.OPT_SERIALIZE_NUMPY


def dumps(obj: Any) -> bytes:
    """JSON with numpy arrays; NaN and infinities become null (never invalid JSON)."""
    return orjson.dumps(obj, option=_JSON_OPTS)


def _tf(tf: Any) -> dict[str, list[float]]:
    return {"num": [float(v) for v in np.atleast_1d(np.squeeze(tf.num[0][0]))],
            "den": [float(v) for v in np.atleast_1d(np.squeeze(tf.den[0][0]))]}


def _cplx(v: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.asarray(v, dtype=complex)]


@lru_cache(maxsize=1024)
def _design_part(d: GPIDesign) -> dict[str, Any]:
    """Everything that depends on the design alone (margins cost a few ms: cached)."""
    out_m = margins(d.outer * d.bar)
    in_m = margins(d.inner * d.motor)
    return {
        "omega0": d.omega0, "w2": d.w2, "A": d.A, "B": d.B,
        "gains": {"gamma_2": d.gamma[0], "gamma_1": d.gamma[1], "gamma_0": d.gamma[2],
                  "alpha_3": d.alpha[0], "alpha_2": d.alpha[1], "alpha_1": d.alpha[2],
                  "alpha_0": d.alpha[3]},
        "outer": _tf(d.outer), "inner": _tf(d.inner),
        "theta_m_ff": 1.0 / d.w2, "uc_ff": {"accel": 1.0 / d.A, "vel": d.B / d.A},
        "margins": {"outer": out_m.__dict__, "inner": in_m.__dict__},
        "discrete": {"method": d.method, "dt": d.sample_time, "outer": _tf(d.outer_d),
                     "inner": _tf(d.inner_d)},
        "design_poles": {"outer": _cplx(np.full(3, -d.a)), "inner": _cplx(np.full(4, -d.p))},
    }


def design_payload(sc: Scenario) -> dict[str, Any]:
    """SPEC 5 /design: gains, transfer functions (highest power first), poles and margins."""
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    out = dict(_design_part(d))
    z = sampled_poles_fast(sc)
    out["poles"] = {**out.pop("design_poles"), "sampled_true_z": _cplx(z),
                    "spectral_radius": float(np.max(np.abs(z)))}
    out["true_omega0"] = sc.plant.omega0
    out["flexural_rigidity"] = sc.plant.flexural_rigidity
    return out


def result_payload(r: SimulationResult) -> dict[str, Any]:
    out: dict[str, Any] = {name: r.signals[i] for i, name in enumerate(SIGNALS)}
    out["metrics"] = r.metrics
    return out


def result_csv(r: SimulationResult) -> str:
    """The run as CSV with a header row, one line per sample (full float precision)."""
    sig = r.signals.T
    lines = [",".join(SIGNALS)]
    lines.extend(",".join(_num(v) for v in row) for row in sig)
    return "\n".join(lines) + "\n"


def _num(v: float) -> str:
    return repr(float(v)) if np.isfinite(v) else ""


def encode_stream(sc: Scenario, run_id: str | int, chunk: int, fmt: str = "json",
                  cancel: Any = None) -> tuple[SimulationResult, list[bytes]]:
    """Simulate and pre-encode every frame of a stream (in a worker process, so the event loop
    only sends bytes). ``fmt``: ``json`` chunks (text frames) or ``binary`` chunks (one
    app.frames binary frame each); started and done are JSON text in both. ``cancel`` (an
    app.cancel.CancelToken) stops the run early."""
    from .cancel import run_simulation

    r = run_simulation(sc, cancel)
    n = int(r.signals.shape[1])
    frames = [dumps({"type": "started", "id": run_id, "n": n, "dt": sc.sample_time,
                     "format": fmt, "signals": list(SIGNALS), "design": design_payload(sc)})]
    if fmt == "binary":
        frames.extend(run_frames(run_id, SIGNALS, r.signals, chunk))
    else:
        for off in range(0, n, chunk):
            part: dict[str, Any] = {"type": "chunk", "id": run_id, "offset": off}
            for i, name in enumerate(SIGNALS):
                part[name] = r.signals[i, off : off + chunk]
            frames.append(dumps(part))
    frames.append(dumps({"type": "done", "id": run_id, "metrics": r.metrics}))
    return r, frames


# ------------------------------------------------------------------ large answers, in pieces
# The same bytes as dumps(result_payload(r)) / result_csv(r), produced a piece at a time so a
# server streams a 200k-sample run (~28 MB of JSON) without ever holding it encoded.

PIECE_SAMPLES = 16384  # samples per JSON piece (~300 KB)
PIECE_ROWS = 4096  # rows per CSV piece (~700 KB)


def result_json_pieces(r: SimulationResult, samples: int = PIECE_SAMPLES) -> Iterator[bytes]:
    n = r.signals.shape[1]
    for i, name in enumerate(SIGNALS):
        head = (b"{" if i == 0 else b",") + orjson.dumps(name) + b":["
        if n == 0:
            yield head + b"]"
            continue
        for off in range(0, n, samples):
            body = dumps(r.signals[i, off : off + samples])[1:-1]
            last = off + samples >= n
            yield (head if off == 0 else b",") + body + (b"]" if last else b"")
    yield b',"metrics":' + dumps(r.metrics) + b"}"


def result_csv_pieces(r: SimulationResult, rows: int = PIECE_ROWS) -> Iterator[bytes]:
    yield (",".join(SIGNALS) + "\n").encode()
    sig = r.signals.T
    for off in range(0, sig.shape[0], rows):
        yield "".join(",".join(_num(v) for v in row) + "\n" for row in sig[off : off + rows]).encode()
