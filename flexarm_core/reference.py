"""Rest-to-rest reference trajectories for the tip (SPEC 3)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .fields import ScenarioError, build, spec
from .kernel import reference_array

MAX_MOVES = 64


@dataclass(frozen=True)
class Move:
    """One rest-to-rest move of the tip, from where the previous one ended.

    Parameters
    ----------
    to : float
        Target tip angle [rad].
    start : float
        Start time [s].
    duration : float
        Duration T [s]; the move is the 9th-degree polynomial whose derivatives up to order 4
        vanish at both ends.
    """

    to: float = spec(1.0, unit="rad", doc="target tip angle", ge=-100, le=100)
    start: float = spec(0.5, unit="s", doc="start time", ge=0, le=3600)
    duration: float = spec(1.0, unit="s", doc="move duration", gt=0, le=3600)


@dataclass(frozen=True)
class Reference:
    """A tip reference theta_t*(t): moves in time order, starting at rest at `initial`.

    Parameters
    ----------
    moves : tuple of Move
        Non-overlapping moves in time order (waypoints); none: the tip is held at `initial`
        (e.g. while loads act, SPEC 8).
    initial : float
        Tip angle before the first move [rad] (the arm starts at rest at 0).
    """

    moves: tuple[Move, ...] = field(default_factory=lambda: (Move(),))
    initial: float = 0.0

    def __post_init__(self) -> None:
        if len(self.moves) > MAX_MOVES:
            raise ScenarioError("reference.moves", f"at most {MAX_MOVES} moves, got {len(self.moves)}")
        for i in range(1, len(self.moves)):
            prev, cur = self.moves[i - 1], self.moves[i]
            if cur.start < prev.start + prev.duration - 1e-12:
                raise ScenarioError(
                    f"reference.moves.{i}.start",
                    f"moves must be in time order without overlap: starts at {cur.start:g} s "
                    f"before move {i - 1} ends at {prev.start + prev.duration:g} s",
                )

    @classmethod
    def from_dict(cls, data: Any, path: str = "reference") -> Reference:
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise ScenarioError(path, f"must be an object, got {type(data).__name__}")
        for key in data:
            if key != "moves":
                raise ScenarioError(f"{path}.{key}", "unknown field (known: moves)")
        moves = data.get("moves", [{}])
        if not isinstance(moves, list):
            raise ScenarioError(f"{path}.moves", f"must be a list, got {type(moves).__name__}")
        if len(moves) > MAX_MOVES:
            raise ScenarioError(f"{path}.moves", f"at most {MAX_MOVES} moves, got {len(moves)}")
        return cls(moves=tuple(build(Move, m, f"{path}.moves.{i}") for i, m in enumerate(moves)))

    def to_dict(self) -> dict[str, Any]:
        return {"moves": [{"to": m.to, "start": m.start, "duration": m.duration} for m in self.moves]}

    def as_array(self) -> np.ndarray:
        """(moves, 4) array of [from, to, start, duration], the compiled loop's format."""
        out = np.empty((len(self.moves), 4))
        prev = self.initial
        for i, m in enumerate(self.moves):
            out[i] = (prev, m.to, m.start, m.duration)
            prev = m.to
        return out

    @property
    def end_time(self) -> float:
        """When the last move ends [s] (0 without moves)."""
        if not self.moves:
            return 0.0
        return self.moves[-1].start + self.moves[-1].duration

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        """theta_t* and its analytic derivatives 0..4 at t [rad, rad/s, ..., rad/s^4].

        Returns an array of shape (5, len(t)) (or (5,) for a scalar t).
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        mv = self.as_array()
        out = reference_array(tt, *(np.ascontiguousarray(mv[:, j]) for j in range(4)))
        return out[:, 0] if np.ndim(t) == 0 else out
