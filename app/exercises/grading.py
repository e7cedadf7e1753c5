"""Grading on the server: locked fields left as the exercise set them, criteria on metrics."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from flexarm_core import Scenario

from .model import Criterion, Exercise


class LockedFieldError(ValueError):
    """A field outside the exercise's `free` list differs from the exercise's base."""

    def __init__(self, field: str, base: Any, got: Any) -> None:
        self.field = field
        self.message = (f"locked by this exercise (only its free fields may change): must stay "
                        f"{base!r}, got {got!r}")
        super().__init__(f"{field}: {self.message}")


def leaves(d: Any, prefix: str = "") -> dict[str, Any]:
    """{dotted path: value} of every leaf of a scenario dict; a list's length is a leaf too
    (``reference.moves`` -> 2), so adding or removing a move is a change of that field."""
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(leaves(v, f"{prefix}{k}."))
    elif isinstance(d, list):
        out[prefix[:-1]] = len(d)
        for i, v in enumerate(d):
            out.update(leaves(v, f"{prefix}{i}."))
    else:
        out[prefix[:-1]] = d
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, int | float) \
            or not isinstance(b, int | float):
        return bool(a == b)
    # the browser round-trips the base's floats exactly; allow only float noise
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-15)


def locked_changes(exercise: Exercise, scenario: Scenario) -> list[tuple[str, Any, Any]]:
    """(path, base value, submitted value) of every locked field that changed, in path order."""
    base = leaves(exercise.base.to_dict())
    got = leaves(scenario.to_dict())
    free = set(exercise.free)
    out = []
    for path in sorted(set(base) | set(got)):
        if path in free:
            continue
        b, g = base.get(path), got.get(path)
        if not _same(b, g):
            out.append((path, b, g))
    return out


def check(criteria: Iterable[Criterion], metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """One entry per criterion: {metric, value (the run's), passed, op, target}."""
    return [{"metric": c.metric, "value": metrics.get(c.metric), "passed": c.holds(metrics.get(c.metric)),
             "op": c.op, "target": c.value} for c in criteria]
