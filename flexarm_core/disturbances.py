"""Loads on the arm (SPEC 8): torques at the tip or on the hub, and impulses at the tip."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .fields import ScenarioError, check_field, check_number, spec

__all__ = ["DISTURBANCE_KINDS", "MAX_DISTURBANCES", "Disturbance", "disturbances_array",
           "disturbances_from_list"]

MAX_DISTURBANCES = 16
DISTURBANCE_KINDS = ("tip_torque", "hub_torque", "tip_impulse")
# codes of the compiled loop (column 0 of `disturbances_array`)
TIP_TORQUE, HUB_TORQUE, TIP_IMPULSE = range(3)


@dataclass(frozen=True)
class Disturbance:
    """One load.

    Parameters
    ----------
    kind : str
        ``tip_torque``: a torque about the hub axis applied at the tip (a force value / L normal
        to the beam) [N m]; ``hub_torque``: a load torque on the gear output shaft [N m];
        ``tip_impulse``: an angular impulse about the hub axis at the tip [N m s], an
        instantaneous jump of the generalised velocities through the mass matrix.
    start : float
        When it begins [s].
    stop : float or None
        When a torque ends [s] (None: it lasts to the end of the run); an impulse has none.
    value : float
        Torque [N m] or impulse [N m s], positive in the +theta direction.
    """

    kind: str = spec("tip_torque", doc="tip_torque | hub_torque | tip_impulse",
                     choices=DISTURBANCE_KINDS)
    start: float = spec(1.0, unit="s", doc="start time", ge=0, le=3600)
    stop: float | None = spec(None, unit="s", doc="end time of a torque (null: to the end)", ge=0,
                              le=3600)
    value: float = spec(0.01, unit="N m or N m s", doc="torque [N m] or impulse [N m s]",
                        ge=-100, le=100)

    def __post_init__(self) -> None:
        if self.stop is not None and self.stop <= self.start:
            raise ScenarioError("stop", f"must be after start ({self.start:g} s), got {self.stop:g}")
        if self.kind == "tip_impulse" and self.stop is not None:
            raise ScenarioError("stop", "an impulse is instantaneous: give no stop")

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "start": self.start, "value": self.value}
        if self.kind != "tip_impulse":
            out["stop"] = self.stop
        return out


_FIELDS = {f.name: f for f in dataclasses.fields(Disturbance)}


def _one(data: Any, path: str) -> Disturbance:
    if not isinstance(data, dict):
        raise ScenarioError(path, f"must be an object, got {type(data).__name__}")
    for key in data:
        if key not in _FIELDS:
            raise ScenarioError(f"{path}.{key}", f"unknown field (known: {', '.join(_FIELDS)})")
    if "kind" not in data:
        raise ScenarioError(f"{path}.kind", f"required, one of {list(DISTURBANCE_KINDS)}")
    kw: dict[str, Any] = {}
    for name, value in data.items():
        if name == "stop" and value is None:
            kw[name] = None
        elif name == "stop":
            kw[name] = check_number(f"{path}.stop", value, _FIELDS["stop"].metadata)
        else:
            kw[name] = check_field(_FIELDS[name], value, f"{path}.{name}")
    try:
        return Disturbance(**kw)
    except ScenarioError as e:  # name the element's field
        raise ScenarioError(f"{path}.{e.field}", e.message) from None


def disturbances_from_list(data: Any, path: str = "disturbances") -> tuple[Disturbance, ...]:
    """Validate a JSON list of disturbances (field paths like ``disturbances.0.value``)."""
    if data is None:
        return ()
    if not isinstance(data, list):
        raise ScenarioError(path, f"must be a list, got {type(data).__name__}")
    if len(data) > MAX_DISTURBANCES:
        raise ScenarioError(path, f"at most {MAX_DISTURBANCES} disturbances, got {len(data)}")
    return tuple(_one(d, f"{path}.{i}") for i, d in enumerate(data))


def disturbances_array(items: tuple[Disturbance, ...]) -> np.ndarray:
    """(n, 4) array [kind code, start, stop (inf: never), value], the compiled loop's format."""
    out = np.empty((len(items), 4))
    for i, d in enumerate(items):
        out[i] = (DISTURBANCE_KINDS.index(d.kind), d.start,
                  math.inf if d.stop is None else d.stop, d.value)
    return out
