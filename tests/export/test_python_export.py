"""The pure-Python export: no numpy, the simulator's voltages to 1e-12 V (to the bit, in fact)."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from flexarm_core import Reference, Scenario, export_controller

from .util import SCENARIOS, build_replay, measured, replay_csv, run_replay, simulated, write_export


def load(where: Path, sc: Scenario | dict) -> ModuleType:
    """Import the generated module from a temporary directory, as its own module."""
    write_export(sc, "python", where)
    spec = importlib.util.spec_from_file_location(f"flexarm_controller_{where.name}",
                                                  where / "flexarm_controller.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_imports_nothing_but_math() -> None:
    src = export_controller({}, "python").files["flexarm_controller.py"]
    tree = ast.parse(src)
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported == {"math"}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_step_returns_the_simulators_voltages(name: str, tmp_path: Path) -> None:
    sc, r = simulated(name)
    mod = load(tmp_path, sc)
    ctrl = mod.Controller()
    thm, gam = measured(r)
    u = np.array([ctrl.step(float(a), float(b)) for a, b in zip(thm, gam, strict=True)])
    assert np.max(np.abs(u - r.u)) <= 1e-12
    # a reset starts the same run over
    ctrl.reset()
    assert [ctrl.step(float(a), float(b)) for a, b in zip(thm[:300], gam[:300], strict=True)] \
        == u[:300].tolist()


def test_replay_script_in_a_subprocess(tmp_path: Path) -> None:
    name = "windup_anti_windup"
    _, r = simulated(name)
    d = write_export(SCENARIOS[name], "python", tmp_path)
    u, err, rc = run_replay([sys.executable, "flexarm_replay.py", "1e-12"], replay_csv(r), cwd=d)
    assert rc == 0, err
    assert "max |u - u_csv| = 0 V" in err
    assert np.max(np.abs(u - r.u)) <= 1e-12


def test_python_and_c_agree_to_the_bit(tmp_path: Path) -> None:
    name = "several_moves_zoh_1ms_high_friction"
    _, r = simulated(name)
    d = write_export(SCENARIOS[name], "python", tmp_path / "py")
    u_py, _, _ = run_replay([sys.executable, "flexarm_replay.py"], replay_csv(r), cwd=d)
    dc = write_export(SCENARIOS[name], "c", tmp_path / "c")
    u_c, _, _ = run_replay([str(build_replay(dc, dc / "replay"))], replay_csv(r))
    np.testing.assert_array_equal(u_py, u_c)


def test_reference_is_the_simulators_to_the_bit(tmp_path: Path) -> None:
    """theta_t* and its four derivatives, sample by sample through the last move and beyond
    (where the sample counter has stopped), against the core's reference evaluation."""
    sc = Scenario.from_dict(SCENARIOS["several_moves_zoh_1ms_high_friction"])
    mod = load(tmp_path, sc)
    k_end = mod.K_FREEZE + 50
    ours = np.array([mod.reference(min(k, mod.K_FREEZE)) for k in range(k_end)]).T
    theirs = sc.reference.evaluate(np.arange(k_end) * sc.sample_time)
    np.testing.assert_array_equal(ours, theirs)
    # and the switching samples are where the normalised time crosses 0 and 1
    for (_, _, start, dur), k0, k1 in zip(mod.MOVES, mod.MOVE_K_START, mod.MOVE_K_DONE, strict=True):
        h = sc.sample_time
        assert (k0 - 1) * h - start <= 0 < (k0 * h - start) / dur
        assert ((k1 - 1) * h - start) / dur < 1.0 <= (k1 * h - start) / dur


def test_float_friendly_reference_is_the_same_law(tmp_path: Path) -> None:
    """The single-precision path (mirror past mid-move) in double: same values to rounding,
    and the mirror identity sigma(s) = 1 - sigma(1 - s) it rests on."""
    sc = Scenario.from_dict({"reference": {"moves": [{"to": 2.0, "start": 3000.0, "duration": 0.8}]},
                             "duration": 1.0})
    mod = load(tmp_path, sc)
    ks = np.arange(mod.MOVE_K_START[0] - 3, mod.MOVE_K_DONE[0] + 3)
    exact = np.array([mod.reference(int(k)) for k in ks])
    mod.ROBUST_REFERENCE = True
    robust = np.array([mod.reference(int(k)) for k in ks])
    # relative to each derivative's peak; at t ~ 3000 s the simulator's own t - start loses
    # ~1e-13 s, which the 4th derivative feels most (the robust path counts from the start)
    peak = np.max(np.abs(exact), axis=0)
    assert np.all(np.max(np.abs(robust - exact), axis=0) / peak < 1e-10)
    s = np.linspace(0, 1, 101)
    ref = Reference.from_dict({"moves": [{"to": 1.0, "start": 0.0, "duration": 1.0}]})
    np.testing.assert_allclose(ref.evaluate(s)[0] + ref.evaluate(1 - s)[0], 1.0, atol=1e-14)


def test_runs_without_site_packages(tmp_path: Path) -> None:
    """`python -S` (no site packages, so no numpy) imports and steps it."""
    write_export({}, "python", tmp_path)
    no_numpy = subprocess.run([sys.executable, "-S", "-c", "import numpy"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=60)
    assert no_numpy.returncode != 0  # the check below would prove nothing otherwise
    code = ("import flexarm_controller as f; c = f.Controller(); "
            "print(max(abs(c.step(0.0, 0.0)) for _ in range(400)))")
    res = subprocess.run([sys.executable, "-S", "-c", code], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert float(res.stdout) > 0.01  # the feedforward of the move that starts at 0.5 s
