// Adaptive GPI in the dashboard (SPEC 9), the pure part: the settings a user tunes, their
// checks, the estimate plot's data and captions, and the fixed-vs-adaptive comparison. The DOM
// and the plots are adaptiveview.js's; the physics (true omega_0, the estimate, the metrics)
// comes from the server: the `started` frame's design, the `omega0_hat` signal, the metrics.

import { ADAPTIVE_PATHS, withinBounds } from './controls.js';
import { fmtNum } from './format.js';
import { clone, getPath, setPath } from './scenario.js';

export { ADAPTIVE_PATHS };
export const ENABLED_PATH = 'controller.adaptive.enabled';
export const ADAPTIVE_PREFIX = 'controller.adaptive.';
/** The preset whose lesson is the comparison: it opens the compare view. */
export const COMPARE_PRESET = 'unknown_payload';

/**
 * One estimator setting: its number box. Bounds, default, unit and doc come from
 * GET /api/v1/fields (the core's field metadata); label and step are the page's.
 * @typedef {{path: string, label: string, unit: string, step: number, help: string}} SettingDef
 */

/** @type {SettingDef[]} */
export const ADAPTIVE_SETTINGS = [
  { path: 'controller.adaptive.threshold', label: 'Conditioning threshold', unit: '-', step: 0.05,
    help: 'The estimate is declared once |denominator| ≥ threshold × its scale (not mostly cancellation)' },
  { path: 'controller.adaptive.min_window', label: 'Shortest window', unit: 's', step: 0.01,
    help: 'Identification window from the first move’s start: at least this long' },
  { path: 'controller.adaptive.max_window', label: 'Give up after', unit: 's', step: 0.05,
    help: 'No estimate within this window: keep the design (identified_at null)' },
  { path: 'controller.adaptive.blend', label: 'Bumpless blend', unit: 's', step: 0.01,
    help: 'The design moves from the assumed to the identified ω0 over this time' },
  { path: 'controller.adaptive.min_tip_mass', label: 'Lightest plausible tip', unit: 'kg', step: 0.001,
    help: 'An estimate meaning a lighter tip is rejected as garbage' },
  { path: 'controller.adaptive.max_tip_mass', label: 'Heaviest plausible tip', unit: 'kg', step: 0.01,
    help: 'An estimate meaning a heavier tip is rejected as garbage' },
];

/** "> 0 and ≤ 1" from {gt, ge, lt, le}. */
export function boundsPhrase(b) {
  const parts = [];
  if (b?.gt != null) parts.push(`> ${b.gt}`);
  if (b?.ge != null) parts.push(`≥ ${b.ge}`);
  if (b?.lt != null) parts.push(`< ${b.lt}`);
  if (b?.le != null) parts.push(`≤ ${b.le}`);
  return parts.join(' and ');
}

/**
 * Check what was typed in a setting's box against the API's bounds.
 * @param {SettingDef} def
 * @param {string} raw the box's text
 * @param {{gt?: number, ge?: number, lt?: number, le?: number} | null | undefined} bounds
 * @param {number | undefined} last the last valid value (kept while the box is invalid)
 * @returns {{ok: boolean, value: number, why: string}} `why` names the field, empty when ok
 */
export function checkSetting(def, raw, bounds, last) {
  const value = String(raw ?? '').trim() === '' ? NaN : Number(raw);
  if (withinBounds(value, bounds ?? {})) return { ok: true, value, why: '' };
  const range = boundsPhrase(bounds) || 'a number';
  const unit = def.unit && def.unit !== '-' ? ` ${def.unit}` : '';
  const keep = last === undefined ? '' : `; the last valid value (${fmtNum(last, 4)}${unit}) is used`;
  return { ok: false, value, why: `${def.label} (${def.path}) must be ${range}${unit}${keep}` };
}

/**
 * The adaptive setting a rejected run names ({detail, field} of a stream `error` frame, or a
 * REST 4xx), or null. The server names the field (`controller.adaptive.max_window`), sometimes
 * with a `scenario.` prefix, sometimes only at the start of the detail.
 */
export function adaptiveFieldOf(err) {
  if (!err) return null;
  const strip = (s) => String(s).replace(/^scenario\./, '');
  const field = typeof err.field === 'string' ? strip(err.field) : '';
  if (ADAPTIVE_PATHS.includes(field)) return field;
  const m = /^(?:scenario\.)?(controller\.adaptive\.[a-z_]+)/.exec(String(err.detail ?? ''));
  return m && ADAPTIVE_PATHS.includes(m[1]) ? m[1] : null;
}

/** The server's reason as text at the field: "controller.adaptive.x: must be ..." (once). */
export function serverReason(err, field) {
  const detail = String(err?.detail ?? 'rejected').replace(/^scenario\./, '');
  return detail.startsWith(field) ? detail : `${field}: ${detail}`;
}

/** Whether a scenario runs the adaptive controller. */
export function isAdaptive(sc) {
  return getPath(sc, ENABLED_PATH) === true;
}

/** The same scenario with the adaptive controller on or off (the other run of the comparison). */
export function withAdaptive(sc, enabled) {
  return setPath(clone(sc), ENABLED_PATH, !!enabled);
}

/**
 * The estimate signal as received: the first sample it is defined at and its value there, and
 * the last finite value (the estimate is frozen once declared: both are the same).
 * @param {ArrayLike<number>} hat omega0_hat [rad/s], NaN until identified
 * @param {number} [filled] samples received
 */
export function estimateOf(hat, filled = hat?.length ?? 0) {
  let first = -1;
  let last = NaN;
  for (let i = 0; i < filled; i++) {
    const v = hat[i];
    if (!Number.isFinite(v)) continue;
    if (first < 0) first = i;
    last = v;
  }
  return { index: first, first: first < 0 ? NaN : hat[first], last };
}

/**
 * uPlot data of the estimate plot: [t, ω̂0 (null until identified), true ω0, design ω0].
 * @param {ArrayLike<number>} t
 * @param {ArrayLike<number>} hat
 * @param {number} filled samples received
 * @param {number | null | undefined} trueOmega0 the plant's ω0 (started frame: design.true_omega0)
 * @param {number | null | undefined} designOmega0 the design's ω0 (design.omega0)
 */
export function estimatePlotData(t, hat, filled, trueOmega0, designOmega0) {
  const n = t.length;
  const est = new Array(n);
  for (let i = 0; i < n; i++) est[i] = i < filled && Number.isFinite(hat[i]) ? hat[i] : null;
  const line = (v) => (Number.isFinite(v) ? new Array(n).fill(v) : new Array(n).fill(null));
  return [Array.from(t), est, line(trueOmega0), line(designOmega0)];
}

/** The first move's start and amplitude (from `reference.initial`, the rest angle), or null. */
export function firstMove(sc) {
  const moves = getPath(sc, 'reference.moves');
  if (!Array.isArray(moves) || moves.length === 0) return null;
  const m = moves[0];
  const from = getPath(sc, 'reference.initial') ?? 0;
  return { start: m.start ?? 0, amplitude: Math.abs((m.to ?? 0) - from) };
}

/**
 * What the estimate card says under the plot.
 * @param {Record<string, any>} sc the run's scenario
 * @param {Record<string, any> | null} metrics the run's metrics (null while it streams)
 * @param {{true_omega0?: number, omega0?: number} | null} design the started frame's design
 * @returns {{kind: 'identified' | 'kept' | 'running' | 'off', text: string}}
 */
export function estimateCaption(sc, metrics, design) {
  if (!isAdaptive(sc)) return { kind: 'off', text: '' };
  if (!metrics) return { kind: 'running', text: 'Identifying ω0 while the move excites the arm…' };
  const w0 = design?.true_omega0;
  const wd = design?.omega0;
  const md = getPath(sc, 'controller.design_tip_mass');
  const at = metrics.identified_at;
  if (at == null || !Number.isFinite(metrics.omega0_estimate)) {
    const mv = firstMove(sc);
    const maxWin = getPath(sc, 'controller.adaptive.max_window');
    let why;
    if (!mv) why = 'the reference has no move, so nothing excites the beam';
    else if (mv.amplitude === 0) why = 'the move goes nowhere (0 rad), so nothing excites the beam';
    else why = `the move did not excite the beam enough: within ${fmtNum(maxWin, 3)} s of its start the estimator’s denominator never became well conditioned with a plausible tip mass (a tiny move, or a hub stuck in friction)`;
    return {
      kind: 'kept',
      text: `The controller kept its design (ω0 = ${fmtNum(wd, 4)} rad/s for ${fmtNum(md, 3)} kg) and did not retune: no excitation — ${why}. identified_at is null; retuning on such data would be retuning on garbage.`,
    };
  }
  const est = metrics.omega0_estimate;
  const err = Number.isFinite(w0) && w0 > 0 ? (100 * (est - w0)) / w0 : NaN;
  const mv = firstMove(sc);
  const into = mv ? ` (${fmtNum(at - mv.start, 3)} s into the move)` : '';
  const blend = getPath(sc, 'controller.adaptive.blend');
  return {
    kind: 'identified',
    text: `Identified at t = ${fmtNum(at, 4)} s${into}: ω̂0 = ${fmtNum(est, 5)} rad/s against the true ${fmtNum(w0, 5)} rad/s (${pctText(err)}), a tip mass of ${fmtNum(metrics.tip_mass_estimate, 4)} kg. The outer loop, the hub reference and the feedforward moved from the design’s ${fmtNum(wd, 4)} rad/s to it over ${fmtNum(blend, 3)} s.`,
  };
}

/** A relative error [%] as "+0.37 %", "within 0.01 %" when smaller. */
export function pctText(err) {
  if (!Number.isFinite(err)) return 'error unknown';
  if (Math.abs(err) < 0.005) return 'within 0.01 %';
  return `${err >= 0 ? '+' : '−'}${Math.abs(err).toFixed(2)} %`;
}

/** The marker's label on the plot. */
export function markerLabel(identifiedAt) {
  return Number.isFinite(identifiedAt) ? `identified at ${fmtNum(identifiedAt, 4)} s` : '';
}

/** Rows of the comparison table: metric, unit, the fixed and the adaptive run's values. */
export const COMPARE_METRICS = [
  { key: 'overshoot', label: 'Overshoot', unit: '%' },
  { key: 'settling_time', label: 'Settling time (2 %)', unit: 's' },
  { key: 'tip_mass_estimate', label: 'Tip mass estimate', unit: 'kg' },
  { key: 'omega0_estimate', label: 'ω0 estimate', unit: 'rad/s' },
  { key: 'identified_at', label: 'Identified at', unit: 's' },
  { key: 'max_abs_error', label: 'Max |error|', unit: 'rad' },
  { key: 'peak_voltage', label: 'Peak voltage', unit: 'V' },
];

/** One value of the comparison as text: "never" for an unsettled run, "—" for no estimate. */
export function compareText(key, v) {
  if (v == null || (typeof v === 'number' && !Number.isFinite(v))) return key === 'settling_time' ? 'never' : '—';
  return fmtNum(v, 4);
}

/**
 * The comparison's table and summary from the two runs' metrics (fixed and adaptive, same plant).
 * @param {Record<string, any>} fixed
 * @param {Record<string, any>} adaptive
 * @param {number | undefined} tipMass the true tip mass [kg]
 */
export function compareSummary(fixed, adaptive, tipMass) {
  const rows = COMPARE_METRICS.map((d) => ({
    ...d,
    fixed: fixed?.[d.key] ?? null,
    adaptive: adaptive?.[d.key] ?? null,
    fixedText: compareText(d.key, fixed?.[d.key]),
    adaptiveText: compareText(d.key, adaptive?.[d.key]),
  }));
  const of = fixed?.overshoot;
  const oa = adaptive?.overshoot;
  const mass = Number.isFinite(tipMass) ? ` The tip really carries ${fmtNum(tipMass, 3)} kg.` : '';
  const text = Number.isFinite(of) && Number.isFinite(oa)
    ? `Overshoot ${fmtNum(of, 3)} % with the fixed design against ${fmtNum(oa, 3)} % adaptive.${mass}`
    : '';
  return { rows, text };
}

/**
 * Which of two runs is the fixed and which the adaptive one: `current` is the streamed run,
 * `twin` the same scenario with the toggle flipped (a REST run).
 * @template T
 * @param {{scenario: Record<string, any>} & T} current
 * @param {T} twin
 */
export function pairRuns(current, twin) {
  return isAdaptive(current.scenario) ? { fixed: twin, adaptive: current } : { fixed: current, adaptive: twin };
}
