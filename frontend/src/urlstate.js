// Shareable URL: the preset and every control's value, in the query string, e.g.
//   ?preset=heavy_payload&controller.outer_pole=15&plant.tip_mass=0.09&...&lock=1
// Every control is written (not only those that differ from the preset), so a link reproduces
// the same run even if the server's presets change; the preset supplies the fields the page has
// no control for (stiffness, seed, extra moves, ...). `{minimal: true}` leaves out the values
// equal to the preset's.

import { getPath } from './scenario.js';

const BOOL_TRUE = new Set(['1', 'true', 'yes', 'on']);

function same(a, b) {
  if (typeof a === 'number' && typeof b === 'number') return Math.abs(a - b) <= 1e-12 * Math.max(1, Math.abs(a), Math.abs(b));
  return a === b;
}

function encodeValue(v) {
  if (typeof v === 'boolean') return v ? '1' : '0';
  return String(v);
}

/**
 * Encode the page state as a query string (no leading '?').
 * @param {{preset?: string, values: Object<string, any>, lockMass?: boolean}} state
 * @param {object} base  the preset's scenario (with `minimal`, values equal to it are left out)
 */
export function encodeState(state, base, { minimal = false } = {}) {
  const q = new URLSearchParams();
  if (state.preset) q.set('preset', state.preset);
  for (const [path, v] of Object.entries(state.values)) {
    if (v === undefined || v === null) continue;
    if (typeof v === 'number' && !Number.isFinite(v)) continue;
    const b = base ? getPath(base, path) : undefined;
    if (minimal && b !== undefined && same(v, b)) continue;
    q.set(path, encodeValue(v));
  }
  if (state.lockMass) q.set('lock', '1');
  return q.toString();
}

/** The preset named in a query string (or null). */
export function presetFromQuery(search) {
  const q = new URLSearchParams(search);
  return q.get('preset') || null;
}

/**
 * Decode a query string into {preset, values, lockMass}; only known paths are kept, each parsed
 * like the value at that path in `base` (number, boolean or string). Invalid numbers are dropped.
 */
export function decodeState(search, base, paths) {
  const q = new URLSearchParams(search);
  const values = {};
  for (const path of paths) {
    if (!q.has(path)) continue;
    const raw = q.get(path);
    const ref = getPath(base, path);
    if (typeof ref === 'boolean') {
      values[path] = BOOL_TRUE.has(raw.toLowerCase());
    } else if (typeof ref === 'string') {
      values[path] = raw;
    } else {
      const v = raw.trim() === '' ? NaN : Number(raw);
      if (Number.isFinite(v)) values[path] = v;
    }
  }
  const lock = q.get('lock');
  return { preset: q.get('preset') || null, values, lockMass: lock != null && BOOL_TRUE.has(lock.toLowerCase()) };
}

// --- the rest of the view in the link: tab, trace mode, sweep settings, baseline, extra fields ---
//   &view=analysis&traces=envelope&sweep_n=11&sweep_metric=overshoot
//   &baseline=1&b.controller.outer_pole=15   (the baseline = this run's scenario with these leaves)
//   &x.plant.stiffness=2                      (fields of the scenario the controls do not hold)

const VIEWS = new Set(['response', 'analysis']);
const TRACE_MODES = new Set(['raw', 'envelope']);
/** The analysis view's sweep and pole-map settings (input names in index.html). */
export const SWEEP_FIELDS = ['sweep_min', 'sweep_max', 'sweep_n', 'sweep_metric', 'map_metric', 'map_a_min', 'map_a_max', 'map_p_min', 'map_p_max', 'map_n'];
const LEAF_PATH = /^[A-Za-z_]\w*(\.\w+){0,6}$/;
const MAX_LEAVES = 100;

function leafValue(v) {
  return v === undefined ? '' : JSON.stringify(v);
}

function parseLeaf(raw) {
  if (raw === '') return undefined;
  try {
    return JSON.parse(raw);
  } catch {
    return raw;
  }
}

/**
 * Append the view's extras to a query string.
 * @param {string} query  what encodeState made
 * @param {{view?: string, traces?: string, sweep?: Record<string, string>, baseline?: {path: string, new: any}[] | null,
 *   extra?: {path: string, new: any}[]}} extras
 */
export function encodeExtras(query, { view, traces, sweep = {}, baseline = null, extra = [] } = {}) {
  const q = new URLSearchParams(query);
  if (view && view !== 'response' && VIEWS.has(view)) q.set('view', view);
  if (traces && traces !== 'raw' && TRACE_MODES.has(traces)) q.set('traces', traces);
  for (const name of SWEEP_FIELDS) if (sweep[name] != null && sweep[name] !== '') q.set(name, String(sweep[name]));
  for (const c of extra.slice(0, MAX_LEAVES)) q.set(`x.${c.path}`, leafValue(c.new));
  if (baseline) {
    q.set('baseline', '1');
    for (const c of baseline.slice(0, MAX_LEAVES)) q.set(`b.${c.path}`, leafValue(c.new));
  }
  return q.toString();
}

/**
 * The extras of a query string: {view, traces, sweep, baseline (changes, or null when none is
 * pinned), extra (changes)}. Unknown views and malformed paths are dropped.
 */
export function decodeExtras(search) {
  const q = new URLSearchParams(search);
  const view = q.get('view');
  const traces = q.get('traces');
  const sweep = {};
  for (const name of SWEEP_FIELDS) if (q.has(name)) sweep[name] = q.get(name);
  const extra = [];
  const baseline = [];
  for (const [k, raw] of q) {
    const m = /^([bx])\.(.+)$/.exec(k);
    if (!m || !LEAF_PATH.test(m[2])) continue;
    const list = m[1] === 'b' ? baseline : extra;
    if (list.length < MAX_LEAVES) list.push({ path: m[2], new: parseLeaf(raw) });
  }
  return {
    view: VIEWS.has(view) ? view : null,
    traces: TRACE_MODES.has(traces) ? traces : null,
    sweep,
    baseline: q.get('baseline') === '1' ? baseline : null,
    extra,
  };
}
