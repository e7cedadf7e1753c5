"""The class's hand-ins as CSV (the instructor's export), safe to open in a spreadsheet."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

from flexarm_core import METRICS

DESIGN_FIELDS = (("controller", "outer_pole"), ("controller", "inner_pole"),
                 ("controller", "design_tip_mass"), ("controller", "anti_windup"))


def _cell(v: Any) -> Any:
    # a student's name starting with = + - @ would run as a formula in a spreadsheet
    if isinstance(v, str) and v[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + v
    if v is None:
        return ""
    return v


def class_csv(rows: Sequence[dict[str, Any]]) -> str:
    """One line per hand-in: who, what, passed, the design (a, p, ...), every metric, and
    each check as `metric op target -> value pass|fail`."""
    extra = sorted({k for r in rows for k in r.get("metrics", {}) if k not in METRICS})
    metrics = [*METRICS, *extra]
    header = ["id", "created_at", "exercise", "student", "passed",
              *[f"{s}.{f}" for s, f in DESIGN_FIELDS], *metrics, "checks"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        sc = r.get("scenario", {})
        m = r.get("metrics", {})
        checks = "; ".join(
            f"{c.get('metric')} {c.get('op', '')} {c.get('target', '')} -> {c.get('value')} "
            f"{'pass' if c.get('passed') else 'fail'}" for c in r.get("checks", []))
        w.writerow([_cell(x) for x in (
            r["id"], r["created_at"], r["exercise"], r["student"], r["passed"],
            *[sc.get(s, {}).get(f) for s, f in DESIGN_FIELDS], *[m.get(k) for k in metrics],
            checks)])
    return buf.getvalue()
