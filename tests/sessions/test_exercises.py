"""Exercise files: the built-ins are passable and their base scenarios are not; malformed
files are reported with their path and the field at fault while the others load."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.exercises import Criterion, check, load_catalog, locked_changes
from flexarm_core import simulate

CATALOG = load_catalog()

# a design that passes each built-in (the lesson's answer), changing only free fields
PASSING = {
    "paper_figures": {"controller.outer_pole": 12.0},  # the paper's a = 12, p = 110
    "heavy_payload": {"controller.design_tip_mass": 0.09},  # design for the true payload
    "noise_budget": {"controller.inner_pole": 60.0},  # a slower inner loop filters the gauges
    "friction_no_compensation": {"controller.inner_pole": 110.0},  # integral action, fast enough
    "windup": {"controller.anti_windup": True},
}


def grade(ex_id: str, changes: dict[str, object]) -> tuple[bool, list[dict[str, object]]]:
    ex = CATALOG.exercises[ex_id]
    sc = ex.base.replace(**changes)
    assert locked_changes(ex, sc) == []
    checks = check(ex.criteria, simulate(sc).metrics)
    return all(c["passed"] for c in checks), checks


def test_builtins_load_without_problems() -> None:
    assert CATALOG.problems == ()
    assert list(CATALOG.exercises) == list(PASSING)
    for ex in CATALOG.exercises.values():
        d = ex.to_dict()
        assert set(d) == {"id", "title", "goal", "base", "free", "criteria"}
        assert d["criteria"] and all(set(c) == {"metric", "op", "value"} for c in d["criteria"])
        assert ex.source.startswith("builtin:")


@pytest.mark.parametrize("ex_id", list(PASSING))
def test_builtin_is_passable_and_base_fails(ex_id: str) -> None:
    ok, checks = grade(ex_id, PASSING[ex_id])
    assert ok, checks
    base_ok, base_checks = grade(ex_id, {})
    assert not base_ok, f"{ex_id}: the base scenario already passes: {base_checks}"


def test_builtin_numbers_are_the_lessons() -> None:
    # heavy payload: 90 g on a 30 g design overshoots ~19 %; designing for 90 g removes it
    _, base = grade("heavy_payload", {})
    over = {c["metric"]: c["value"] for c in base}["overshoot"]
    assert 15.0 < over < 25.0
    # noise budget: the paper's poles put > 6 V of gauge noise on the motor (budget 2.5 V)
    _, base = grade("noise_budget", {})
    assert {c["metric"]: c["value"] for c in base}["peak_voltage"] > 6.0
    # windup: without anti-windup the tip swings past the target by several radians
    _, base = grade("windup", {})
    assert {c["metric"]: c["value"] for c in base}["overshoot"] > 100.0
    # the paper's Figs. 5-8 band is narrow: a = 10 misses the error bound, a = 16 the voltage
    assert not grade("paper_figures", {"controller.outer_pole": 10.0})[0]
    assert not grade("paper_figures", {"controller.outer_pole": 16.0})[0]


GOOD = """
id = "my_ex"
title = "Mine"
goal = "Do it."
free = ["controller.outer_pole"]
[base]
plant.tip_mass = 0.05
[[criteria]]
metric = "overshoot"
op = "<="
value = 1
"""

BAD = {
    "syntax.toml": ("id = 'x\n", "toml"),
    "metric.toml": (GOOD.replace('metric = "overshoot"', 'metric = "overshot"'), "criteria[0].metric"),
    "base.toml": (GOOD.replace("plant.tip_mass = 0.05", "plant.tip_mass = -1.0"), "base.plant.tip_mass"),
    "free.toml": (GOOD.replace('free = ["controller.outer_pole"]',
                               'free = ["controller.outer_pole", "plant.nope"]'), "free[1]"),
    "title.toml": (GOOD.replace('title = "Mine"\n', ""), "title"),
    "op.toml": (GOOD.replace('op = "<="', 'op = "<"'), "criteria[0].op"),
    "extra.toml": ('points = 3\n' + GOOD, "points"),
    "crit_extra.toml": (GOOD + 'weight = 2\n', "criteria[0].weight"),
    "idfmt.toml": (GOOD.replace('id = "my_ex"', 'id = "My Ex!"'), "id"),
    "value.toml": (GOOD.replace("value = 1", 'value = "one"'), "criteria[0].value"),
}


def test_malformed_files_are_reported_and_the_others_load(tmp_path: Path) -> None:
    (tmp_path / "good.toml").write_text(GOOD)
    for name, (text, _) in BAD.items():
        (tmp_path / name).write_text(text)
    # same id as a good one in the same directory: the second is refused, naming `id`
    (tmp_path / "zz_dup.toml").write_text(GOOD)
    # the instructor's file with a built-in's id replaces that built-in
    (tmp_path / "paper.toml").write_text(GOOD.replace('id = "my_ex"', 'id = "paper_figures"'))
    cat = load_catalog([tmp_path])
    assert cat.exercises["my_ex"].base.plant.tip_mass == 0.05
    assert cat.exercises["paper_figures"].source == str(tmp_path / "paper.toml")
    assert cat.exercises["paper_figures"].title == "Mine"
    assert "windup" in cat.exercises  # the other built-ins are untouched
    got = {Path(p.path).name: p.field for p in cat.problems}
    want = {name: field for name, (_, field) in BAD.items()} | {"zz_dup.toml": "id"}
    assert got == want
    for p in cat.problems:
        assert p.message and Path(p.path).parent == tmp_path


def test_missing_directory_is_a_problem_not_a_crash(tmp_path: Path) -> None:
    cat = load_catalog([tmp_path / "nope"])
    assert [p.field for p in cat.problems] == ["exercises_dir"]
    assert len(cat.exercises) == len(PASSING)


def test_criterion_semantics() -> None:
    assert Criterion("overshoot", "<=", 5.0).holds(5.0)
    assert not Criterion("overshoot", "<=", 5.0).holds(5.0000001)
    assert Criterion("settling_time", ">=", 1.0).holds(1.0)
    assert not Criterion("settling_time", "<=", 2.0).holds(None)  # never settled: fails
    assert Criterion("stable", "==", True).holds(True)
    assert not Criterion("stable", "==", True).holds(False)
    assert not Criterion("saturated_fraction", "==", 0.0).holds(False)  # a bool is not a number


def test_locked_changes_cover_every_leaf_and_the_moves_list() -> None:
    ex = CATALOG.exercises["windup"]
    d = ex.base.to_dict()
    d["reference"]["moves"].append({"to": 0.0, "start": 2.0, "duration": 0.5})
    from flexarm_core import Scenario

    changed = locked_changes(ex, Scenario.from_dict(d))
    assert changed[0][0] == "reference.moves" and changed[0][1:] == (1, 2)
    changed = locked_changes(ex, ex.base.replace(**{"sensors.seed": 3, "controller.outer_pole": 30.0}))
    assert [c[0] for c in changed] == ["sensors.seed"]  # outer_pole is free
