"""Pydantic request/response models, generated from the core's dataclasses so that defaults,
ranges, units and descriptions have one source (flexarm_core field metadata)."""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from flexarm_core import (
    MAP_MAX_PER_AXIS,
    MAP_METRICS,
    MAX_DISTURBANCES,
    SIGNALS,
    ControllerParams,
    Disturbance,
    Move,
    PlantParams,
    Scenario,
    SensorParams,
)

_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _model_from(cls: type, name: str) -> type[BaseModel]:
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata
        sub = f.default_factory  # a nested section (controller.adaptive): its own model
        if sub is not dataclasses.MISSING and dataclasses.is_dataclass(sub):
            model = _model_from(sub, name + f.name.title())
            fields[f.name] = (model, Field(default_factory=model))
            continue
        desc = meta.get("doc", "")
        if meta.get("unit"):
            desc = f"{desc} [{meta['unit']}]"
        if meta.get("choices"):
            typ: Any = Literal[tuple(meta["choices"])]
        elif isinstance(f.default, bool):
            typ = bool
        elif isinstance(f.default, int):
            typ = int
        elif f.default is None:  # an optional number (a disturbance's stop)
            typ = float | None
        else:
            typ = float
        bounds = {k: meta[k] for k in ("gt", "ge", "lt", "le") if meta.get(k) is not None}
        fields[f.name] = (typ, Field(f.default, description=desc, **bounds))
    return create_model(name, __config__=_STRICT, __doc__=(cls.__doc__ or "").split("\n")[0],
                        **fields)


ControllerModel = _model_from(ControllerParams, "Controller")
PlantModel = _model_from(PlantParams, "Plant")
SensorsModel = _model_from(SensorParams, "Sensors")
MoveModel = _model_from(Move, "Move")
DisturbanceModel = _model_from(Disturbance, "Disturbance")


class ReferenceModel(BaseModel):
    """The tip reference: rest-to-rest moves in time order, from 0."""

    model_config = _STRICT
    moves: list[MoveModel] = Field(  # type: ignore[valid-type]
        default_factory=lambda: [MoveModel()], min_length=0, max_length=64,
        description="none: the tip held at 0 (e.g. while loads act)",
    )


_top = {f.name: f for f in dataclasses.fields(Scenario)}


class ScenarioModel(BaseModel):
    """A scenario; every field optional, defaults are the paper's platform."""

    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False,
        json_schema_extra={"examples": [
            {"controller": {"outer_pole": 12, "inner_pole": 110},
             "plant": {"tip_mass": 0.06}, "duration": 3.0},
        ]},
    )
    controller: ControllerModel = Field(default_factory=ControllerModel)  # type: ignore[valid-type]
    plant: PlantModel = Field(default_factory=PlantModel)  # type: ignore[valid-type]
    sensors: SensorsModel = Field(default_factory=SensorsModel)  # type: ignore[valid-type]
    reference: ReferenceModel = Field(default_factory=ReferenceModel)
    duration: float = Field(3.0, gt=0, le=_top["duration"].metadata["le"],
                            description="simulated time [s]")
    sample_time: float = Field(0.002, ge=_top["sample_time"].metadata["ge"],
                               le=_top["sample_time"].metadata["le"],
                               description="control period Ts [s]")
    disturbances: list[DisturbanceModel] = Field(  # type: ignore[valid-type]
        default_factory=list, max_length=MAX_DISTURBANCES,
        description="loads at the tip or on the hub (SPEC 8)",
    )


class BatchRequest(BaseModel):
    """A sweep: every combination (grid) or element-wise pairs (zip) of the listed values."""

    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False,
        json_schema_extra={"examples": [
            {"base": {}, "sweep": {"plant.tip_mass": [0.03, 0.06, 0.12],
                                   "controller.outer_pole": [8, 12]}, "mode": "grid"},
        ]},
    )
    base: ScenarioModel = Field(default_factory=ScenarioModel)
    sweep: dict[str, list[float | int | bool | str]] = Field(
        ..., description="field path -> values, e.g. {\"plant.tip_mass\": [0.03, 0.06]}",
        max_length=8,
    )
    mode: Literal["grid", "zip"] = "grid"


class BatchCreated(BaseModel):
    id: str
    total: int


class BatchRow(BaseModel):
    params: dict[str, Any]
    metrics: dict[str, Any]


class BatchStatus(BaseModel):
    id: str
    status: Literal["running", "done", "cancelled", "error"]
    done: int
    total: int
    mode: str
    sweep: dict[str, list[Any]]
    detail: str | None = None
    results: list[BatchRow] | None = None


class Preset(BaseModel):
    name: str
    title: str
    description: str
    scenario: dict[str, Any]


class Presets(BaseModel):
    presets: list[Preset]


class Health(BaseModel):
    status: Literal["starting", "ok", "failed"] = Field(
        description="starting: the simulation kernels are compiling (the API answers 503); ok: ready")
    detail: str | None = Field(None, description="what the server is doing, while not ok")
    startup_seconds: float | None = Field(None, description="how long the kernels took to be ready [s]")
    version: str
    viewer: dict[str, Any]
    jobs: int
    streams: int
    requests: int = Field(0, description="simulations in flight (running or waiting their turn)")
    answers_bytes: int = Field(0, description="result bytes held by answers being sent")


def to_scenario(model: BaseModel) -> Scenario:
    """Validated pydantic body -> core Scenario (cross-field checks happen here). Only the
    fields the client set go through the core's checks again: the rest are the core's own
    defaults (the models' defaults are those, `_model_from`), and re-checking all ~35 fields
    cost more than a short run's simulation."""
    return Scenario.from_dict(model.model_dump(exclude_unset=True))


class MapAxisModel(BaseModel):
    """One axis of a pole map: a numeric scenario field swept evenly from start to stop."""

    model_config = _STRICT
    path: str = Field(..., max_length=100, description="scenario field, e.g. controller.outer_pole")
    start: float = Field(..., description="first value (the field's unit)")
    stop: float = Field(..., description="last value, >= start")
    num: int = Field(..., ge=1, le=MAP_MAX_PER_AXIS, description="number of values")


class MapRequest(BaseModel):
    """A pole map: metrics of every (x, y) cell, each cell the base with both fields set."""

    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False,
        json_schema_extra={"examples": [
            {"base": {}, "x": {"path": "controller.outer_pole", "start": 2, "stop": 40, "num": 60},
             "y": {"path": "controller.inner_pole", "start": 20, "stop": 800, "num": 60},
             "metrics": ["max_abs_error"]},
        ]},
    )
    base: ScenarioModel = Field(default_factory=ScenarioModel)
    x: MapAxisModel
    y: MapAxisModel
    metrics: list[str] = Field(default_factory=list, max_length=len(MAP_METRICS),
                               description=f"metric names, from {', '.join(MAP_METRICS)}")


class MapResponse(BaseModel):
    """Row index = y, column index = x; null where a metric is undefined for that cell."""

    x: list[float]
    y: list[float]
    metrics: dict[str, list[list[float | None]]]
    stable: list[list[bool]]
    spectral_radius: list[list[float | None]]


class MetricInfo(BaseModel):
    name: str
    unit: str
    definition: str


class MetricCatalogue(BaseModel):
    metrics: list[MetricInfo]
    model_deflection_limit: float = Field(..., description="bound of model_valid on "
                                          "|theta_m - theta_t| [rad]")


class LoopMarginsModel(BaseModel):
    """Margins of one open loop (SPEC 7 names); null where a margin does not exist."""

    phase_margin_deg: float | None = Field(None, description="smallest over the gain crossovers [deg]")
    crossover_rad_s: float | None = Field(None, description="gain crossover of that margin [rad/s]")
    gain_margin_upper: float | None = Field(None, description="gain factor up to instability [-]")
    gain_margin_lower: float | None = Field(None, description="gain factor (< 1) down to instability [-]")
    delay_margin_s: float | None = Field(None, description="extra loop delay that destabilises [s]")
    min_return_difference: float | None = Field(None, description="min |1 + L| [-]")
    stable: bool
    gain_crossovers: list[float]
    phase_crossovers: list[float]


class BodeModel(BaseModel):
    omega: list[float] = Field(..., description="[rad/s]")
    mag_db: list[float | None] = Field(..., description="20 log10 |L| [dB]; null at an axis pole")
    phase_deg: list[float | None] = Field(..., description="-180 deg convention [deg]")


class NyquistModel(BaseModel):
    omega: list[float] = Field(..., description="[rad/s]")
    re: list[float]
    im: list[float]


class AnalysisMargins(BaseModel):
    actuator: LoopMarginsModel
    design_view: dict[str, LoopMarginsModel]
    design_view_note: str


class AnalysisResponse(BaseModel):
    """The real loop's margins (broken at the actuator), poles, Bode, Nyquist, design view."""

    poles: dict[str, Any]
    margins: AnalysisMargins
    bode: dict[str, BodeModel]
    nyquist: dict[str, NyquistModel]
    computation_delay: int
    sample_time: float
    plant: dict[str, Any] = Field(..., description="the true arm's natural frequencies (SPEC 8)")


SimulationAnswer = create_model(
    "SimulationAnswer",
    __doc__="One run: every signal of SPEC 4, one sample per control period (null where a "
            "diverged run has no finite value), and the metrics.",
    **{name: (list[float | None], Field(..., description=f"{name} per sample"))  # type: ignore[call-overload]
       for name in SIGNALS},
    metrics=(dict[str, Any], Field(..., description="metrics of the run (SPEC 4)")),
)
