"""A scenario: controller, true plant, sensors, reference and timing, with strict validation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from .disturbances import Disturbance, disturbances_from_list
from .fields import ScenarioError, check_field, check_number, spec
from .params import ControllerParams, PlantParams, SensorParams
from .reference import Reference

MAX_DURATION = 600.0  # [s] hard ceiling of the library; the server sets a lower one
MAX_SAMPLES = 1_000_001

_TOP_META = {
    "duration": {"unit": "s", "doc": "simulated time", "gt": 0, "le": MAX_DURATION},
    "sample_time": {"unit": "s", "doc": "control period Ts", "ge": 1e-5, "le": 0.1},
}
_SECTIONS = {"controller": ControllerParams, "plant": PlantParams, "sensors": SensorParams}


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs.

    Parameters
    ----------
    controller : ControllerParams
        The GPI design (poles, assumed tip mass, discretisation).
    plant : PlantParams
        The true arm.
    sensors : SensorParams
        Encoder quantisation and gauge noise.
    reference : Reference
        The tip reference theta_t*(t).
    duration : float
        Simulated time [s]; samples at t = 0, Ts, ..., duration.
    sample_time : float
        Control period Ts [s].
    disturbances : tuple of Disturbance
        Loads at the tip or on the hub (SPEC 8), at most 16.
    """

    controller: ControllerParams = field(default_factory=ControllerParams)
    plant: PlantParams = field(default_factory=PlantParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    reference: Reference = field(default_factory=Reference)
    duration: float = spec(3.0, unit="s", doc="simulated time", gt=0, le=MAX_DURATION)
    sample_time: float = spec(0.002, unit="s", doc="control period Ts", ge=1e-5, le=0.1)
    disturbances: tuple[Disturbance, ...] = ()

    def __post_init__(self) -> None:
        n = self.n_samples
        if n > MAX_SAMPLES:
            raise ScenarioError(
                "duration", f"gives {n} samples at this sample_time; at most {MAX_SAMPLES}"
            )

    @property
    def n_samples(self) -> int:
        """Samples at t = 0, Ts, ..., duration."""
        return int(math.floor(self.duration / self.sample_time + 1e-9)) + 1

    @classmethod
    def from_dict(cls, data: Any) -> Scenario:
        """Build and validate a scenario; every field optional.

        Raises
        ------
        ScenarioError
            (a ValueError) naming the field path, e.g. ``plant.tip_mass``.
        """
        from .fields import build

        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ScenarioError("scenario", f"must be an object, got {type(data).__name__}")
        known = {*(_SECTIONS), "reference", "disturbances", *(_TOP_META)}
        for key in data:
            if key not in known:
                raise ScenarioError(key, f"unknown field (known: {', '.join(sorted(known))})")
        kwargs: dict[str, Any] = {
            name: build(klass, data.get(name), name) for name, klass in _SECTIONS.items()
        }
        kwargs["reference"] = Reference.from_dict(data.get("reference"))
        kwargs["disturbances"] = disturbances_from_list(data.get("disturbances"))
        for name, meta in _TOP_META.items():
            if name in data:
                kwargs[name] = check_number(name, data[name], meta)
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {name: dataclasses.asdict(getattr(self, name)) for name in _SECTIONS}
        out["reference"] = self.reference.to_dict()
        out["duration"] = self.duration
        out["sample_time"] = self.sample_time
        out["disturbances"] = [d.to_dict() for d in self.disturbances]
        return out

    def replace(self, **changes: Any) -> Scenario:
        """A copy with dotted-path changes, e.g. ``replace(**{"plant.tip_mass": 0.06})``,
        validated like ``from_dict``."""
        fast: dict[str, Any] = {}
        slow: dict[str, Any] = {}
        for path, value in changes.items():
            (fast if _field_of(path) is not None else slow)[path] = value
        sc = self
        if slow:  # list elements and whole sections: through the dict form
            d = self.to_dict()
            for path, value in slow.items():
                set_path(d, path, value)
            sc = Scenario.from_dict(d)
        # plain fields: validate just that field (sweeps build thousands of scenarios)
        sections: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for path, value in fast.items():
            f = _field_of(path)
            assert f is not None
            checked = check_field(f, value, path)
            if "." in path:
                sec, name = path.split(".")
                sections.setdefault(sec, {})[name] = checked
            else:
                top[path] = checked
        new = {sec: dataclasses.replace(getattr(sc, sec), **kw) for sec, kw in sections.items()}
        return dataclasses.replace(sc, **new, **top) if new or top else sc

    def ideal(self) -> Scenario:
        """The same run with no Coulomb friction and perfect sensors (the paper's simulation)."""
        return self.replace(
            **{"plant.coulomb_friction": 0.0, "sensors.encoder_resolution": 0.0,
               "sensors.torque_noise": 0.0}
        )


def _field_of(path: str) -> dataclasses.Field[Any] | None:
    parts = path.split(".")
    if len(parts) == 1 and parts[0] in _TOP_META:
        return {f.name: f for f in dataclasses.fields(Scenario)}[parts[0]]
    if len(parts) == 2 and parts[0] in _SECTIONS:
        f = {f.name: f for f in dataclasses.fields(_SECTIONS[parts[0]])}.get(parts[1])
        # a nested section (controller.adaptive) goes through the dict form
        return None if f is None or f.default_factory is not dataclasses.MISSING else f
    return None


def set_path(d: dict[str, Any], path: str, value: Any) -> None:
    """Set a dotted path (``plant.tip_mass``, ``reference.moves.0.to``) in a scenario dict."""
    parts = path.split(".")
    cur: Any = d
    for i, part in enumerate(parts[:-1]):
        if isinstance(cur, list):
            if not part.isdigit() or int(part) >= len(cur):
                raise ScenarioError(".".join(parts[: i + 1]), "no such list element")
            cur = cur[int(part)]
        elif isinstance(cur, dict) and isinstance(cur.get(part), dict | list):
            cur = cur[part]
        else:
            raise ScenarioError(".".join(parts[: i + 1]), "unknown field")
    last = parts[-1]
    if isinstance(cur, list):
        if not last.isdigit() or int(last) >= len(cur):
            raise ScenarioError(path, "no such list element")
        cur[int(last)] = value
    elif isinstance(cur, dict) and last in cur:
        cur[last] = value
    else:
        raise ScenarioError(path, "unknown field")
