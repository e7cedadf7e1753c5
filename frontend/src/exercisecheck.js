// Exercise checks in the page (pure): the same rules the server grades with
// (app/exercises/model.py Criterion.holds), evaluated live on each run's metrics. The server
// re-runs and re-checks every hand-in: this is feedback, never the grade.

import { getPath } from './scenario.js';

export const OPS = ['<=', '>=', '=='];

/** Whether a metric value meets a criterion; a missing value (a run that never settles) fails. */
export function holds(criterion, actual) {
  const { op, value } = criterion;
  if (actual === null || actual === undefined) return false;
  if (typeof value === 'boolean' || typeof actual === 'boolean') {
    return op === '==' && typeof value === 'boolean' && typeof actual === 'boolean' && actual === value;
  }
  const a = Number(actual);
  const v = Number(value);
  if (!Number.isFinite(a)) return false;
  if (op === '<=') return a <= v;
  if (op === '>=') return a >= v;
  if (op === '==') return a === v;
  return false;
}

/** [{metric, op, target, value, passed}] for a run's metrics (null metrics: nothing run yet). */
export function evaluate(criteria, metrics) {
  return (criteria ?? []).map((c) => {
    const value = metrics ? metrics[c.metric] : undefined;
    return { metric: c.metric, op: c.op, target: c.value, value, passed: metrics ? holds(c, value) : null };
  });
}

/** Dotted paths of every leaf of a scenario (a list's length counts as a leaf). */
export function leafPaths(obj, prefix = '') {
  const out = [];
  if (Array.isArray(obj)) {
    out.push(prefix.slice(0, -1));
    obj.forEach((v, i) => out.push(...leafPaths(v, `${prefix}${i}.`)));
  } else if (obj && typeof obj === 'object') {
    for (const [k, v] of Object.entries(obj)) out.push(...leafPaths(v, `${prefix}${k}.`));
  } else {
    out.push(prefix.slice(0, -1));
  }
  return out;
}

/** The page's control paths an exercise locks (every control not in `free`). */
export function lockedControls(exercise, controlPaths) {
  if (!exercise) return [];
  const free = new Set(exercise.free ?? []);
  return controlPaths.filter((p) => !free.has(p));
}

/** Locked fields whose value in `scenario` differs from the exercise's base (what the server refuses). */
export function lockedDiffs(exercise, scenario) {
  if (!exercise) return [];
  const free = new Set(exercise.free ?? []);
  const paths = new Set([...leafPaths(exercise.base), ...leafPaths(scenario)]);
  const out = [];
  for (const p of paths) {
    if (free.has(p)) continue;
    const a = getPath(exercise.base, p);
    const b = getPath(scenario, p);
    const same = typeof a === 'number' && typeof b === 'number'
      ? Math.abs(a - b) <= 1e-9 * Math.max(Math.abs(a), Math.abs(b)) + 1e-15
      : Array.isArray(a) && Array.isArray(b) ? a.length === b.length : a === b;
    if (!same) out.push(p);
  }
  return out.sort();
}

const OP_TEXT = { '<=': '≤', '>=': '≥', '==': '=' };
export function opText(op) {
  return OP_TEXT[op] ?? op;
}
