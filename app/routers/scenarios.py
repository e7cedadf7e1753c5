"""Presets and the field catalogue (defaults, bounds, units) the dashboard builds its controls from."""

from __future__ import annotations

import dataclasses
from typing import Any

from fastapi import APIRouter

from flexarm_core import ControllerParams, Move, PlantParams, Scenario, SensorParams

from ..presets import presets
from ..schemas import Presets

router = APIRouter(prefix="/api/v1", tags=["scenarios"])


@router.get("/presets", response_model=Presets)
async def get_presets() -> dict[str, Any]:
    """Named scenarios, each a lesson of the paper, with a one-line description."""
    return {"presets": presets()}


def _catalogue() -> list[dict[str, Any]]:
    out = []
    sections: list[tuple[str, type]] = [("controller", ControllerParams), ("plant", PlantParams),
                                        ("sensors", SensorParams), ("reference.moves.0", Move)]
    for prefix, cls in sections:
        for f in dataclasses.fields(cls):
            sub: Any = f.default_factory  # a nested section (controller.adaptive): its fields
            if isinstance(sub, type) and dataclasses.is_dataclass(sub):
                sections.append((f"{prefix}.{f.name}", sub))
                continue
            out.append({"path": f"{prefix}.{f.name}", "default": f.default,
                        **{k: f.metadata.get(k) for k in ("unit", "doc", "gt", "ge", "lt", "le",
                                                           "choices")}})
    for f in dataclasses.fields(Scenario):
        if f.metadata:
            out.append({"path": f.name, "default": f.default,
                        **{k: f.metadata.get(k) for k in ("unit", "doc", "gt", "ge", "lt", "le",
                                                           "choices")}})
    return out


_CATALOGUE = _catalogue()


@router.get("/fields")
async def get_fields() -> dict[str, Any]:
    """Every scenario field: path, default, unit, description and validation bounds."""
    return {"fields": _CATALOGUE}
