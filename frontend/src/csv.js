// CSV export of a run, built in the browser from the received arrays (SPEC 4 column order).

import { SIGNALS } from './runbuffer.js';

function fmt(v) {
  if (!Number.isFinite(v)) return '';
  return String(v); // shortest round-trip representation
}

/** CSV text: a header row `t,theta_t_ref,...` then one row per received sample. */
export function buildCsv(buf) {
  const n = buf.filled;
  const cols = SIGNALS.map((s) => buf.data[s]);
  const lines = new Array(n + 1);
  lines[0] = SIGNALS.join(',');
  for (let i = 0; i < n; i++) {
    let row = fmt(cols[0][i]);
    for (let c = 1; c < cols.length; c++) row += ',' + fmt(cols[c][i]);
    lines[i + 1] = row;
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
