"""flexarm_core: the single-link flexible arm of Becedas, Feliu and Sira-Ramirez, its two-stage
GPI controller, and a fast sampled-data simulator. Pure numerics, no web code."""

from .analysis import (
    DESIGN_LOOPS,
    DESIGN_VIEW_NOTE,
    ClosedLoopPoles,
    LoopAnalysis,
    beam_shape,
    design_loops,
    design_margins,
    estimate_omega0,
    free_oscillation,
    ideal_closed_loops,
    ideal_poles,
    loop_analysis,
    loops_of_design,
    open_loops,
    sampled_closed_loop,
    sampled_plant,
    sampled_poles,
    sampled_poles_fast,
)
from .design import GPIDesign, design_gpi, inner_gains, outer_gains
from .fields import ScenarioError
from .frequency import Bode, LoopMargins, Nyquist, RationalLoop
from .params import DISCRETIZATIONS, ControllerParams, PlantParams, SensorParams
from .reference import MAX_MOVES, Move, Reference
from .robustness import ActuatorLoop, actuator_loop, actuator_margins, computation_delay
from .scenario import MAX_DURATION, MAX_SAMPLES, Scenario, set_path
from .simulator import (
    METRIC_UNITS,
    METRICS,
    SIGNALS,
    SimulationResult,
    batch_metrics,
    simulate,
    simulate_batch,
    simulate_open_loop,
)

__all__ = [
    "DESIGN_LOOPS",
    "DESIGN_VIEW_NOTE",
    "DISCRETIZATIONS",
    "MAX_DURATION",
    "MAX_MOVES",
    "MAX_SAMPLES",
    "METRICS",
    "METRIC_UNITS",
    "SIGNALS",
    "ActuatorLoop",
    "Bode",
    "ClosedLoopPoles",
    "ControllerParams",
    "GPIDesign",
    "LoopAnalysis",
    "LoopMargins",
    "Move",
    "Nyquist",
    "PlantParams",
    "RationalLoop",
    "Reference",
    "Scenario",
    "ScenarioError",
    "SensorParams",
    "SimulationResult",
    "actuator_loop",
    "actuator_margins",
    "batch_metrics",
    "beam_shape",
    "computation_delay",
    "design_gpi",
    "design_loops",
    "design_margins",
    "estimate_omega0",
    "free_oscillation",
    "ideal_closed_loops",
    "ideal_poles",
    "inner_gains",
    "loop_analysis",
    "loops_of_design",
    "open_loops",
    "outer_gains",
    "sampled_closed_loop",
    "sampled_plant",
    "sampled_poles",
    "sampled_poles_fast",
    "set_path",
    "simulate",
    "simulate_batch",
    "simulate_open_loop",
]

__version__ = "0.1.0"
