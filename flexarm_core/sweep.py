"""Sweeps without a Scenario per cell: the packed parameter arrays are built directly.

`Scenario.replace` validates and rebuilds dataclasses (tens of microseconds a cell); a sweep of
numeric fields only needs the base's parameter vector tiled and one column written per swept
field. Every value is still validated with the field's own rule (the same error naming the
path), and every cell equals `simulate(base.replace(**cell)).metrics`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernel as _kernel
from .discretize import METHOD_CODES
from .fields import ScenarioError, check_field
from .params import ControllerParams, PlantParams, SensorParams
from .scenario import Scenario
from .simulator import (
    METRICS,
    CancelToken,
    WorkBudget,
    _run_packed,
    metrics_dict,
    needs_modal,
    pack,
    pack_plant,
)

K: Any = _kernel

__all__ = ["SWEEP_SLOTS", "SweepResult", "sweep_metrics"]

#: field paths a sweep writes straight into the kernel's parameter vector
SWEEP_SLOTS: dict[str, int] = {
    "controller.outer_pole": K.P_OUTER_POLE,
    "controller.inner_pole": K.P_INNER_POLE,
    "controller.design_tip_mass": K.P_DESIGN_M,
    "controller.discretization": K.P_METHOD,
    "controller.anti_windup": K.P_ANTI_WINDUP,
    "controller.computation_delay": K.P_DELAY,
    "plant.tip_mass": K.P_M,
    "plant.coulomb_friction": K.P_GC,
    "plant.stiffness": K.P_C,
    "plant.length": K.P_L,
    "plant.motor_inertia": K.P_J,
    "plant.viscous_friction": K.P_NU,
    "plant.motor_constant": K.P_KMOT,
    "plant.gear_ratio": K.P_N,
    "plant.voltage_limit": K.P_UMAX,
    "sensors.encoder_resolution": K.P_ENC_RES,
    "sensors.torque_noise": K.P_NOISE_STD,
    "sensors.seed": K.P_SEED,
}
_FIELDS = {f"{sec}.{f.name}": f for sec, cls in
           (("controller", ControllerParams), ("plant", PlantParams), ("sensors", SensorParams))
           for f in dataclasses.fields(cls)}
# the modal plant's fields (SPEC 8) shape its matrices, so they go through Scenario.replace
assert set(SWEEP_SLOTS) <= set(_FIELDS)


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Metrics of a sweep's runs as arrays, one entry per run.

    Attributes
    ----------
    values : dict of str to ndarray
        Each of METRICS as floats (NaN where undefined; ``model_valid`` 1.0 / 0.0).
    stable, diverged : ndarray of bool
    spectral_radius : ndarray
        NaN-free except when the closed-loop matrix was not finite (then inf).
    aborted : list of (str or None)
    """

    values: dict[str, np.ndarray]
    stable: np.ndarray
    spectral_radius: np.ndarray
    diverged: np.ndarray
    aborted: list[str | None]
    _met: np.ndarray
    _srad: np.ndarray

    def __len__(self) -> int:
        return self.stable.size

    def row(self, i: int) -> dict[str, Any]:
        """Run i's metrics as `batch_metrics` gives them (the same dict)."""
        return metrics_dict(self._met[i], float(self._srad[i]))

    def rows(self) -> list[dict[str, Any]]:
        return [self.row(i) for i in range(len(self))]


def sweep_metrics(
    base: Scenario,
    columns: Mapping[str, Sequence[Any] | np.ndarray],
    *,
    budget: WorkBudget | None = None,
    cancel: CancelToken | None = None,
) -> SweepResult:
    """Metrics of runs that differ from `base` in the given fields, zipped: run i sets
    ``columns[path][i]`` for every path (build a grid with ``np.meshgrid(...).ravel()``).

    Paths in `SWEEP_SLOTS` (the controller, sensor and one-mode plant fields) go straight into
    the parameter arrays; others (``duration``, ``sample_time``, ``reference.*``, the modal
    plant's fields, and any plant field when the base runs the modal plant, whose matrices
    depend on it) through `Scenario.replace` per run.

    Raises
    ------
    ScenarioError
        Naming ``<path>`` for a value its field refuses, or ``columns`` for unequal lengths.
    """
    if not columns:
        raise ScenarioError("columns", "needs at least one field path with values")
    lengths = {len(v) for v in columns.values()}
    if len(lengths) != 1:
        raise ScenarioError("columns", "every field needs the same number of values")
    R = lengths.pop()
    if R == 0:
        raise ScenarioError("columns", "needs at least one value")
    # a modal plant's matrices depend on every plant field: on a modal arm (or when a modal
    # field is swept) plant fields go through Scenario.replace, the others still straight in
    modal = needs_modal(base) or any(k.startswith("plant.") and k not in SWEEP_SLOTS
                                     for k in columns)
    fast = {k: v for k, v in columns.items()
            if k in SWEEP_SLOTS and not (modal and k.startswith("plant."))}
    slow = {k: v for k, v in columns.items() if k not in fast}
    if slow:
        scs = [base.replace(**{k: v[i] for k, v in slow.items()}) for i in range(R)]
        packs = [pack(sc, budget) for sc in scs]
        P = np.stack([pk[0] for pk in packs])
        nm = max(pk[1].shape[0] for pk in packs)
        MV = np.zeros((R, nm, 4))
        NMV = np.empty(R, dtype=np.int64)
        for i, pk in enumerate(packs):
            MV[i, : pk[1].shape[0]] = pk[1]
            NMV[i] = pk[1].shape[0]
        NS = np.array([sc.n_samples for sc in scs], dtype=np.int64)
        plants = [pack_plant(sc) for sc in scs]
    else:
        P0, mv0 = pack(base, budget)
        P = np.tile(P0, (R, 1))
        MV = np.broadcast_to(mv0, (R, *mv0.shape)).copy()
        NMV = np.full(R, mv0.shape[0], dtype=np.int64)
        NS = np.full(R, base.n_samples, dtype=np.int64)
        plants = [pack_plant(base)] * R
    for path, vals in fast.items():
        P[:, SWEEP_SLOTS[path]] = _column(path, vals)
    _, MET, SRAD, _ = _run_packed(P, MV, NMV, NS, False, cancel, plants)
    values = {name: MET[:, i].copy() for i, name in enumerate(METRICS)}
    aborted = [metrics_dict(MET[i], float(SRAD[i]))["aborted"] if MET[i, K.M_ABORT] else None
               for i in range(R)]
    return SweepResult(values=values, stable=SRAD < 1.0, spectral_radius=SRAD,
                       diverged=MET[:, K.M_DIVERGED] != 0.0, aborted=aborted, _met=MET,
                       _srad=SRAD)


def _column(path: str, vals: Sequence[Any] | np.ndarray) -> np.ndarray:
    f = _FIELDS[path]
    if path == "controller.discretization":
        return np.array([METHOD_CODES[check_field(f, v, path)] for v in vals], dtype=float)
    arr = np.asarray(vals)
    if arr.dtype.kind == "f" and not isinstance(f.default, bool | int):
        # numbers: the field's bounds, checked on the whole column at once
        bad = ~np.isfinite(arr)
        meta = f.metadata
        for key, op in (("gt", np.less_equal), ("ge", np.less), ("lt", np.greater_equal),
                        ("le", np.greater)):
            if meta.get(key) is not None:
                bad |= op(arr, meta[key])
        if bad.any():
            check_field(f, float(arr[np.argmax(bad)]), path)  # raises, naming the path
        return arr.astype(float)
    return np.array([float(check_field(f, v.item() if isinstance(v, np.generic) else v, path))
                     for v in vals])
