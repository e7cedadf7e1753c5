// What differs between two scenarios, leaf by leaf (pure): the baseline chip lists it, the share
// link carries a baseline (and an imported scenario's extra fields) as such a list.

/** Two leaf values are the same (numbers to 1e-12 relative, as the URL state compares them). */
export function sameValue(a, b) {
  if (typeof a === 'number' && typeof b === 'number') {
    if (Number.isNaN(a) && Number.isNaN(b)) return true;
    return Math.abs(a - b) <= 1e-12 * Math.max(1, Math.abs(a), Math.abs(b));
  }
  if (a === b) return true;
  if (a && b && typeof a === 'object' && typeof b === 'object') return JSON.stringify(a) === JSON.stringify(b);
  return false;
}

function isObject(v) {
  return v !== null && typeof v === 'object' && !Array.isArray(v);
}

/**
 * Every leaf where `b` differs from `a`, in a stable order (a's keys first, then b's new ones):
 * [{path: 'controller.outer_pole', old: 12, new: 15}, ...]. Objects are walked key by key;
 * arrays element by element when both have the same length, else the whole array is one leaf
 * (`reference.moves: [..] → [..]`). A field missing on one side has `undefined` there.
 * @returns {{path: string, old: any, new: any}[]}
 */
export function diffLeaves(a, b, prefix = '') {
  const out = [];
  const walk = (x, y, path) => {
    if (isObject(x) && isObject(y)) {
      const keys = [...Object.keys(x), ...Object.keys(y).filter((k) => !(k in x))];
      for (const k of keys) walk(x[k], y[k], path ? `${path}.${k}` : k);
      return;
    }
    if (Array.isArray(x) && Array.isArray(y) && x.length === y.length) {
      x.forEach((xi, i) => walk(xi, y[i], path ? `${path}.${i}` : String(i)));
      return;
    }
    if (!sameValue(x, y)) out.push({ path, old: x, new: y });
  };
  walk(a, b, prefix);
  return out;
}

/** The field path of the API's catalogue for a leaf path: array indices dropped
 * (`reference.moves.0.to` -> `reference.moves.to`). */
export function catalogPath(path) {
  return path
    .split('.')
    .filter((p) => !/^\d+$/.test(p))
    .join('.');
}

/** A leaf value as the chip shows it. */
export function fmtLeaf(v) {
  if (v === undefined) return '(none)';
  if (typeof v === 'number') return Number.isFinite(v) ? String(Number(v.toPrecision(6))) : String(v);
  if (typeof v === 'string') return v;
  if (typeof v === 'boolean') return v ? 'on' : 'off';
  return JSON.stringify(v);
}

/**
 * One change as text: `controller.outer_pole: 12 → 15 rad/s` (unit from `unitOf(path)`; none
 * for dimensionless or unknown fields).
 * @param {{path: string, old: any, new: any}} change
 * @param {(path: string) => string | null | undefined} [unitOf]
 */
export function fmtChange(change, unitOf = () => null) {
  const unit = unitOf(change.path);
  const u = unit && unit !== '-' && typeof change.new === 'number' ? ` ${unit}` : '';
  return `${change.path}: ${fmtLeaf(change.old)} → ${fmtLeaf(change.new)}${u}`;
}

/** Apply a list of changes (their `new` values) to a copy of `sc`. */
export function applyChanges(sc, changes) {
  const out = JSON.parse(JSON.stringify(sc));
  for (const { path, new: v } of changes) {
    const parts = path.split('.');
    let cur = out;
    for (let i = 0; i < parts.length - 1; i++) {
      const k = parts[i];
      if (cur[k] == null || typeof cur[k] !== 'object') cur[k] = /^\d+$/.test(parts[i + 1]) ? [] : {};
      cur = cur[k];
    }
    const last = parts[parts.length - 1];
    if (v === undefined) {
      if (Array.isArray(cur)) cur.splice(Number(last), 1);
      else delete cur[last];
    } else cur[last] = v;
  }
  return out;
}
