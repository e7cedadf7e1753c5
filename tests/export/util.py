"""Shared by the export tests: the simulated runs they replay, and building the generated C."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flexarm_core import Scenario, SimulationResult, export_controller, simulate

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

_WINDUP = {"reference": {"moves": [{"to": 3.0, "start": 0.2, "duration": 0.3}]}}

# Runs whose measured signals are replayed through the exported controllers: every feature of
# the controller and every disturbance of what it sees, each at least once.
SCENARIOS: dict[str, dict[str, Any]] = {
    # the paper's platform: Coulomb friction 0.02 N m, 7e-5 rad encoder
    "paper": {},
    "gauge_noise_heavy_tip": {"plant": {"tip_mass": 0.06},
                              "sensors": {"torque_noise": 0.002, "seed": 11}},
    # 3 rad in 0.3 s: saturated most of the run, the integrator winds up (errors of tens of rad)
    "windup_off": _WINDUP,
    "windup_anti_windup": {**_WINDUP, "controller": {"anti_windup": True}},
    "several_moves_zoh_1ms_high_friction": {
        "controller": {"discretization": "zoh", "outer_pole": 15, "inner_pole": 150},
        "plant": {"coulomb_friction": 0.05},
        "reference": {"moves": [{"to": 1.0, "start": 0.2, "duration": 0.5},
                                {"to": -0.5, "start": 1.0, "duration": 0.8},
                                {"to": 0.25, "start": 2.0, "duration": 0.4}]},
        "sample_time": 0.001, "duration": 3.0},
    "foh_noise_coarse_encoder_5ms": {
        "controller": {"discretization": "foh", "outer_pole": 8, "inner_pole": 60},
        "sensors": {"encoder_resolution": 1e-3, "torque_noise": 5e-4, "seed": 3},
        "reference": {"moves": [{"to": -0.8, "start": 0.3, "duration": 1.2}]},
        "sample_time": 0.005, "duration": 3.0},
    "backward_diff_saturating_aw": {
        "controller": {"discretization": "backward_diff", "anti_windup": True},
        "reference": {"moves": [{"to": 2.0, "start": 0.1, "duration": 0.25},
                                {"to": 0.0, "start": 1.5, "duration": 0.25}]},
        "duration": 3.0},
    # computation delay: u_k applied over [t_k+1, t_k+2)
    "delay_paper": {"controller": {"computation_delay": 1}},
    "delay_noise_windup_anti_windup": {
        **_WINDUP, "controller": {"computation_delay": 1, "anti_windup": True},
        "sensors": {"torque_noise": 0.001, "seed": 2}},
    "delay_saturating_no_anti_windup_tustin_4ms": {
        "controller": {"computation_delay": 1, "outer_pole": 10, "inner_pole": 70},
        "reference": {"moves": [{"to": 2.5, "start": 0.1, "duration": 0.4},
                                {"to": 1.0, "start": 1.0, "duration": 0.3}]},
        "sample_time": 0.004, "duration": 3.0},
    # the truer arm of SPEC 8 (beam mass, three modes, damping) with loads, and a reference
    # with no move (a hold at 0): the controller sees it all only through its two sensors
    "modal_beam_loads": {
        "controller": {"outer_pole": 8, "inner_pole": 40},
        "plant": {"beam_mass": 0.01, "modes": 2, "damping_ratio": 0.02},
        "disturbances": [{"kind": "tip_torque", "start": 1.8, "stop": 2.2, "value": 0.02},
                         {"kind": "tip_impulse", "start": 2.5, "value": 0.002}],
        "duration": 3.0},
    "hold_no_move_hub_load": {
        "reference": {"moves": []},
        "disturbances": [{"kind": "hub_torque", "start": 0.3, "stop": 0.9, "value": 0.05}],
        "sensors": {"torque_noise": 0.001, "seed": 4}, "duration": 1.5},
    # as many moves as a scenario may hold (64): the tables and their wrapping
    "max_moves": {
        "reference": {"moves": [{"to": 0.05 * (-1) ** i, "start": 0.05 + 0.05 * i, "duration": 0.045}
                                for i in range(64)]},
        "controller": {"anti_windup": True}, "duration": 3.5, "sample_time": 0.001},
    "euler_perfect_sensors_no_friction": {
        "controller": {"discretization": "euler", "inner_pole": 80},
        "plant": {"coulomb_friction": 0.0, "tip_mass": 0.02},
        "sensors": {"encoder_resolution": 0.0},
        "reference": {"moves": [{"to": 0.5, "start": 0.0, "duration": 0.7}]},
        "duration": 1.5},
}


def gcc() -> str:
    path = shutil.which("gcc")
    if path is None:
        pytest.fail("gcc is not installed (the C export is checked by compiling it)")
    return path


def measured(r: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """What the simulated controller saw: the run's theta_m_meas and gamma_meas."""
    return np.asarray(r.theta_m_meas), np.asarray(r.gamma_meas)


def replay_csv(r: SimulationResult) -> str:
    """A CSV of the run for the replay programs: measured signals and the simulator's u."""
    thm, gam = measured(r)
    rows = "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(thm, gam, r.u, strict=True))
    return "theta_m_meas,gamma_meas,u\n" + rows


def write_export(sc: Scenario | dict[str, Any], lang: str, where: Path) -> Path:
    where.mkdir(parents=True, exist_ok=True)
    for name, text in export_controller(sc, lang).files.items():
        (where / name).write_text(text)
    return where


def build_replay(src: Path, out: Path, *flags: str) -> Path:
    """Compile the export's replay harness with the controller, strict flags, -O2."""
    cmd = [gcc(), *STRICT, "-O2", *flags, str(src / "flexarm_controller.c"),
           str(src / "flexarm_replay.c"), "-lm", "-o", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stderr}"
    return out


def run_replay(cmd: list[str], csv_text: str, cwd: Path | None = None) -> tuple[np.ndarray, str, int]:
    res = subprocess.run(cmd, input=csv_text, capture_output=True, text=True, timeout=300, cwd=cwd)
    u = np.array([float(v) for v in res.stdout.split()])
    return u, res.stderr, res.returncode


def simulated(name: str) -> tuple[Scenario, SimulationResult]:
    sc = Scenario.from_dict(SCENARIOS[name])
    r = simulate(sc)
    assert not r.metrics["diverged"], name
    return sc, r
