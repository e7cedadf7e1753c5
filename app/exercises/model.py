"""What an exercise is, as frozen dataclasses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from flexarm_core import Scenario

OPS = ("<=", ">=", "==")


@dataclass(frozen=True)
class Criterion:
    """One pass condition on a metric of the run.

    Parameters
    ----------
    metric : str
        A metric name of the simulation result (``overshoot`` [%], ``peak_voltage`` [V], ...).
    op : str
        ``<=``, ``>=`` or ``==``.
    value : float or bool
        The target, in the metric's unit (booleans for ``stable``, ``diverged``).
    """

    metric: str
    op: str
    value: float | bool

    def holds(self, actual: Any) -> bool:
        """Whether a metric value meets the criterion; a missing value (None: e.g. a run that
        never settles) never does."""
        if actual is None:
            return False
        if isinstance(self.value, bool) or isinstance(actual, bool):
            return self.op == "==" and bool(actual) is bool(self.value) \
                and isinstance(actual, bool) and isinstance(self.value, bool)
        a, v = float(actual), float(self.value)
        if self.op == "<=":
            return a <= v
        if self.op == ">=":
            return a >= v
        return a == v

    def to_dict(self) -> dict[str, Any]:
        return {"metric": self.metric, "op": self.op, "value": self.value}


@dataclass(frozen=True)
class Exercise:
    """A worksheet: goal, base scenario, the free fields and the criteria.

    Parameters
    ----------
    id : str
        Stable identifier (lowercase letters, digits, ``_``, ``-``; at most 64).
    title : str
        One line.
    goal : str
        What the student is asked to do (plain text, shown as text).
    base : Scenario
        Where the student starts; every field outside `free` must stay as here.
    free : tuple of str
        Scenario field paths the student may change (``controller.outer_pole``, ...).
    criteria : tuple of Criterion
        All must hold for a pass.
    source : str
        The file it came from (``builtin:<name>`` for the shipped ones).
    """

    id: str
    title: str
    goal: str
    base: Scenario
    free: tuple[str, ...]
    criteria: tuple[Criterion, ...]
    source: str

    def to_dict(self) -> dict[str, Any]:
        """The form of SPEC 11 (`GET /api/v1/exercises`)."""
        return {"id": self.id, "title": self.title, "goal": self.goal,
                "base": self.base.to_dict(), "free": list(self.free),
                "criteria": [c.to_dict() for c in self.criteria]}
