"""Scenario parsing: defaults, round trip, and errors that name the field."""

import math

import pytest

from flexarm_core import Scenario, ScenarioError

SPEC_EXAMPLE = {
    "controller": {"outer_pole": 12, "inner_pole": 110, "design_tip_mass": 0.03,
                   "discretization": "tustin", "anti_windup": False},
    "plant": {"tip_mass": 0.03, "coulomb_friction": 0.02, "stiffness": 1.585, "length": 0.5,
              "motor_inertia": 6.87e-5, "viscous_friction": 1.041e-3, "motor_constant": 0.21,
              "gear_ratio": 50, "voltage_limit": 10},
    "sensors": {"encoder_resolution": 7e-5, "torque_noise": 0, "seed": 0},
    "reference": {"moves": [{"to": 1.0, "start": 0.5, "duration": 1.0}]},
    "duration": 3.0, "sample_time": 0.002,
}


def test_spec_example_is_the_default():
    assert Scenario.from_dict(SPEC_EXAMPLE) == Scenario() == Scenario.from_dict({})
    assert Scenario().n_samples == 1501


def test_round_trip():
    sc = Scenario().replace(**{"plant.tip_mass": 0.07, "reference.moves.0.to": -0.5,
                               "controller.discretization": "zoh", "sensors.seed": 7})
    assert Scenario.from_dict(sc.to_dict()) == sc


@pytest.mark.parametrize("data,field", [
    ({"plant": {"tip_mass": -0.1}}, "plant.tip_mass"),
    ({"plant": {"tip_mass": 0}}, "plant.tip_mass"),
    ({"plant": {"tip_mass": math.nan}}, "plant.tip_mass"),
    ({"plant": {"stiffness": math.inf}}, "plant.stiffness"),
    ({"plant": {"tip_mass": "heavy"}}, "plant.tip_mass"),
    ({"plant": {"tip_mass": True}}, "plant.tip_mass"),
    ({"plant": {"mass": 1}}, "plant.mass"),
    ({"controller": {"outer_pole": 0}}, "controller.outer_pole"),
    ({"controller": {"inner_pole": -5}}, "controller.inner_pole"),
    ({"controller": {"discretization": "magic"}}, "controller.discretization"),
    ({"controller": {"anti_windup": 1}}, "controller.anti_windup"),
    ({"sensors": {"seed": 1.5}}, "sensors.seed"),
    ({"sensors": {"torque_noise": -1}}, "sensors.torque_noise"),
    ({"duration": 1e6}, "duration"),
    ({"duration": 500, "sample_time": 1e-5}, "duration"),
    ({"sample_time": 0}, "sample_time"),
    ({"plant": []}, "plant"),
    ({"colour": "red"}, "colour"),
])
def test_errors_name_the_field(data, field):
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict(data)
    assert e.value.field == field
    assert str(e.value).startswith(field)


def test_degenerate_physics_is_refused():
    with pytest.raises(ScenarioError, match=r"^plant\.tip_mass"):
        Scenario.from_dict({"plant": {"tip_mass": 5e-324}})


def test_replace_validates_the_changed_field():
    with pytest.raises(ScenarioError, match=r"^plant\.tip_mass"):
        Scenario().replace(**{"plant.tip_mass": -1.0})
    with pytest.raises(ScenarioError, match="unknown field"):
        Scenario().replace(**{"plant.colour": 1.0})
    assert Scenario().replace(**{"duration": 5}).n_samples == 2501


def test_ideal_removes_friction_and_sensor_errors():
    ideal = Scenario().replace(**{"sensors.torque_noise": 0.01}).ideal()
    assert ideal.plant.coulomb_friction == 0.0
    assert ideal.sensors.encoder_resolution == 0.0 and ideal.sensors.torque_noise == 0.0


def test_huge_integers_are_out_of_range_not_a_crash():
    with pytest.raises(ScenarioError) as e:
        Scenario.from_dict({"plant": {"tip_mass": 10**400}})
    assert e.value.field == "plant.tip_mass"
    with pytest.raises(ScenarioError, match=r"^duration"):
        Scenario().replace(duration=10**400)


def test_replace_keeps_the_cross_field_checks():
    with pytest.raises(ScenarioError, match=r"^reference\.moves\.1\.start"):
        Scenario.from_dict({"reference": {"moves": [{"start": 0.0}, {"start": 2.0}]}}).replace(
            **{"reference.moves.1.start": 0.5})
    with pytest.raises(ScenarioError, match=r"^duration"):
        Scenario().replace(sample_time=1e-5, duration=600)
