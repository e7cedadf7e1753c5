"""pole_map: cells are ordinary scenarios run through batch_metrics, equal to simulate."""

import numpy as np
import pytest

from flexarm_core import MapAxis, Scenario, ScenarioError, map_scenarios, pole_map, simulate


def test_cells_equal_simulate_and_rows_are_y():
    base = Scenario().replace(duration=1.5)
    x = MapAxis("controller.outer_pole", 5.0, 25.0, 3)
    y = MapAxis("plant.tip_mass", 0.02, 0.08, 2)
    m = pole_map(base, x, y, ["max_abs_error", "settling_time"])
    assert m.metrics["max_abs_error"].shape == (2, 3) == m.stable.shape
    for i, mass in enumerate(y.values):
        for j, a in enumerate(x.values):
            sim = simulate(base.replace(**{"controller.outer_pole": a, "plant.tip_mass": mass}))
            assert m.metrics["max_abs_error"][i, j] == sim.metrics["max_abs_error"]
            st = sim.metrics["settling_time"]
            assert (np.isnan(m.metrics["settling_time"][i, j]) if st is None
                    else m.metrics["settling_time"][i, j] == st)
            assert m.stable[i, j] == sim.metrics["stable"]
            assert m.spectral_radius[i, j] == sim.metrics["spectral_radius"]


def test_cells_are_the_validated_scenarios():
    x = MapAxis("controller.outer_pole", 2.0, 40.0, 7)
    y = MapAxis("duration", 1.0, 2.0, 2)
    cells = map_scenarios(Scenario(), x, y)
    assert cells[8] == Scenario().replace(**{"controller.outer_pole": x.values[1], "duration": 2.0})


@pytest.mark.parametrize(("x", "field"), [
    (MapAxis("controller.nope", 1.0, 2.0, 3), "x.path"),
    (MapAxis("controller.anti_windup", 0.0, 1.0, 2), "x.path"),
    (MapAxis("controller.outer_pole", 1.0, 2.0, 0), "x.num"),
    (MapAxis("controller.outer_pole", 3.0, 2.0, 3), "x.start"),
    (MapAxis("controller.outer_pole", 1.0, 1e6, 3), "x.stop"),
])
def test_bad_axes_name_their_field(x, field):
    with pytest.raises(ScenarioError) as e:
        pole_map(Scenario(), x, MapAxis("controller.inner_pole", 50.0, 60.0, 2))
    assert e.value.field == field


def test_unknown_metric_is_named_by_index():
    with pytest.raises(ScenarioError) as e:
        pole_map(Scenario(), MapAxis("controller.outer_pole", 5.0, 6.0, 2),
                 MapAxis("controller.inner_pole", 50.0, 60.0, 2), ["rms_error", "joy"])
    assert e.value.field == "metrics.1"
