"""Speed of the core simulator against the same loop built the python-control way.

Prints one JSON object: median single-run times, their ratio, batch throughput (a sweep of the
poles against one of the tip mass), the cost of one design, and peak memory, all measured in
this process on this machine (ratios are what to compare across machines; the load average is
printed beside them, CPU-time figures are less inflated by other processes than wall ones).
Usage: python benchmarks/bench_core.py [--quick]
"""

from __future__ import annotations

import gc
import json
import os
import resource
import statistics
import sys
import time

import control
import numpy as np
from numba import njit

from flexarm_core import (
    ControllerParams,
    PlantParams,
    Scenario,
    batch_metrics,
    design_gpi,
    simulate,
    simulate_batch,
    sweep_metrics,
)
from flexarm_core import kernel as K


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


def cpu_time(fn, repeat: int) -> float:
    """Median CPU seconds of this process (all threads): what a busy machine does not inflate
    as much as the wall clock."""
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


@njit(cache=True)
def _kernel_designs(n, d):
    acc = 0.0
    for i in range(n):
        K.design_into(12.0 + 1e-7 * i, 110.0 + 1e-6 * i, 211.3, 61.14, 15.15, 0.002, 0, d)
        acc += d[K.D_BI2]
    return acc


def design_figures(quick: bool) -> dict[str, float]:
    """One new design (gains + both discrete controllers): through design_gpi (a cache miss
    each time), inside the kernel, and python-control's c2d as before."""
    pl = PlantParams()
    n = 2000 if quick else 20000
    design_gpi(pl, ControllerParams(outer_pole=1.0), 0.002).discrete_coefficients()
    # ControllerParams() itself is the caller's cost, not the design's: build them first
    cps = [ControllerParams(outer_pole=5.0 + 1e-6 * i, inner_pole=90.0 + 1e-5 * i)
           for i in range(2 * n)]
    c0 = time.process_time()
    designs = [design_gpi(pl, cp, 0.002) for cp in cps[:n]]
    cpu_gc = (time.process_time() - c0) / n
    # the same on new poles after gc.freeze(), as the server does once started (app/main.py):
    # the cyclic collector then no longer walks numba's and numpy's start-up objects, which
    # otherwise costs more per design than the design itself
    gc.freeze()
    c0 = time.process_time()
    designs = [design_gpi(pl, cp, 0.002) for cp in cps[n:]]
    cpu = (time.process_time() - c0) / n
    gc.unfreeze()
    c0 = time.process_time()
    for d_ in designs:
        d_.discrete_coefficients()
    arrays = (time.process_time() - c0) / n
    d = np.empty(K.N_DESIGN)
    _kernel_designs(10, d)
    m = 200_000
    c0 = time.process_time()
    _kernel_designs(m, d)
    kernel = (time.process_time() - c0) / m
    d0 = design_gpi(pl, ControllerParams(), 0.002)
    t0 = time.process_time()
    reps = 20 if quick else 200
    for _ in range(reps):
        control.c2d(d0.outer, 0.002, "tustin")
        control.c2d(d0.inner, 0.002, "tustin")
    pc = (time.process_time() - t0) / reps
    return {"design_us_cpu": round(cpu * 1e6, 2),
            "design_us_cpu_gc_not_frozen": round(cpu_gc * 1e6, 2),
            "design_coefficient_arrays_us_cpu": round(arrays * 1e6, 2),
            "design_in_kernel_us_cpu": round(kernel * 1e6, 4),
            "python_control_c2d_design_us_cpu": round(pc * 1e6, 1),
            "design_speedup_vs_c2d": round(pc / cpu, 1)}


def pole_sweep_figures(sc: Scenario, n: int) -> dict[str, float]:
    """batch_metrics over n distinct (a, p) pairs around the paper's design against a sweep of
    the true tip mass (same physics, so the same cost unless designs cost something), and a
    wide pole range (faster inner poles chatter on the encoder: more friction events)."""
    rng = np.random.default_rng(0)
    a = rng.uniform(8.0, 16.0, n)
    p = rng.uniform(80.0, 140.0, n)
    t0 = time.perf_counter()
    scs = [sc.replace(**{"controller.outer_pole": float(x), "controller.inner_pole": float(y)})
           for x, y in zip(a, p, strict=True)]
    build = (time.perf_counter() - t0) / n
    tm = [sc.replace(**{"plant.tip_mass": float(m)}) for m in np.linspace(0.01, 0.12, n)]
    batch_metrics(scs[:8])
    t_ap = median_time(lambda: batch_metrics(scs), 3)
    t_tm = median_time(lambda: batch_metrics(tm), 3)
    cols = {"controller.outer_pole": a, "controller.inner_pole": p}
    t_sw = median_time(lambda: sweep_metrics(sc, cols), 3)
    c_ap = cpu_time(lambda: batch_metrics(scs), 1)
    wide = [sc.replace(**{"controller.outer_pole": float(x), "controller.inner_pole": float(y)})
            for x, y in zip(rng.uniform(5.0, 30.0, n), rng.uniform(60.0, 400.0, n), strict=True)]
    t_wide = median_time(lambda: batch_metrics(wide), 3)
    return {"batch_metrics_runs_per_s_pole_sweep": round(n / t_ap),
            "batch_metrics_runs_per_s_tip_mass_sweep": round(n / t_tm),
            "pole_vs_tip_mass_sweep_ratio": round(t_tm / t_ap, 2),
            "sweep_metrics_runs_per_s_pole_sweep": round(n / t_sw),
            "pole_sweep_cpu_us_per_run": round(c_ap / n * 1e6, 1),
            # what the CPU cost means on this machine's cores when nothing else runs
            "pole_sweep_runs_per_s_idle_cores_from_cpu": round(os.cpu_count() / (c_ap / n)),
            "batch_metrics_runs_per_s_pole_sweep_wide_5_30_60_400": round(n / t_wide),
            "scenario_replace_us_per_cell": round(build * 1e6, 1),
            "pole_sweep_size": n}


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
    poles = pole_sweep_figures(sc, 2000)
    designs = design_figures(quick)
    print(json.dumps({
        **poles,
        **designs,
        "load_average_1min": round(os.getloadavg()[0], 1),
        "cores": os.cpu_count(),
        "single_run_ms": round(ours * 1e3, 4),
        "python_control_run_ms": round(pc * 1e3, 1),
        "speedup_vs_python_control": round(pc / ours, 1),
        "single_run_ms_no_friction": round(ours_ideal * 1e3, 4),
        "python_control_run_ms_no_friction": round(pc_ideal * 1e3, 1),
        "speedup_vs_python_control_no_friction": round(pc_ideal / ours_ideal, 1),
        "python_control_vs_ours_max_tip_gap_rad": gap,
        "batch_metrics_runs_per_s_tip_mass_sweep_large": round(n_batch / t_sweep),
        "batch_metrics_runs_per_s_default": round(n_batch / t_same),
        "simulate_batch_runs_per_s_with_signals": round(n_full / t_full),
        "batch_size": n_batch,
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }, indent=2))


if __name__ == "__main__":
    main()
