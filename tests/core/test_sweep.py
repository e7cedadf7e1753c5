"""sweep_metrics: packed arrays built directly, every cell equal to simulate's metrics."""

import numpy as np
import pytest

from flexarm_core import Scenario, ScenarioError, batch_metrics, simulate, sweep_metrics


def test_a_pole_grid_equals_simulate_cell_by_cell():
    base = Scenario().replace(**{"sensors.torque_noise": 0.002})
    A, P = np.meshgrid(np.linspace(6.0, 30.0, 4), np.linspace(80.0, 700.0, 3))
    res = sweep_metrics(base, {"controller.outer_pole": A.ravel(),
                               "controller.inner_pole": P.ravel()})
    assert len(res) == 12
    for i, (a, p) in enumerate(zip(A.ravel(), P.ravel(), strict=True)):
        ref = simulate(base.replace(**{"controller.outer_pole": float(a),
                                       "controller.inner_pole": float(p)})).metrics
        assert res.row(i) == ref
        assert res.stable[i] == ref["stable"]
        assert res.values["rms_error"][i] == ref["rms_error"]
    assert res.stable.any() and not res.stable.all()  # p = 700 is past the edge


def test_mixed_fields_and_a_slow_path_field_equal_batch_metrics():
    base = Scenario()
    cols = {"controller.discretization": ["zoh", "foh", "euler"],
            "controller.anti_windup": [True, False, True],
            "plant.tip_mass": [0.02, 0.05, 0.1],
            "sensors.seed": [1, 2, 3],
            "duration": [1.0, 2.0, 1.5]}
    res = sweep_metrics(base, cols)
    scs = [base.replace(**{k: v[i] for k, v in cols.items()}) for i in range(3)]
    assert res.rows() == batch_metrics(scs)


@pytest.mark.parametrize("path,values", [("controller.inner_pole", [100.0, -1.0]),
                                         ("plant.tip_mass", [0.03, float("nan")]),
                                         ("controller.discretization", ["tustin", "matched"]),
                                         ("controller.computation_delay", [0, 2])])
def test_bad_values_name_their_field(path, values):
    with pytest.raises(ScenarioError) as e:
        sweep_metrics(Scenario(), {path: values})
    assert e.value.field == path


def test_unequal_columns_are_refused():
    with pytest.raises(ScenarioError) as e:
        sweep_metrics(Scenario(), {"plant.tip_mass": [0.1, 0.2], "controller.outer_pole": [3.0]})
    assert e.value.field == "columns"


def test_a_modal_base_sweeps_plant_fields_through_its_own_matrices():
    # with beam mass the plant's modal matrices depend on the tip mass: each cell rebuilds them
    base = Scenario().replace(**{"plant.beam_mass": 0.05, "plant.modes": 2, "duration": 1.5})
    cols = {"plant.tip_mass": [0.02, 0.06], "controller.inner_pole": [100.0, 130.0],
            "plant.damping_ratio": [0.0, 0.02]}
    res = sweep_metrics(base, cols)
    scs = [base.replace(**{k: v[i] for k, v in cols.items()}) for i in range(2)]
    assert res.rows() == batch_metrics(scs)
    assert res.rows()[0] != res.rows()[1]


def test_a_sweep_over_a_modal_arm_equals_its_scenarios_run_one_by_one():
    # the modal plant's matrices depend on every plant field: such cells go through replace()
    from flexarm_core import Scenario, batch_metrics, sweep_metrics

    base = Scenario().replace(**{"plant.beam_mass": 0.0095, "plant.modes": 3,
                                 "plant.damping_ratio": 0.01})
    cols = {"controller.outer_pole": [8.0, 12.0, 16.0], "plant.beam_mass": [0.005, 0.0095, 0.01]}
    grid = sweep_metrics(base, cols)
    ref = batch_metrics([base.replace(**{k: v[i] for k, v in cols.items()}) for i in range(3)])
    assert grid.rows() == ref
    assert len({r["rms_error"] for r in ref}) == 3  # the beam mass really changed the runs
