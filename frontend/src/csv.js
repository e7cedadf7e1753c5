// CSV export of a run, built in the browser from the received arrays (SPEC 4 column order):
// a commented metadata header (`# flexarm version`, `# scenario` as one line of JSON, `# date`,
// `# metrics`), then one header row with each column's unit, then the samples at 9 significant
// digits: about half the bytes of a 17-digit round trip, far below any sensor's resolution, and
// the time column stays exact on its grid for every duration the API allows.

import { SIGNALS } from './runbuffer.js';

/** SI unit of each signal of SPEC 4. */
export const SIGNAL_UNITS = Object.freeze({
  t: 's',
  theta_t_ref: 'rad',
  theta_t: 'rad',
  theta_m_ref: 'rad',
  theta_mr: 'rad',
  theta_m: 'rad',
  error: 'rad',
  u: 'V',
  gamma: 'N m',
  theta_m_meas: 'rad',
  gamma_meas: 'N m',
  omega0_hat: 'rad/s',
});

/** Significant digits of the exported numbers. */
export const CSV_DIGITS = 9;

/** One number at `digits` significant digits, as short as that allows ('' when not finite). */
export function fmtCell(v, digits = CSV_DIGITS) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '';
  if (v === 0) return '0'; // also -0
  return String(Number(v.toPrecision(digits)));
}

/** The header row: `t [s],theta_t_ref [rad],...`. */
export function headerRow(signals = SIGNALS) {
  return signals.map((s) => (SIGNAL_UNITS[s] ? `${s} [${SIGNAL_UNITS[s]}]` : s)).join(',');
}

/** The commented metadata lines (each starts with '# ', no newline inside one). */
export function metadataLines({ version = null, scenario = null, date = null, metrics = null } = {}) {
  const lines = [`# flexarm version ${version ?? 'unknown'}`];
  lines.push(`# scenario ${JSON.stringify(scenario ?? null)}`);
  lines.push(`# date ${date ?? new Date().toISOString()}`);
  if (metrics) lines.push(`# metrics ${JSON.stringify(metrics)}`);
  lines.push(`# units in brackets in the header row; ${CSV_DIGITS} significant digits; an empty cell is a non-finite value`);
  return lines;
}

/**
 * CSV text of a run buffer's received samples.
 * @param {{filled: number, data: Record<string, Float64Array>, scenario?: object, metrics?: object}} buf
 * @param {{version?: string | null, date?: string | null}} [meta]
 */
export function buildCsv(buf, { version = null, date = null } = {}) {
  const n = buf.filled;
  const cols = SIGNALS.map((s) => buf.data[s]);
  const head = metadataLines({ version, scenario: buf.scenario ?? null, date, metrics: buf.metrics ?? null });
  const lines = new Array(head.length + 1 + n);
  head.forEach((l, i) => (lines[i] = l));
  lines[head.length] = headerRow(SIGNALS);
  for (let i = 0; i < n; i++) {
    let row = fmtCell(cols[0][i]);
    for (let c = 1; c < cols.length; c++) row += ',' + fmtCell(cols[c][i]);
    lines[head.length + 1 + i] = row;
  }
  return lines.join('\n') + '\n';
}

/** A file name for a run's downloads, e.g. flexarm_a12_p110_m0.03. */
export function runFileStem(scenario) {
  const c = scenario?.controller ?? {};
  const p = scenario?.plant ?? {};
  const parts = ['flexarm'];
  if (c.outer_pole != null) parts.push(`a${c.outer_pole}`);
  if (c.inner_pole != null) parts.push(`p${c.inner_pole}`);
  if (p.tip_mass != null) parts.push(`m${p.tip_mass}`);
  return parts.join('_');
}
