"""flexarm_core: the single-link flexible arm of Becedas, Feliu and Sira-Ramirez, its two-stage
GPI controller, and a fast sampled-data simulator. Pure numerics, no web code."""

from .analysis import (
    Margins,
    beam_shape,
    bode,
    estimate_omega0,
    free_oscillation,
    ideal_closed_loops,
    ideal_poles,
    loop_analysis,
    margins,
    open_loops,
    sampled_closed_loop,
    sampled_poles,
    sampled_poles_fast,
)
from .design import GPIDesign, design_gpi, inner_gains, outer_gains
from .discretize import discretize_inner, discretize_outer
from .fields import ScenarioError
from .params import DISCRETIZATIONS, ControllerParams, PlantParams, SensorParams
from .reference import MAX_MOVES, Move, Reference
from .scenario import MAX_DURATION, MAX_SAMPLES, Scenario, set_path
from .simulator import (
    METRIC_DEFINITIONS,
    METRIC_UNITS,
    METRICS,
    SIGNALS,
    CancelToken,
    SimulationResult,
    WorkBudget,
    batch_metrics,
    closed_loop_matrix,
    simulate,
    simulate_batch,
    simulate_open_loop,
)

__all__ = [
    "DISCRETIZATIONS",
    "MAX_DURATION",
    "MAX_MOVES",
    "MAX_SAMPLES",
    "METRICS",
    "METRIC_DEFINITIONS",
    "METRIC_UNITS",
    "SIGNALS",
    "CancelToken",
    "ControllerParams",
    "GPIDesign",
    "Margins",
    "Move",
    "PlantParams",
    "Reference",
    "Scenario",
    "ScenarioError",
    "SensorParams",
    "SimulationResult",
    "WorkBudget",
    "batch_metrics",
    "beam_shape",
    "bode",
    "closed_loop_matrix",
    "design_gpi",
    "discretize_inner",
    "discretize_outer",
    "estimate_omega0",
    "free_oscillation",
    "ideal_closed_loops",
    "ideal_poles",
    "inner_gains",
    "loop_analysis",
    "margins",
    "open_loops",
    "outer_gains",
    "sampled_closed_loop",
    "sampled_poles",
    "sampled_poles_fast",
    "set_path",
    "simulate",
    "simulate_batch",
    "simulate_open_loop",
]

__version__ = "0.1.0"
