// Run files: what "JSON" exports (the scenario, the metrics, the signals, the version) and
// loading one back. Validation is pure and names the problem; nothing of the page changes
// until a file passed it and the server accepted its scenario.

import { SIGNALS } from './runbuffer.js';
import { SIGNAL_UNITS } from './csv.js';

export const RUN_FORMAT = 'flexarm-run';
export const RUN_FORMAT_VERSION = 1;
/** Largest file accepted [bytes]: a 600-s run at 2 ms is ~6 MB of JSON. */
export const MAX_RUN_FILE_BYTES = 16 * 1024 * 1024;
const SCENARIO_KEYS = new Set(['controller', 'plant', 'sensors', 'reference', 'duration', 'sample_time', 'disturbances']);

/**
 * The JSON document of a run.
 * @param {{scenario: object, metrics?: object | null, filled?: number, data?: Record<string, Float64Array>}} buf
 * @param {{version?: string | null, date?: string | null, preset?: string | null}} [meta]
 */
export function runDocument(buf, { version = null, date = null, preset = null } = {}) {
  const doc = {
    format: RUN_FORMAT,
    format_version: RUN_FORMAT_VERSION,
    flexarm_version: version ?? 'unknown',
    exported: date ?? new Date().toISOString(),
    preset,
    scenario: buf.scenario,
    metrics: buf.metrics ?? null,
    units: SIGNAL_UNITS,
  };
  if (buf.data && buf.filled > 0) {
    const signals = {};
    for (const s of SIGNALS) signals[s] = Array.from(buf.data[s].subarray(0, buf.filled), (v) => (Number.isFinite(v) ? v : null));
    doc.signals = signals;
  }
  return doc;
}

export class RunFileError extends Error {}

function kind(v) {
  return v === null ? 'null' : Array.isArray(v) ? 'an array' : typeof v === 'object' ? 'an object' : `a ${typeof v}`;
}

/**
 * A file's text -> {scenario, metrics, preset, signals, kind: 'run' | 'scenario'}, or a
 * RunFileError whose message names the problem (not JSON, and where; a missing or mistyped
 * field; a signal of the wrong length). A bare scenario (the older "JSON" download, the CLI's
 * input) is accepted too.
 * @param {string} text
 * @param {string} [name]  the file's name, for the messages
 */
export function parseRunFile(text, name = 'the file') {
  if (typeof text !== 'string' || text.trim() === '') throw new RunFileError(`${name} is empty`);
  if (text.length > MAX_RUN_FILE_BYTES) throw new RunFileError(`${name} is too large (${(text.length / 1e6).toFixed(1)} MB; at most ${MAX_RUN_FILE_BYTES / 1e6} MB)`);
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    throw new RunFileError(`${name} is not JSON: ${e.message}`);
  }
  if (doc === null || typeof doc !== 'object' || Array.isArray(doc)) {
    throw new RunFileError(`${name}: expected a JSON object (a flexarm run or scenario), got ${kind(doc)}`);
  }
  if (doc.format === undefined) {
    const keys = Object.keys(doc);
    const unknown = keys.filter((k) => !SCENARIO_KEYS.has(k));
    if (!keys.length || unknown.length) {
      throw new RunFileError(`${name}: neither a flexarm run ("format": "${RUN_FORMAT}") nor a scenario: unknown field${unknown.length > 1 ? 's' : ''} ${unknown.map((k) => `"${k}"`).join(', ') || '(none at all)'}`);
    }
    return { kind: 'scenario', scenario: doc, metrics: null, preset: null, signals: null };
  }
  if (doc.format !== RUN_FORMAT) throw new RunFileError(`${name}: format is ${JSON.stringify(doc.format)}, expected "${RUN_FORMAT}"`);
  if (typeof doc.format_version !== 'number' || doc.format_version > RUN_FORMAT_VERSION) {
    throw new RunFileError(`${name}: format_version ${JSON.stringify(doc.format_version)} is not one this page reads (up to ${RUN_FORMAT_VERSION})`);
  }
  const sc = doc.scenario;
  if (sc === null || typeof sc !== 'object' || Array.isArray(sc)) throw new RunFileError(`${name}: scenario must be an object, got ${kind(sc)}`);
  const unknown = Object.keys(sc).filter((k) => !SCENARIO_KEYS.has(k));
  if (unknown.length) throw new RunFileError(`${name}: scenario.${unknown[0]}: unknown field`);
  if (doc.metrics != null && (typeof doc.metrics !== 'object' || Array.isArray(doc.metrics))) {
    throw new RunFileError(`${name}: metrics must be an object, got ${kind(doc.metrics)}`);
  }
  let signals = null;
  if (doc.signals != null) {
    if (typeof doc.signals !== 'object' || Array.isArray(doc.signals)) throw new RunFileError(`${name}: signals must be an object, got ${kind(doc.signals)}`);
    const t = doc.signals.t;
    if (!Array.isArray(t)) throw new RunFileError(`${name}: signals.t must be an array`);
    for (const s of SIGNALS) {
      const a = doc.signals[s];
      if (a === undefined) continue;
      if (!Array.isArray(a)) throw new RunFileError(`${name}: signals.${s} must be an array, got ${kind(a)}`);
      if (a.length !== t.length) throw new RunFileError(`${name}: signals.${s} has ${a.length} samples, signals.t ${t.length}`);
      const bad = a.findIndex((v) => v !== null && typeof v !== 'number');
      if (bad >= 0) throw new RunFileError(`${name}: signals.${s}[${bad}] is ${kind(a[bad])}, expected a number or null`);
    }
    signals = doc.signals;
  }
  const preset = typeof doc.preset === 'string' ? doc.preset : null;
  return { kind: 'run', scenario: sc, metrics: doc.metrics ?? null, preset, signals };
}

/** Metric names whose values differ between a file and a fresh run (1e-9 relative). */
export function metricsDiffer(a, b) {
  if (!a || !b) return [];
  const out = [];
  for (const k of Object.keys(a)) {
    if (!(k in b)) continue;
    const x = a[k];
    const y = b[k];
    if (typeof x === 'number' && typeof y === 'number') {
      if (Math.abs(x - y) > 1e-9 * Math.max(Math.abs(x), Math.abs(y), 1e-300)) out.push(k);
    } else if (x !== y) out.push(k);
  }
  return out;
}
