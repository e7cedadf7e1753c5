"""Bodies reach the core with only the fields the client set (app/schemas.to_scenario): the
scenario is the same as from the full validated body, defaults included."""

from typing import Any

import pytest

from app.presets import presets
from app.schemas import ScenarioModel, to_scenario
from flexarm_core import Scenario

BODIES: list[dict[str, Any]] = [
    {}, {"reference": {}}, {"reference": {"moves": []}}, {"reference": {"moves": [{}]}},
    {"controller": {"adaptive": {}}}, {"controller": {"outer_pole": 13, "anti_windup": True}},
    {"controller": {"adaptive": {"enabled": True, "blend": 0.0}}, "plant": {"tip_mass": 0.09}},
    {"disturbances": [{"kind": "tip_torque", "start": 1, "value": 0.01}]},
    {"plant": {"beam_mass": 0.05, "modes": 3, "damping_ratio": 0.01}, "duration": 1.5},
    {"sensors": {"torque_noise": 0.0005, "seed": 7}, "sample_time": 0.001},
]


@pytest.mark.parametrize("body", BODIES + [p["scenario"] for p in presets()])
def test_only_the_set_fields_are_checked_again_and_the_scenario_is_the_same(body):
    model = ScenarioModel.model_validate(body)
    full = Scenario.from_dict(model.model_dump())
    assert to_scenario(model) == full
