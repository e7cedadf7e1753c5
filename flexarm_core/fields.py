"""Field metadata shared by every parameter dataclass: units, bounds and descriptions.

One source of truth: `Scenario.from_dict` validates with it, and the web layer builds its
schemas (ranges, defaults, descriptions, units) from it, so the two cannot drift.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


class ScenarioError(ValueError):
    """A scenario value is invalid.

    Parameters
    ----------
    field : str
        Dotted path of the offending field, e.g. ``plant.tip_mass``.
    message : str
        What is wrong with it.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def spec(
    default: Any,
    *,
    unit: str = "",
    doc: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field carrying its unit, bounds and description."""
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices}
    return dataclasses.field(default=default, metadata=meta)


def bounds_text(meta: Any) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if meta.get(key) is not None:
            parts.append(f"{sym} {meta[key]:g}")
    return " and ".join(parts)


def check_number(path: str, value: Any, meta: Any, *, integer: bool = False) -> float | int:
    """Validate one numeric value against its field's bounds; return it as float or int."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if integer else "a number"
        raise ScenarioError(path, f"must be {kind}, got {type(value).__name__} {value!r}")
    if integer and not (isinstance(value, int) or float(value).is_integer()):
        raise ScenarioError(path, f"must be an integer, got {value!r}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        raise ScenarioError(path, "out of range: an integer too large for a float") from None
    if not finite:
        raise ScenarioError(path, f"must be finite, got {value!r}")
    ok = True
    if meta.get("gt") is not None and not value > meta["gt"]:
        ok = False
    if meta.get("ge") is not None and not value >= meta["ge"]:
        ok = False
    if meta.get("lt") is not None and not value < meta["lt"]:
        ok = False
    if meta.get("le") is not None and not value <= meta["le"]:
        ok = False
    if not ok:
        raise ScenarioError(path, f"must be {bounds_text(meta)}, got {value!r}")
    return int(value) if integer else float(value)


def build(cls: type, data: Any, path: str) -> Any:
    """Build a flat parameter dataclass from a mapping, validating every field."""
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise ScenarioError(path, f"must be an object, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            raise ScenarioError(f"{path}.{key}", f"unknown field (known: {', '.join(fields)})")
    return cls(**{name: _build_or_check(fields[name], value, f"{path}.{name}")
                  for name, value in data.items()})


def _build_or_check(f: dataclasses.Field[Any], value: Any, path: str) -> Any:
    """A nested parameter dataclass (e.g. controller.adaptive) is built like its parent."""
    sub: Any = f.default_factory
    if isinstance(sub, type) and dataclasses.is_dataclass(sub):
        return build(sub, value, path)
    return check_field(f, value, path)


def check_field(f: dataclasses.Field[Any], value: Any, path: str) -> Any:
    """Validate one value for a `spec` field: a choice, a flag, an integer or a number."""
    if f.metadata.get("choices"):
        if not isinstance(value, str) or value not in f.metadata["choices"]:
            raise ScenarioError(path, f"must be one of {list(f.metadata['choices'])}, got {value!r}")
        return value
    if isinstance(f.default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(path, f"must be true or false, got {value!r}")
        return value
    return check_number(path, value, f.metadata, integer=isinstance(f.default, int))
