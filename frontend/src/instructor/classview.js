// The class table's data (pure): merging polled rows, per-student summaries, dashboard links.

import { ALL_PATHS } from '../controls.js';
import { encodeState } from '../urlstate.js';
import { valuesFromScenario } from '../scenario.js';

export const MAX_ROWS = 20000; // kept in the page at most

/** Append rows newer than what we have (ids increase); bounded. */
export function mergeRows(rows, fresh) {
  const seen = new Set(rows.map((r) => r.id));
  const out = rows.concat(fresh.filter((r) => !seen.has(r.id)));
  out.sort((a, b) => a.id - b.id);
  return out.length > MAX_ROWS ? out.slice(out.length - MAX_ROWS) : out;
}

export function lastId(rows) {
  return rows.length ? rows[rows.length - 1].id : 0;
}

/** {submissions, students, passed (students with at least one pass)} of the rows shown. */
export function summary(rows) {
  const students = new Set();
  const passed = new Set();
  for (const r of rows) {
    students.add(r.student);
    if (r.passed) passed.add(r.student);
  }
  return { submissions: rows.length, students: students.size, passed: passed.size };
}

/** The dashboard URL that opens a hand-in: its exercise and every control's value. */
export function dashboardLink(row, origin = '') {
  const values = valuesFromScenario(row.scenario ?? {}, ALL_PATHS);
  const q = encodeState({ values }, row.scenario);
  return `${origin}/?exercise=${encodeURIComponent(row.exercise)}&${q}`;
}

/** The (a, p) point of a hand-in and whether it passed. */
export function designPoint(row) {
  const c = row.scenario?.controller ?? {};
  return { a: Number(c.outer_pole), p: Number(c.inner_pole), passed: !!row.passed, id: row.id };
}

/** Nice axis range covering values (with a margin), never empty. */
export function axisRange(values, fallback) {
  const v = values.filter(Number.isFinite);
  if (!v.length) return fallback;
  let lo = Math.min(...v);
  let hi = Math.max(...v);
  if (hi - lo < 1e-9) {
    lo -= Math.max(1, Math.abs(lo) * 0.2);
    hi += Math.max(1, Math.abs(hi) * 0.2);
  }
  const pad = (hi - lo) * 0.08;
  return [Math.max(0, lo - pad), hi + pad];
}

/** Formatted criterion values of a row: "overshoot 3.3 ✓ · stable yes ✓". */
export function checksText(row, fmt) {
  return (row.checks ?? []).map((c) => `${c.metric} ${fmt(c.value)} ${c.passed ? '✓' : '✗'}`).join(' · ');
}
