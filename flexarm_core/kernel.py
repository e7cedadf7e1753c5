"""The compiled sampled-data loop, one import for its callers.

Split by concern: `kernel_slots` (the named layout of every flat array: P_*, D_*, X_*, S_*,
M_*, W_*, T_*), `kernel_reference` (the reference), `kernel_plant` (exact plant propagation with
stick-slip friction), `kernel_control` (closed-form GPI design and one controller step, on top
of `discretize`), `kernel_metrics` (metrics of a run) and `kernel_loop` (`run_one`, `run_batch`,
the closed-loop matrix). Everything is numba-compiled and works on plain floats and arrays;
`simulator.py` packs a `Scenario` into them.
"""

from __future__ import annotations

from .kernel_control import design_from_params, design_into, gpi_output, gpi_update, hub_reference
from .kernel_loop import loop_matrices, noise_sequence, run_batch, run_one, sampled_loop_matrix
from .kernel_metrics import SETTLE_AFTER_MOVE_BAND, SETTLING_BAND, compute_metrics, metrics_move
from .kernel_plant import plant_matrices, step_plant
from .kernel_reference import _SIGMA, reference_array, reference_at
from .kernel_slots import *  # noqa: F403  (the slot names are the kernel's vocabulary)

__all__ = [
    "SETTLE_AFTER_MOVE_BAND",
    "SETTLING_BAND",
    "_SIGMA",
    "compute_metrics",
    "design_from_params",
    "design_into",
    "gpi_output",
    "gpi_update",
    "hub_reference",
    "loop_matrices",
    "metrics_move",
    "noise_sequence",
    "plant_matrices",
    "reference_array",
    "reference_at",
    "run_batch",
    "run_one",
    "sampled_loop_matrix",
    "step_plant",
]
