"""The truer arm's cost (SPEC 8): a 3-mode run against the one-mode run, measured in one
process, interleaved, best of many (the machine is shared: the minimum is the least noisy)."""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from flexarm_core import Scenario, simulate
from flexarm_core import kernel as K
from flexarm_core.simulator import pack, pack_plant

ROD = {"plant.beam_mass": 0.0095, "plant.modes": 3, "plant.damping_ratio": 0.01}
A8 = {"controller.outer_pole": 8.0}  # the rod's stable design (spillover at a = 12)


def kernel_call(sc: Scenario):
    P, mv = pack(sc)
    MP, dist = pack_plant(sc)
    out = np.empty((K.N_SIGNALS, sc.n_samples))
    met = np.empty(K.N_RESULTS)
    F = np.empty((K.N_LOOP_MAX, K.N_LOOP_MAX))
    tok = np.zeros(K.N_TOKEN, dtype=np.int64)
    none = np.empty((0, 0))
    return lambda: K.run_one(P, mv, np.empty(0), tok, out, met, F, MP, dist, none)


def best(fns: dict, repeat: int) -> dict:
    for f in fns.values():
        f()  # compile / warm
    ts: dict = {k: [] for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            ts[k].append(time.perf_counter() - t0)
    return {k: min(v) for k, v in ts.items()}


def main() -> None:
    repeat = 20 if "--quick" in sys.argv else 200
    base = Scenario().replace(**A8)
    cases = {
        "one_mode": base,
        "three_modes": base.replace(**ROD),
        "four_modes": base.replace(**{**ROD, "plant.modes": 4}),
        "three_modes_loads": base.replace(**ROD, disturbances=[
            {"kind": "tip_torque", "start": 1.0013, "stop": 2.0007, "value": 0.01},
            {"kind": "tip_impulse", "start": 2.5, "value": 1e-3, "stop": None}]),
    }
    full = best({k: (lambda s=s: simulate(s)) for k, s in cases.items()}, repeat)
    kern = best({k: kernel_call(s) for k, s in cases.items()}, repeat)
    print(json.dumps({
        "what": f"3-s paper move (1501 samples), best of {repeat} interleaved runs [ms]",
        "simulate_ms": {k: round(v * 1e3, 3) for k, v in full.items()},
        "kernel_ms": {k: round(v * 1e3, 3) for k, v in kern.items()},
        "ratio_simulate_3_modes_to_1": round(full["three_modes"] / full["one_mode"], 2),
        "ratio_kernel_3_modes_to_1": round(kern["three_modes"] / kern["one_mode"], 2),
        "target": "3-mode run within 3x the one-mode run (issue 9)",
    }, indent=1))


if __name__ == "__main__":
    main()
