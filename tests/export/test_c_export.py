"""The C99 export: compiles clean under strict flags, depends on nothing, and returns the
simulator's voltages for the measured signals of simulated runs, sample for sample."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexarm_core import Scenario, design_gpi, export_controller

from .util import (
    SCENARIOS,
    STRICT,
    build_replay,
    gcc,
    replay_csv,
    run_replay,
    simulated,
    write_export,
)

# The float build's bounds, stated in the README: the largest |u_float - u_simulator| [V] over
# the runs of util.SCENARIOS replayed open loop (the worst case: on the rig the loop corrects the
# drift). 5 mV is about one step of a 12-bit DAC over +-10 V; a wound-up integrator (saturated
# most of the run without anti-windup) holds states far larger than the voltage, and float
# keeps fewer of their digits: 50 mV there.
FLOAT_BOUND = 0.005
FLOAT_BOUND_WINDUP = 0.05
WINDUP = {"windup_off"}


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path, Path]]:
    """Per scenario: the export's directory, its double build and its float build."""
    out = {}
    for name, sc in SCENARIOS.items():
        d = write_export(sc, "c", tmp_path_factory.mktemp(name))
        out[name] = (d, build_replay(d, d / "replay_double"),
                     build_replay(d, d / "replay_float", "-DFLEXARM_REAL=float"))
    return out


def test_controller_compiles_clean_alone_in_double_and_float(tmp_path: Path) -> None:
    d = write_export({}, "c", tmp_path)
    for flags in ([], ["-DFLEXARM_REAL=float", "-Wdouble-promotion", "-Wfloat-conversion",
                       "-Wconversion"]):
        obj = tmp_path / "c.o"
        res = subprocess.run([gcc(), *STRICT, *flags, "-c", str(d / "flexarm_controller.c"),
                              "-o", str(obj)], capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        assert res.stderr == ""
        # no symbol from outside: no libm call, no malloc, no stdio
        nm = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, timeout=60)
        assert nm.returncode == 0 and nm.stdout.strip() == "", nm.stdout
    # the header on its own is valid C99 and declares exactly the contract
    (tmp_path / "only_header.c").write_text(
        '#include "flexarm_controller.h"\n'
        "double (*step)(flexarm_ctrl *, double, double) = flexarm_step;\n"
        "void (*init)(flexarm_ctrl *) = flexarm_init;\n")
    res = subprocess.run([gcc(), *STRICT, "-c", str(tmp_path / "only_header.c"), "-I", str(d),
                          "-o", str(tmp_path / "h.o")], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_sources_use_math_h_only_and_no_heap(tmp_path: Path) -> None:
    files = export_controller({}, "c").files
    for name in ("flexarm_controller.c", "flexarm_controller.h"):
        text = files[name]
        includes = re.findall(r'#include\s+([<"][^>"]+[>"])', text)
        assert set(includes) <= {"<math.h>", '"flexarm_controller.h"', "<stddef.h>", "<stdint.h>"}
        assert not re.search(r"\b(malloc|calloc|realloc|free|printf)\s*\(", text)
    h = files["flexarm_controller.h"]
    assert "} flexarm_ctrl;" in h and "typedef struct {" in h
    assert "void flexarm_init(flexarm_ctrl *c);" in h
    assert "double flexarm_step(flexarm_ctrl *c, double theta_m_measured, double gamma_measured);" in h


def test_coefficients_are_written_at_full_precision_with_the_papers_equations() -> None:
    sc = Scenario()
    ex = export_controller(sc, "c")
    c_src = ex.files["flexarm_controller.c"]
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    bo, ao, bi, ai = d.discrete_coefficients()

    def const(name: str) -> float:
        m = re.search(rf"static const real {name} = \(real\)([-+0-9.eE]+);", c_src)
        assert m, name
        return float(m.group(1))

    # each literal reads back as the very double the simulator uses
    assert [const("fa_bo0"), const("fa_bo1"), const("fa_ao1")] == [bo[0], bo[1], ao[1]]
    assert [const(f"fa_bi{i}") for i in range(3)] == list(bi)
    assert [const("fa_ai1"), const("fa_ai2")] == [ai[1], ai[2]]
    assert const("fa_w2") == d.w2 and const("fa_ts") == 0.002
    assert const("fa_A") == sc.plant.motor_constant / (sc.plant.gear_ratio * sc.plant.motor_inertia)
    # the paper's (29)-(32) in the comments, with its numbers
    for eq in ("(13)", "(20)", "(22)/(29)", "(26)/(32)", "(28)/(31)"):
        assert eq in c_src
    assert "gamma_1 = 1.04416" in c_src and "gamma_0 = -27.8233" in c_src
    assert "alpha_3 = 424.847" in c_src and "1/w2 = 0.004732" in c_src
    h = ex.files["flexarm_controller.h"]
    assert ex.constants.digest in h and "EVERY Ts = 0.002 s" in h
    assert "#define FLEXARM_SAMPLE_TIME 0.002" in h and "#define FLEXARM_SAMPLE_TIME_US 2000UL" in h


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_double_build_returns_the_simulators_voltages(name: str, builds: dict) -> None:
    _, r = simulated(name)
    double = builds[name][1]
    u, err, rc = run_replay([str(double), "1e-9"], replay_csv(r))
    assert rc == 0, err  # the harness's own check against the CSV's u
    assert u.shape == r.u.shape
    assert np.max(np.abs(u - r.u)) <= 1e-9


def test_float_build_stays_within_the_stated_bound(builds: dict) -> None:
    worst = {}
    for name in SCENARIOS:
        _, r = simulated(name)
        u, err, _ = run_replay([str(builds[name][2])], replay_csv(r))
        assert u.shape == r.u.shape, err
        worst[name] = float(np.max(np.abs(u - r.u)))
    print("float build, max |u_float - u_sim| [V]:", worst)
    assert max(v for k, v in worst.items() if k not in WINDUP) <= FLOAT_BOUND, worst
    assert max(worst.values()) <= FLOAT_BOUND_WINDUP, worst
    # it is a float build: single precision shows, far above double rounding
    assert max(worst.values()) > 1e-6


def test_float_friendly_reference_path_agrees_in_double(tmp_path: Path) -> None:
    """The float build's reference arithmetic (sigma(s) = 1 - sigma(1 - s) past mid-move,
    time from the integer sample count), compiled in double, is the same controller."""
    name = "several_moves_zoh_1ms_high_friction"
    _, r = simulated(name)
    d = write_export(SCENARIOS[name], "c", tmp_path)
    exe = build_replay(d, d / "robust", "-DFLEXARM_ROBUST_REFERENCE=1")
    u, err, rc = run_replay([str(exe)], replay_csv(r))
    assert rc == 0, err
    diff = np.max(np.abs(u - r.u))
    assert 0.0 < diff <= 1e-9  # other rounding, same law


def test_a_non_finite_sensor_value_latches_zero_volts(tmp_path: Path) -> None:
    _, r = simulated("paper")
    d = write_export({}, "c", tmp_path)
    exe = build_replay(d, d / "replay")
    lines = replay_csv(r).splitlines()
    k_bad = 400  # mid-move, the voltage is far from 0 there
    assert abs(r.u[k_bad + 5]) > 0.1
    cols = lines[1 + k_bad].split(",")
    lines[1 + k_bad] = ",".join(["", cols[1], cols[2]])  # an empty cell: NaN
    u, _, _ = run_replay([str(exe)], "\n".join(lines) + "\n")
    np.testing.assert_array_equal(u[:k_bad], r.u[:k_bad])
    assert np.all(u[k_bad:] == 0.0)


def test_the_replayed_runs_cover_every_feature() -> None:
    """The equality above is only as good as the runs: each feature must really occur."""
    runs = {name: simulated(name) for name in SCENARIOS}

    def some(pred) -> bool:  # type: ignore[no-untyped-def]
        return any(pred(sc, r) for sc, r in runs.values())

    assert some(lambda sc, r: sc.plant.coulomb_friction > 0)
    assert some(lambda sc, r: sc.sensors.torque_noise > 0)
    assert some(lambda sc, r: sc.sensors.encoder_resolution > 0)
    assert some(lambda sc, r: len(sc.reference.moves) >= 3)
    for aw in (False, True):
        for delay in (0, 1):
            assert some(lambda sc, r, aw=aw, delay=delay: sc.controller.anti_windup == aw
                        and sc.controller.computation_delay == delay
                        and r.metrics["saturated_fraction"] > 0.01), (aw, delay)
    assert {sc.controller.discretization for sc, _ in runs.values()} == {
        "tustin", "zoh", "foh", "backward_diff", "euler"}
    assert {sc.sample_time for sc, _ in runs.values()} >= {0.001, 0.002, 0.004, 0.005}
