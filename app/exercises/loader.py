"""Loading exercise TOML files: every fault is reported with its file and the field at fault,
and one bad file never keeps the others from loading.

File format (one exercise per file, ``*.toml``)::

    id = "heavy_payload"
    title = "Three times the payload, under 5 % overshoot"
    goal = "..."
    free = ["controller.outer_pole", "controller.inner_pole"]

    [base]                      # a scenario (SPEC 5); omitted fields are the paper's
    plant.tip_mass = 0.09
    duration = 6.0

    [[criteria]]
    metric = "overshoot"        # any metric of a run
    op = "<="                   # <=, >= or ==
    value = 5.0
"""

from __future__ import annotations

import functools
import logging
import re
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexarm_core import METRICS, Scenario, ScenarioError, simulate

from .grading import leaves
from .model import OPS, Criterion, Exercise

log = logging.getLogger("flexarm.exercises")

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
ID_RE = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")
KEYS = ("id", "title", "goal", "base", "free", "criteria")
MAX_FILE_BYTES = 64 * 1024
MAX_FILES = 200
MAX_CRITERIA = 20
MAX_TITLE = 200
MAX_GOAL = 4000


@dataclass(frozen=True)
class Problem:
    """A file that did not load: where, which field, what is wrong."""

    path: str
    field: str
    message: str

    def to_dict(self) -> dict[str, str]:
        return {"path": self.path, "field": self.field, "message": self.message}


@dataclass(frozen=True)
class Catalog:
    """The exercises that loaded (built-ins in file order, then the directory's) and the
    problems of the files that did not."""

    exercises: dict[str, Exercise] = field(default_factory=dict)
    problems: tuple[Problem, ...] = ()

    def get(self, exercise_id: str) -> Exercise | None:
        return self.exercises.get(exercise_id)


class ExerciseFileError(ValueError):
    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


@functools.cache
def known_metrics() -> frozenset[str]:
    """Every metric a run reports (asked of the simulator, so new metrics are usable at once)."""
    names = set(simulate(Scenario(duration=0.01)).metrics)
    return frozenset(names | set(METRICS))


def _text(data: dict[str, Any], key: str, limit: int) -> str:
    v = data.get(key)
    if not isinstance(v, str) or not v.strip():
        raise ExerciseFileError(key, f"must be a non-empty string, got {v!r}")
    if len(v) > limit:
        raise ExerciseFileError(key, f"at most {limit} characters, got {len(v)}")
    return v.strip()


def parse(data: dict[str, Any], source: str) -> Exercise:
    """Validate one exercise's parsed TOML; ExerciseFileError names the field at fault."""
    for key in data:
        if key not in KEYS:
            raise ExerciseFileError(key, f"unknown field (known: {', '.join(KEYS)})")
    for key in KEYS:
        if key not in data:
            raise ExerciseFileError(key, "missing")
    ex_id = data["id"]
    if not isinstance(ex_id, str) or not ID_RE.match(ex_id):
        raise ExerciseFileError("id", f"must match {ID_RE.pattern}, got {ex_id!r}")
    title = _text(data, "title", MAX_TITLE)
    goal = _text(data, "goal", MAX_GOAL)
    if not isinstance(data["base"], dict):
        raise ExerciseFileError("base", "must be a table (a scenario)")
    try:
        base = Scenario.from_dict(data["base"])
    except ScenarioError as e:
        raise ExerciseFileError(f"base.{e.field}", e.message) from None
    paths = leaves(base.to_dict())
    free = data["free"]
    if not isinstance(free, list) or not free:
        raise ExerciseFileError("free", "must be a non-empty list of field paths")
    for i, p in enumerate(free):
        if not isinstance(p, str) or p not in paths or p == "reference.moves":
            raise ExerciseFileError(f"free[{i}]", f"not a scenario field path: {p!r} (e.g. "
                                    "controller.outer_pole, reference.moves.0.to)")
    if len(set(free)) != len(free):
        raise ExerciseFileError("free", "lists a field twice")
    crit = data["criteria"]
    if not isinstance(crit, list) or not crit or len(crit) > MAX_CRITERIA:
        raise ExerciseFileError("criteria", f"must be 1 to {MAX_CRITERIA} [[criteria]] tables")
    metrics = known_metrics()
    criteria = []
    for i, c in enumerate(crit):
        where = f"criteria[{i}]"
        if not isinstance(c, dict):
            raise ExerciseFileError(where, "must be a table with metric, op, value")
        for key in c:
            if key not in ("metric", "op", "value"):
                raise ExerciseFileError(f"{where}.{key}", "unknown field (known: metric, op, value)")
        m = c.get("metric")
        if m not in metrics:
            raise ExerciseFileError(f"{where}.metric",
                                    f"unknown metric {m!r} (known: {', '.join(sorted(metrics))})")
        op = c.get("op")
        if op not in OPS:
            raise ExerciseFileError(f"{where}.op", f"must be one of {', '.join(OPS)}, got {op!r}")
        v = c.get("value")
        if isinstance(v, bool):
            if op != "==":
                raise ExerciseFileError(f"{where}.op", "a true/false value needs op ==")
        elif not isinstance(v, int | float) or v != v or v in (float("inf"), float("-inf")):
            raise ExerciseFileError(f"{where}.value", f"must be a finite number or a boolean, got {v!r}")
        criteria.append(Criterion(m, op, v if isinstance(v, bool) else float(v)))
    return Exercise(ex_id, title, goal, base, tuple(free), tuple(criteria), source)


def load_file(path: Path, source: str | None = None) -> Exercise:
    """One file -> an Exercise, or ExerciseFileError naming the field (``toml`` for syntax)."""
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ExerciseFileError("file", f"unreadable: {e.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ExerciseFileError("file", f"larger than {MAX_FILE_BYTES} bytes")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ExerciseFileError("file", f"not UTF-8 ({e.reason} at byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise ExerciseFileError("toml", f"malformed TOML: {e}") from None
    return parse(data, source or str(path))


def _files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.glob("*.toml") if p.is_file())[:MAX_FILES]


def load_catalog(dirs: Iterable[Path | None] = ()) -> Catalog:
    """The built-in exercises, then each directory's (a file whose id is already taken replaces
    the earlier one: an instructor may rewrite a built-in). Problems are logged and kept."""
    exercises: dict[str, Exercise] = {}
    problems: list[Problem] = []
    sources = [(BUILTIN_DIR, True)] + [(Path(d), False) for d in dirs if d is not None]
    for directory, builtin in sources:
        if not directory.is_dir():
            problems.append(Problem(str(directory), "exercises_dir", "not a directory"))
            log.error("exercises: %s is not a directory", directory)
            continue
        seen: dict[str, str] = {}
        for path in _files(directory):
            src = f"builtin:{path.name}" if builtin else str(path)
            try:
                ex = load_file(path, src)
            except ExerciseFileError as e:
                problems.append(Problem(src, e.field, e.message))
                log.error("exercise %s not loaded: %s: %s", src, e.field, e.message)
                continue
            if ex.id in seen:
                problems.append(Problem(src, "id", f"{ex.id!r} is also the id of {seen[ex.id]}"))
                log.error("exercise %s not loaded: id %r is also in %s", src, ex.id, seen[ex.id])
                continue
            seen[ex.id] = src
            if ex.id in exercises:
                log.info("exercise %s replaces %s", src, exercises[ex.id].source)
            exercises[ex.id] = ex
    return Catalog(exercises, tuple(problems))
