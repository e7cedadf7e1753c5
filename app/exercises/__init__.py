"""Exercises for a graded lab: TOML worksheets (a base scenario, the fields students may
change, pass criteria on the run's metrics), the built-in set drawn from the paper, and the
server-side grading of a hand-in."""

from .grading import LockedFieldError, check, locked_changes
from .loader import BUILTIN_DIR, Catalog, Problem, load_catalog, load_file
from .model import OPS, Criterion, Exercise

__all__ = [
    "BUILTIN_DIR",
    "OPS",
    "Catalog",
    "Criterion",
    "Exercise",
    "LockedFieldError",
    "Problem",
    "check",
    "load_catalog",
    "load_file",
    "locked_changes",
]
