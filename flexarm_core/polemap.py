"""The pole map (SPEC 7): metrics over a grid of two scenario fields, e.g. (a, p).

Every cell is an ordinary scenario (the base with the two fields set) run through
`batch_metrics`, so each cell holds exactly what `simulate` gives for that scenario.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .fields import ScenarioError, check_field
from .scenario import Scenario, _field_of
from .simulator import METRICS, CancelToken
from .sweep import sweep_metrics

__all__ = [
    "MAP_MAX_CELLS",
    "MAP_MAX_PER_AXIS",
    "MAP_METRICS",
    "MapAxis",
    "PoleMap",
    "check_axis",
    "check_metrics",
    "map_scenarios",
    "pole_map",
]

MAP_MAX_PER_AXIS = 100  # values along one axis
MAP_MAX_CELLS = 10_000  # cells of one map
#: what a cell can show: every metric of a run (booleans as 0/1)
MAP_METRICS = (*METRICS, "spectral_radius", "stable", "diverged")


@dataclass(frozen=True)
class MapAxis:
    """One axis of a map: a numeric scenario field and its values.

    Parameters
    ----------
    path : str
        Dotted scenario field, e.g. ``controller.outer_pole``.
    start, stop : float
        First and last value (in the field's unit), start <= stop.
    num : int
        Number of evenly spaced values, 1..`MAP_MAX_PER_AXIS`.
    """

    path: str
    start: float
    stop: float
    num: int

    @property
    def values(self) -> np.ndarray:
        """The axis values, evenly spaced from start to stop."""
        return np.linspace(self.start, self.stop, self.num)


@dataclass(frozen=True, eq=False)
class PoleMap:
    """Metrics of every cell of a 2-D grid of scenarios.

    Parameters
    ----------
    x, y : MapAxis
        The axes; cell (i, j) has y value i and x value j.
    metrics : dict of str to ndarray
        Each requested metric, shape (y.num, x.num); NaN where undefined (e.g. a settling time
        of a run that never settles); booleans as 0/1.
    stable : ndarray of bool
        The linearised sampled loop's stability per cell, shape (y.num, x.num).
    spectral_radius : ndarray
        Per cell [-].
    """

    x: MapAxis
    y: MapAxis
    metrics: dict[str, np.ndarray]
    stable: np.ndarray
    spectral_radius: np.ndarray


def map_axis_field(path: str, name: str = "x") -> dataclasses.Field[Any]:
    """The scenario field an axis sweeps; it must be a plain number (not a choice or a flag).

    Raises
    ------
    ScenarioError
        Naming ``<name>.path``.
    """
    f = _field_of(path)
    if f is None:
        raise ScenarioError(f"{name}.path", f"unknown scenario field {path!r} (a map sweeps a "
                            "numeric field such as controller.outer_pole)")
    if f.metadata.get("choices") or (isinstance(f.default, bool | int) and not isinstance(
            f.default, float)):
        raise ScenarioError(f"{name}.path", f"{path!r} is not a continuous number")
    return f


def check_axis(axis: MapAxis, name: str) -> None:
    """Validate one axis, naming the offending part (``x.path``, ``y.num``, ``x.start``...)."""
    f = map_axis_field(axis.path, name)
    if isinstance(axis.num, bool) or not isinstance(axis.num, int) or not \
            1 <= axis.num <= MAP_MAX_PER_AXIS:
        raise ScenarioError(f"{name}.num", f"must be an integer from 1 to {MAP_MAX_PER_AXIS}, "
                            f"got {axis.num!r}")
    for part in ("start", "stop"):
        v = getattr(axis, part)
        try:
            check_field(f, v, f"{name}.{part}")
        except ScenarioError as e:
            raise ScenarioError(f"{name}.{part}", f"{axis.path} {e.message}") from None
    if axis.start > axis.stop:
        raise ScenarioError(f"{name}.start", f"must be <= stop ({axis.start:g} > {axis.stop:g})")


def check_metrics(metrics: Sequence[str]) -> None:
    """Every name must be one of `MAP_METRICS` (ScenarioError naming ``metrics.<index>``)."""
    for i, name in enumerate(metrics):
        if name not in MAP_METRICS:
            raise ScenarioError(f"metrics.{i}", f"unknown metric {name!r} (known: "
                                f"{', '.join(MAP_METRICS)})")


def map_scenarios(base: Scenario, x: MapAxis, y: MapAxis) -> list[Scenario]:
    """The cells' scenarios, row by row (y outer, x inner)."""
    check_axis(x, "x")
    check_axis(y, "y")
    if x.path == y.path:
        raise ScenarioError("y.path", f"must differ from x.path ({x.path!r})")
    if x.num * y.num > MAP_MAX_CELLS:
        raise ScenarioError("y.num", f"{x.num} x {y.num} cells; at most {MAP_MAX_CELLS}")
    xs, ys = x.values.tolist(), y.values.tolist()
    # the endpoints are validated and the bounds are intervals: every value between them is
    # valid, so the cells skip per-value validation (a 60 x 60 map builds in a few ms)
    xsec, xname = _split(x.path)
    ysec, yname = _split(y.path)
    out: list[Scenario] = []
    for yv in ys:
        row = _with(base, ysec, yname, yv)
        if xsec is None:
            out.extend(dataclasses.replace(row, **{xname: xv}) for xv in xs)
        else:
            part = getattr(row, xsec)
            out.extend(dataclasses.replace(row, **{xsec: dataclasses.replace(part, **{xname: xv})})
                       for xv in xs)
    return out


def _split(path: str) -> tuple[str | None, str]:
    sec, _, name = path.rpartition(".")
    return (sec or None), name


def _with(sc: Scenario, sec: str | None, name: str, value: float) -> Scenario:
    changes: dict[str, Any] = {name: value}
    if sec is None:
        return dataclasses.replace(sc, **changes)
    section: dict[str, Any] = {sec: dataclasses.replace(getattr(sc, sec), **changes)}
    return dataclasses.replace(sc, **section)


def pole_map(base: Scenario, x: MapAxis, y: MapAxis, metrics: Sequence[str] = (), *,
             cancel: CancelToken | None = None) -> PoleMap:
    """Run every cell of the map as a sweep (`sweep_metrics`: the base's packed parameters with
    the two fields written per cell, each cell equal to ``simulate(cell).metrics``).

    Parameters
    ----------
    base : Scenario
        Everything but the two swept fields.
    x, y : MapAxis
        The swept fields (cell (i, j): y value i, x value j).
    metrics : sequence of str
        Names from `MAP_METRICS` (an unknown one raises ScenarioError naming
        ``metrics.<index>``).
    cancel : CancelToken, optional
        Stops the cells in flight (their metrics then say ``aborted``).

    Returns
    -------
    PoleMap
    """
    check_metrics(metrics)
    check_axis(x, "x")
    check_axis(y, "y")
    if x.path == y.path:
        raise ScenarioError("y.path", f"must differ from x.path ({x.path!r})")
    if x.num * y.num > MAP_MAX_CELLS:
        raise ScenarioError("y.num", f"{x.num} x {y.num} cells; at most {MAP_MAX_CELLS}")
    X, Y = np.meshgrid(x.values, y.values)  # row index = y, as the map's cells
    res = sweep_metrics(base, {x.path: X.ravel(), y.path: Y.ravel()}, cancel=cancel)
    shape = (y.num, x.num)

    def grid(name: str) -> np.ndarray:
        if name == "stable":
            return res.stable.astype(float).reshape(shape)
        if name == "diverged":
            return res.diverged.astype(float).reshape(shape)
        if name == "spectral_radius":
            return np.asarray(res.spectral_radius, dtype=float).reshape(shape)
        return res.values[name].reshape(shape)

    return PoleMap(x=x, y=y, metrics={name: grid(name) for name in metrics},
                   stable=res.stable.reshape(shape), spectral_radius=grid("spectral_radius"))
