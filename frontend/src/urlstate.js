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
