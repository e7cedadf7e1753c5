"""Core objects -> JSON-ready dicts (the shapes of SPEC 5), and run encoding for the wire."""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Iterator
from functools import lru_cache
from typing import Any

import numpy as np
import orjson

from flexarm_core import (
    DESIGN_VIEW_NOTE,
    SIGNALS,
    Bode,
    GPIDesign,
    LoopAnalysis,
    LoopMargins,
    Nyquist,
    PoleMap,
    Scenario,
    SimulationResult,
    design_gpi,
    design_margins,
    loops_of_design,
    plant_frequencies,
    sampled_poles_fast,
)

from .frames import run_frames

_JSON_OPTS = orjson.OPT_SERIALIZE_NUMPY


def dumps(obj: Any) -> bytes:
    """JSON with numpy arrays; NaN and infinities become null (never invalid JSON)."""
    return orjson.dumps(obj, option=_JSON_OPTS)


def _cplx(v: np.ndarray) -> list[list[float | None]]:
    return [[_f(z.real), _f(z.imag)] for z in np.asarray(v, dtype=complex).tolist()]


def _f(v: float | None) -> float | None:
    # math.isfinite on plain floats: numpy's costs ~1 us a call, and a started frame has dozens
    return None if v is None or not math.isfinite(v) else float(v)


def margins_payload(m: LoopMargins) -> dict[str, Any]:
    """One loop's margins (SPEC 7 names; None where a margin does not exist)."""
    return {
        "phase_margin_deg": _f(m.phase_margin_deg), "crossover_rad_s": _f(m.crossover_rad_s),
        "gain_margin_upper": _f(m.gain_margin_upper), "gain_margin_lower": _f(m.gain_margin_lower),
        "delay_margin_s": _f(m.delay_margin_s), "min_return_difference": _f(m.min_return_difference),
        "stable": m.stable, "gain_crossovers": [float(w) for w in m.gain_crossovers],
        "phase_crossovers": [float(w) for w in m.phase_crossovers],
    }


def bode_payload(b: Bode) -> dict[str, Any]:
    return {"omega": b.omega, "mag_db": b.magnitude_db, "phase_deg": b.phase_deg}


def nyquist_payload(n: Nyquist) -> dict[str, Any]:
    return {"omega": n.omega, "re": np.ascontiguousarray(n.real), "im": np.ascontiguousarray(n.imag)}


def analysis_payload(la: LoopAnalysis) -> dict[str, Any]:
    """/api/v1/analysis: poles, margins (the actuator loop's, and the design view), Bode of
    every loop in the -180 deg convention, and the actuator loop's Nyquist curve."""
    p = la.poles
    return {
        "poles": {"outer_design": _cplx(p.outer_design), "inner_design": _cplx(p.inner_design),
                  "sampled_true_z": _cplx(p.sampled_z), "sampled_true_s": _cplx(p.sampled_s),
                  "spectral_radius": _f(p.spectral_radius)},
        "margins": {"actuator": margins_payload(la.actuator),
                    "design_view": {k: margins_payload(v) for k, v in la.design_view.items()},
                    "design_view_note": DESIGN_VIEW_NOTE},
        "bode": {k: bode_payload(v) for k, v in la.bode.items()},
        "nyquist": {"actuator": nyquist_payload(la.nyquist)},
        "computation_delay": la.computation_delay,
        "sample_time": la.sample_time,
    }


def plant_payload(sc: Scenario) -> dict[str, Any]:
    """/api/v1/analysis ``plant`` (SPEC 8): the true arm's natural frequencies [rad/s], one
    per mode, with the hub locked and free on its motor, beside the design's omega_0."""
    pl = sc.plant
    return {**plant_frequencies(pl), "modes": pl.modes, "beam_mass": pl.beam_mass,
            "damping_ratio": pl.damping_ratio,
            "design_omega0": design_gpi(pl, sc.controller, sc.sample_time).omega0,
            "flexural_rigidity": pl.flexural_rigidity}


_VIEW_CACHE: OrderedDict[tuple[float, ...], dict[str, Any]] = OrderedDict()
_VIEW_CACHE_SIZE = 1024
_VIEW_LOCK = threading.Lock()


def _design_view(d: GPIDesign) -> dict[str, Any]:
    """The design view's margins (a few ms), cached on the numbers the continuous loops depend
    on (not on Ts or the method, nor on the design object's identity)."""
    key = (d.a, d.p, d.w2, d.A, d.B)
    with _VIEW_LOCK:
        hit = _VIEW_CACHE.get(key)
        if hit is not None:
            _VIEW_CACHE.move_to_end(key)
            return hit
    view = design_margins(loops=loops_of_design(d))
    out = {**{k: margins_payload(v) for k, v in view.items()}, "design_view_note": DESIGN_VIEW_NOTE}
    with _VIEW_LOCK:
        _VIEW_CACHE[key] = out
        while len(_VIEW_CACHE) > _VIEW_CACHE_SIZE:
            _VIEW_CACHE.popitem(last=False)
    return out


def map_payload(m: PoleMap) -> dict[str, Any]:
    """/api/v1/map: axis values, each metric as rows (y) of columns (x), stability."""
    return {"x": m.x.values, "y": m.y.values, "metrics": dict(m.metrics), "stable": m.stable,
            "spectral_radius": m.spectral_radius}


def _poly(num: Any, den: Any) -> dict[str, list[float]]:
    return {"num": [float(v) for v in num], "den": [float(v) for v in den]}


@lru_cache(maxsize=1024)
def _design_part(d: GPIDesign) -> dict[str, Any]:
    """Everything that depends on the design alone, in closed form from its gains and its
    discrete coefficients (no python-control: this runs for every streamed run)."""
    g2, g1, g0 = d.gamma
    a3, a2, a1, a0 = d.alpha
    bo, ao, bi, ai = d.discrete_coefficients()
    return {
        "omega0": d.omega0, "w2": d.w2, "A": d.A, "B": d.B,
        "gains": {"gamma_2": g2, "gamma_1": g1, "gamma_0": g0,
                  "alpha_3": a3, "alpha_2": a2, "alpha_1": a1, "alpha_0": a0},
        "outer": _poly([g1, g0], [1.0, g2]), "inner": _poly([a2, a1, a0], [1.0, a3, 0.0]),
        "theta_m_ff": 1.0 / d.w2, "uc_ff": {"accel": 1.0 / d.A, "vel": d.B / d.A},
        "discrete": {"method": d.method, "dt": d.sample_time, "outer": _poly(bo, ao),
                     "inner": _poly(bi, ai)},
        "design_poles": {"outer": _cplx(np.full(3, -d.a)), "inner": _cplx(np.full(4, -d.p))},
    }


def stream_design_payload(sc: Scenario, poles: np.ndarray | None = None) -> dict[str, Any]:
    """The design as a stream's ``started`` frame carries it: gains, both controllers, the
    feedforwards and the poles, all closed form (tens of microseconds). The design view's
    margins (milliseconds per new design) are /design's and /analysis's, not every run's.
    ``poles``: the run's sampled-loop poles (`SimulationResult.poles`) when already known."""
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    out = dict(_design_part(d))
    z = sampled_poles_fast(sc) if poles is None else poles
    out["poles"] = {**out.pop("design_poles"), "sampled_true_z": _cplx(z),
                    "spectral_radius": float(np.max(np.abs(z)))}
    out["true_omega0"] = sc.plant.omega0
    out["flexural_rigidity"] = sc.plant.flexural_rigidity
    return out


def design_payload(sc: Scenario) -> dict[str, Any]:
    """SPEC 5 /design: gains, transfer functions (highest power first), poles and margins."""
    out = stream_design_payload(sc)
    out["margins"] = _design_view(design_gpi(sc.plant, sc.controller, sc.sample_time))
    return out


def result_payload(r: SimulationResult) -> dict[str, Any]:
    out: dict[str, Any] = {name: r.signals[i] for i, name in enumerate(SIGNALS)}
    out["metrics"] = r.metrics
    if r.plant_state is not None:  # the truer arm (SPEC 8): q_1..q_N [m], w = sum phi_i q_i
        out["modal"] = r.modal
    return out


def result_csv(r: SimulationResult) -> str:
    """The run as CSV with a header row, one line per sample (full float precision)."""
    sig = r.signals.T
    lines = [",".join(SIGNALS)]
    lines.extend(",".join(_num(v) for v in row) for row in sig)
    return "\n".join(lines) + "\n"


def _num(v: float) -> str:
    return repr(float(v)) if np.isfinite(v) else ""


def encode_stream(sc: Scenario, run_id: str | int, chunk: int, cancel: Any = None, budget: Any = None,
                  seconds: float | None = None, *,
                  fmt: str = "json") -> tuple[SimulationResult, list[bytes]]:
    """Simulate and pre-encode every frame of a stream (in a worker process, so the event loop
    only sends bytes); ``cancel`` (an app.cancel.CancelToken), the work ``budget`` and the time
    limit ``seconds`` stop the run early (see app/cancel.py). ``fmt``: ``json`` chunks (text
    frames) or ``binary`` chunks (one app.frames binary frame each); started and done are JSON
    text in both."""
    from .cancel import run_simulation

    r = run_simulation(sc, cancel, budget=budget, seconds=seconds)
    n = int(r.signals.shape[1])
    frames = [dumps({"type": "started", "id": run_id, "n": n, "dt": sc.sample_time,
                     "format": fmt, "signals": list(SIGNALS),
                     "design": stream_design_payload(sc, r.poles)})]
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
