"""Speed of the core simulator against the same loop built the python-control way.

Prints one JSON object: median single-run times, their ratio, batch throughput and peak memory,
all measured in this process on this machine (ratios are what to compare across machines).
Usage: python benchmarks/bench_core.py [--quick]
"""

from __future__ import annotations

import json
import resource
import statistics
import sys
import time

import control
import numpy as np

from flexarm_core import Scenario, batch_metrics, design_gpi, simulate, simulate_batch


def python_control_loop(sc: Scenario) -> control.InterconnectedSystem:
    """Nonlinear plant + continuous GPI blocks, as a python-control user would write it."""
    pl = sc.plant
    d = design_gpi(pl, sc.controller, sc.sample_time)
    J, nu, k, n, c, Gc = (pl.motor_inertia, pl.viscous_friction, pl.motor_constant,
                          pl.gear_ratio, pl.stiffness, pl.coulomb_friction)
    w2 = pl.omega0**2

    def plant_rhs(t, x, u, params):
        gam = c * (x[0] - x[2])
        fric = Gc * np.tanh(x[1] / 1e-3)  # smooth sign(): an ODE solver cannot take a jump
        return [x[1], (k / n * u[0] - fric / n - nu * x[1] - gam / n**2) / J, x[3],
                w2 * (x[0] - x[2])]

    def plant_out(t, x, u, params):
        return [x[0], c * (x[0] - x[2]), x[2]]

    plant = control.nlsys(plant_rhs, plant_out, inputs=["u"], outputs=["thm", "gam", "tht"],
                          states=4, name="plant")
    est = control.ss([], [], [], [[1, -1, 1 / c]], inputs=["r", "thm", "gam"], outputs=["e_o"])
    outer = control.ss(d.outer, inputs=["e_o"], outputs=["yo"])
    thmr = control.summing_junction(inputs=["thm_ref", "yo"], output="thmr")
    ei = control.summing_junction(inputs=["thmr", "-thm"], output="e_i")
    inner = control.ss(d.inner, inputs=["e_i"], outputs=["v"])
    umax = pl.voltage_limit

    def sat(t, x, u, params):
        return [np.clip(u[0] + u[1] + u[2] / (k * n), -umax, umax)]

    act = control.nlsys(None, sat, inputs=["uc_ff", "v", "gam"], outputs=["u"], name="act")
    return control.interconnect([plant, est, outer, thmr, ei, inner, act],
                                inplist=["r", "thm_ref", "uc_ff"], outlist=["tht", "u"])


def run_python_control(sc: Scenario, sys_: control.InterconnectedSystem) -> np.ndarray:
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    t = np.arange(sc.n_samples) * sc.sample_time
    r = sc.reference.evaluate(t)
    thm_ref = r[0] + r[2] / d.w2
    uc_ff = (r[2] + r[4] / d.w2 + d.B * (r[1] + r[3] / d.w2)) / d.A
    resp = control.input_output_response(sys_, t, [r[0], thm_ref, uc_ff], t_eval=t)
    return np.asarray(resp.outputs[0])


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    quick = "--quick" in sys.argv
    sc = Scenario()
    simulate(sc)  # compile / load the cache outside the timing
    batch_metrics([sc] * 4)
    ours = median_time(lambda: simulate(sc), 50 if quick else 500)
    pc_sys = python_control_loop(sc)
    pc = median_time(lambda: run_python_control(sc, pc_sys), 1 if quick else 3)
    # friction off: the python-control solver no longer fights the friction term
    ideal = sc.ideal()
    pc_ideal_sys = python_control_loop(ideal)
    ours_ideal = median_time(lambda: simulate(ideal), 50 if quick else 500)
    pc_ideal = median_time(lambda: run_python_control(ideal, pc_ideal_sys), 1 if quick else 3)
    # both loops, friction off and perfect sensors: how far apart are they?
    gap = float(np.max(np.abs(simulate(ideal).theta_t - run_python_control(ideal, pc_ideal_sys))))

    n_batch = 2000 if quick else 20000
    sweep = [sc.replace(**{"plant.tip_mass": m}) for m in np.linspace(0.01, 0.12, n_batch)]
    same = [sc] * n_batch
    t_sweep = median_time(lambda: batch_metrics(sweep), 3)
    t_same = median_time(lambda: batch_metrics(same), 3)
    n_full = n_batch // 10
    t_full = median_time(lambda: simulate_batch(sweep[:n_full]), 3)
    print(json.dumps({
        "single_run_ms": round(ours * 1e3, 4),
        "python_control_run_ms": round(pc * 1e3, 1),
        "speedup_vs_python_control": round(pc / ours, 1),
        "single_run_ms_no_friction": round(ours_ideal * 1e3, 4),
        "python_control_run_ms_no_friction": round(pc_ideal * 1e3, 1),
        "speedup_vs_python_control_no_friction": round(pc_ideal / ours_ideal, 1),
        "python_control_vs_ours_max_tip_gap_rad": gap,
        "batch_metrics_runs_per_s_tip_mass_sweep": round(n_batch / t_sweep),
        "batch_metrics_runs_per_s_default": round(n_batch / t_same),
        "simulate_batch_runs_per_s_with_signals": round(n_full / t_full),
        "batch_size": n_batch,
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }, indent=2))


if __name__ == "__main__":
    main()
