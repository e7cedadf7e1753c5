"""Cost of one step of the exported controllers on this machine (a host, not a rig: the figure
to compare is the share of the 2 ms period, and a microcontroller is 10-100x slower).

Prints one JSON object: ns per flexarm_step (C, -O2, double and float builds) over the measured
signals of the paper's run, replayed in a loop, and us per Controller.step (CPython).
Usage: python benchmarks/bench_export.py [--quick]
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flexarm_core import Scenario, export_controller, simulate

TIMER_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "flexarm_controller.h"
int main(int argc, char **argv) {
    long n = 0, reps = atol(argv[1]), i, r;
    static double thm[200000], gam[200000];
    double acc = 0.0, ns;
    struct timespec t0, t1;
    flexarm_ctrl c;
    while (n < 200000 && scanf("%lf %lf", &thm[n], &gam[n]) == 2) n++;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (r = 0; r < reps; r++) {
        flexarm_init(&c);
        for (i = 0; i < n; i++) acc += flexarm_step(&c, thm[i], gam[i]);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / ((double)n * reps);
    printf("%.3f %.17g\n", ns, acc);
    return 0;
}
"""


def main(quick: bool) -> dict[str, float]:
    sc = Scenario()
    r = simulate(sc)
    pairs = "".join(f"{float(a)!r} {float(b)!r}\n" for a, b in zip(r.theta_m_meas, r.gamma_meas, strict=True))
    out: dict[str, float] = {"samples_per_run": float(r.t.size)}
    reps = 200 if quick else 2000
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name, text in export_controller(sc, "c").files.items():
            (d / name).write_text(text)
        (d / "timer.c").write_text(TIMER_C)
        for build, flags in (("double", []), ("float", ["-DFLEXARM_REAL=float"])):
            exe = d / f"timer_{build}"
            subprocess.run(["gcc", "-std=c99", "-O2", *flags, str(d / "flexarm_controller.c"),
                            str(d / "timer.c"), "-o", str(exe)], check=True)
            res = subprocess.run([str(exe), str(reps)], input=pairs, capture_output=True, text=True,
                                 check=True)
            out[f"c_{build}_ns_per_step"] = float(res.stdout.split()[0])
        for name, text in export_controller(sc, "python").files.items():
            (d / name).write_text(text)
        spec = importlib.util.spec_from_file_location("fc_bench", d / "flexarm_controller.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        thm, gam = r.theta_m_meas.tolist(), r.gamma_meas.tolist()
        best = float("inf")
        for _ in range(3 if quick else 10):
            c = mod.Controller()
            t0 = time.perf_counter()
            for a, b in zip(thm, gam, strict=True):
                c.step(a, b)
            best = min(best, (time.perf_counter() - t0) / len(thm))
        out["python_us_per_step"] = best * 1e6
    out["c_double_share_of_2ms_period"] = out["c_double_ns_per_step"] * 1e-9 / sc.sample_time
    return out


if __name__ == "__main__":
    print(json.dumps(main("--quick" in sys.argv), indent=2))
