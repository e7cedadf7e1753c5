// Number, polynomial and metric formatting (pure).

const SUP = { 0: '⁰', 1: '¹', 2: '²', 3: '³', 4: '⁴', 5: '⁵', 6: '⁶', 7: '⁷', 8: '⁸', 9: '⁹' };
const MINUS = '\u2212';

function trimZeros(s) {
  if (!s.includes('.') || s.includes('e')) return s;
  return s.replace(/\.?0+$/, '');
}

/** A controller coefficient as the paper prints them: 1.044, 27.82, 424.85, 1.08e3, 2.40e6. */
export function fmtCoef(x) {
  if (!Number.isFinite(x)) return String(x);
  const a = Math.abs(x);
  if (a === 0) return '0';
  let t;
  if (a >= 1000 || a < 0.01) t = x.toExponential(2).replace('e+', 'e');
  else if (a >= 10) t = trimZeros(x.toFixed(2));
  else if (a >= 1) t = trimZeros(x.toFixed(3));
  else t = trimZeros(x.toPrecision(4));
  return t.replaceAll('-', MINUS);
}

/** A general number for readouts: 4 significant digits, exponent form when tiny or huge. */
export function fmtNum(x, digits = 4) {
  if (x === null || x === undefined) return '—';
  if (typeof x === 'boolean') return x ? 'yes' : 'no';
  if (!Number.isFinite(x)) return x > 0 ? '∞' : x < 0 ? `${MINUS}∞` : 'NaN';
  const a = Math.abs(x);
  if (a === 0) return '0';
  let s;
  if (a >= 1e5 || a < 1e-3) s = x.toExponential(digits - 2).replace('e+', 'e');
  else s = trimZeros(x.toPrecision(digits));
  return s.replaceAll('-', MINUS);
}

function sPower(k) {
  if (k === 0) return '';
  if (k === 1) return 's';
  return 's' + String(k).split('').map((d) => SUP[d]).join('');
}

/**
 * A polynomial with coefficients highest power first, e.g. [1.044, -27.82] -> "1.044 s − 27.82".
 * Trailing zero coefficients are factored out as a power of s: [1, 424.85, 0] -> "s (s + 424.85)".
 */
export function fmtPoly(coeffs) {
  const c = Array.from(coeffs ?? [], Number);
  // strip leading zeros
  while (c.length > 1 && c[0] === 0) c.shift();
  let k = 0;
  while (c.length > 1 && c[c.length - 1] === 0) {
    c.pop();
    k++;
  }
  const deg = c.length - 1;
  const terms = [];
  c.forEach((v, i) => {
    const p = deg - i;
    if (v === 0 && c.length > 1) return;
    const neg = v < 0;
    const mag = Math.abs(v);
    let body;
    if (p === 0) body = fmtCoef(mag);
    else if (Math.abs(mag - 1) < 1e-12) body = sPower(p);
    else body = `${fmtCoef(mag)} ${sPower(p)}`;
    if (terms.length === 0) terms.push((neg ? MINUS : '') + body);
    else terms.push(`${neg ? MINUS : '+'} ${body}`);
  });
  let rest = terms.join(' ');
  if (terms.length === 0) rest = '0';
  if (k === 0) return rest;
  if (deg === 0 && Math.abs(c[0] - 1) < 1e-12) return sPower(k);
  if (deg === 0) return `${rest} ${sPower(k)}`;
  return `${sPower(k)} (${rest})`;
}

function paren(s) {
  return s.includes(' ') ? `(${s})` : s;
}

/** A transfer function "num/den" as the paper writes (29) and (31). */
export function fmtTf(tf) {
  if (!tf || !tf.num || !tf.den) return '—';
  return `${paren(fmtPoly(tf.num))}/${paren(fmtPoly(tf.den))}`;
}

/** Metrics of SPEC 4, in display order; `lower` = lower is better (for the deltas). */
export const METRIC_DEFS = [
  { key: 'max_abs_error', label: 'Max |error|', unit: 'rad', lower: true },
  { key: 'rms_error', label: 'RMS error', unit: 'rad', lower: true },
  { key: 'final_error', label: 'Final error', unit: 'rad', lower: true },
  { key: 'overshoot', label: 'Overshoot', unit: '%', lower: true },
  { key: 'settling_time', label: 'Settling time (from move start)', unit: 's', lower: true },
  { key: 'settle_after_move', label: 'Settles after the move', unit: 's', lower: true },
  { key: 'residual_vibration', label: 'Residual vibration', unit: 'rad', lower: true },
  { key: 'max_deflection', label: 'Max beam deflection', unit: 'rad', lower: true },
  { key: 'model_valid', label: 'Within the beam model', unit: '', bool: true },
  { key: 'peak_voltage', label: 'Peak voltage', unit: 'V', lower: true },
  { key: 'rms_voltage_after_move', label: 'RMS voltage after the move', unit: 'V', lower: true },
  { key: 'saturated_fraction', label: 'Saturated', unit: '%', scale: 100, lower: true },
  { key: 'peak_torque', label: 'Peak torque', unit: 'N m', lower: true },
  { key: 'spectral_radius', label: 'Spectral radius', unit: '', lower: true },
  { key: 'omega0_estimate', label: 'ω0 estimate (adaptive)', unit: 'rad/s', neutral: true },
  { key: 'tip_mass_estimate', label: 'Tip mass estimate (adaptive)', unit: 'kg', neutral: true },
  { key: 'identified_at', label: 'Identified at (adaptive)', unit: 's', neutral: true },
  { key: 'stable', label: 'Linearised loop stable', unit: '', bool: true },
  { key: 'diverged', label: 'Diverged', unit: '', bool: true, invert: true },
];

/** The readout of one metric value. */
export function fmtMetric(def, v) {
  if (def.bool) return v === true ? 'yes' : v === false ? 'no' : '—';
  if (v === null || v === undefined) return def.key === 'settling_time' || def.key === 'settle_after_move' ? 'never' : '—';
  if (def.scale) return fmtNum(v * def.scale, 3);
  if (def.key === 'spectral_radius') return Number.isFinite(v) ? v.toFixed(4) : fmtNum(v);
  return fmtNum(v);
}

/**
 * The delta of a metric against the baseline: {text, cls} where cls is 'better', 'worse' or
 * 'same' (or '' when it cannot be compared).
 */
export function metricDelta(def, cur, base) {
  if (def.bool) {
    if (cur === base || cur == null || base == null) return { text: cur === base ? '=' : '', cls: 'same' };
    const good = def.invert ? !cur : cur;
    return { text: `was ${base ? 'yes' : 'no'}`, cls: good ? 'better' : 'worse' };
  }
  if (cur == null || base == null || !Number.isFinite(cur) || !Number.isFinite(base)) {
    if (cur == null && base == null) return { text: '=', cls: 'same' };
    return { text: `was ${fmtMetric(def, base)}`, cls: '' };
  }
  // an estimate is neither better nor worse than the baseline's
  if (def.neutral) return cur === base ? { text: '=', cls: 'same' } : { text: `was ${fmtMetric(def, base)}`, cls: '' };
  if (def.scale) {
    cur *= def.scale;
    base *= def.scale;
  }
  const d = cur - base;
  const scale = Math.max(Math.abs(cur), Math.abs(base));
  if (Math.abs(d) <= 1e-9 * Math.max(scale, 1e-300) || scale === 0) return { text: '=', cls: 'same' };
  const sign = d > 0 ? '+' : MINUS;
  let text = `${sign}${fmtNum(Math.abs(d), 3)}`;
  if (base !== 0) {
    const pct = (100 * d) / Math.abs(base);
    if (Math.abs(pct) < 1e4) text += ` (${pct > 0 ? '+' : MINUS}${Math.abs(pct).toFixed(Math.abs(pct) < 10 ? 1 : 0)} %)`;
  }
  const better = def.lower ? d < 0 : d > 0;
  return { text, cls: better ? 'better' : 'worse' };
}

/** A pole [re, im] as text. */
export function fmtPole([re, im]) {
  if (re == null) return '—';
  if (!im || Math.abs(im) < 1e-9 * Math.max(1, Math.abs(re))) return fmtNum(re);
  return `${fmtNum(re)} ${im < 0 ? MINUS : '+'} ${fmtNum(Math.abs(im))}j`;
}

/** A gain margin (ratio) in dB. */
export function gmDb(gm) {
  if (gm == null || !(gm > 0)) return null;
  return 20 * Math.log10(gm);
}

/** Tick labels: short, exponent form for tiny values (2e−4, 1.5e−4). */
export function tickLabel(v) {
  if (v == null) return '';
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a < 1e-3 || a >= 1e5) {
    const [m, e] = v.toExponential(2).split('e');
    return `${Number(m)}e${Number(e)}`.replaceAll('-', '\u2212');
  }
  return String(Number(v.toPrecision(4))).replaceAll('-', '\u2212');
}
