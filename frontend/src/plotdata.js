// What each time plot shows (the paper's Figs. 5-8) and how its uPlot data is assembled (pure).

import { sameGrid, resample, SIGNALS } from './runbuffer.js';

export const COLORS = {
  live: '#1f6feb',
  ref: '#24292f',
  ideal: '#e8590c',
  base: '#8250df',
  inner: '#2da44e',
  limit: '#cf222e',
};

/**
 * Series: src is 'live' (the streamed run), 'ideal' (no friction, perfect sensors), 'base' (the
 * pinned baseline), 'limit+' / 'limit-' (the voltage limit lines).
 */
export const TIME_PLOTS = [
  {
    key: 'tip', title: 'Tip angle', fig: 'Fig. 5', unit: 'rad',
    series: [
      { src: 'live', signal: 'theta_t_ref', label: 'θt* ref.', stroke: COLORS.ref, width: 1.25, dash: [5, 4] },
      { src: 'ideal', signal: 'theta_t', label: 'θt ideal', stroke: COLORS.ideal, width: 1.25 },
      { src: 'base', signal: 'theta_t', label: 'θt baseline', stroke: COLORS.base, width: 1.5, dash: [6, 4] },
      { src: 'live', signal: 'theta_t', label: 'θt', stroke: COLORS.live, width: 2 },
    ],
  },
  {
    key: 'error', title: 'Tracking error θt* − θt', fig: 'Fig. 6', unit: 'rad',
    series: [
      { src: 'ideal', signal: 'error', label: 'ideal', stroke: COLORS.ideal, width: 1.25 },
      { src: 'base', signal: 'error', label: 'baseline', stroke: COLORS.base, width: 1.5, dash: [6, 4] },
      { src: 'live', signal: 'error', label: 'error', stroke: COLORS.live, width: 1.75 },
    ],
  },
  {
    key: 'voltage', title: 'Motor voltage u', fig: 'Fig. 7', unit: 'V',
    series: [
      { src: 'limit+', signal: 'u', label: '+u_max', stroke: COLORS.limit, width: 1, dash: [3, 3] },
      { src: 'limit-', signal: 'u', label: '−u_max', stroke: COLORS.limit, width: 1, dash: [3, 3] },
      { src: 'ideal', signal: 'u', label: 'ideal', stroke: COLORS.ideal, width: 1.25 },
      { src: 'base', signal: 'u', label: 'baseline', stroke: COLORS.base, width: 1.5, dash: [6, 4] },
      { src: 'live', signal: 'u', label: 'u', stroke: COLORS.live, width: 1.5 },
    ],
  },
  {
    key: 'motor', title: 'Motor angle θm', fig: 'Fig. 8(a)', unit: 'rad',
    series: [
      { src: 'live', signal: 'theta_m_ref', label: 'θm*', stroke: COLORS.ref, width: 1.25, dash: [5, 4] },
      { src: 'live', signal: 'theta_mr', label: 'θmr* (inner ref.)', stroke: COLORS.inner, width: 1.25 },
      { src: 'ideal', signal: 'theta_m', label: 'θm ideal', stroke: COLORS.ideal, width: 1.25 },
      { src: 'base', signal: 'theta_m', label: 'θm baseline', stroke: COLORS.base, width: 1.5, dash: [6, 4] },
      { src: 'live', signal: 'theta_m', label: 'θm', stroke: COLORS.live, width: 1.75 },
    ],
  },
  {
    key: 'torque', title: 'Hub (coupling) torque Γ', fig: 'Fig. 8(b)', unit: 'N m',
    series: [
      { src: 'ideal', signal: 'gamma', label: 'Γ ideal', stroke: COLORS.ideal, width: 1.25 },
      { src: 'base', signal: 'gamma', label: 'Γ baseline', stroke: COLORS.base, width: 1.5, dash: [6, 4] },
      { src: 'live', signal: 'gamma', label: 'Γ', stroke: COLORS.live, width: 1.75 },
    ],
  },
];

function nullable(a) {
  let bad = false;
  for (let i = 0; i < a.length; i++) {
    if (!Number.isFinite(a[i])) {
      bad = true;
      break;
    }
  }
  if (!bad) return a;
  return Array.from(a, (v) => (Number.isFinite(v) ? v : null));
}

/** The baseline's signals on the current run's time grid (resampled when the grids differ). */
export function baselineOnGrid(baseline, current) {
  if (!baseline || !current) return null;
  const out = {};
  if (sameGrid(baseline, current)) {
    for (const s of SIGNALS) out[s] = nullable(baseline.data[s].subarray(0, baseline.filled));
  } else {
    const xs = baseline.data.t.subarray(0, baseline.filled);
    for (const s of SIGNALS) out[s] = nullable(resample(xs, baseline.data[s].subarray(0, baseline.filled), current.data.t));
  }
  return out;
}

/** The ideal run's signals when it lives on the current grid (else none). */
export function idealOnGrid(ideal, current) {
  if (!ideal || !current || !sameGrid(ideal, current)) return null;
  const out = {};
  for (const s of SIGNALS) out[s] = ideal.full(s);
  return out;
}

const EMPTY = new Float64Array(0);

/**
 * uPlot data ([x, y1, y2, ...]) of one plot. x spans the whole run (t = k dt is known from
 * `started`), the live series only their received part, so the plot fills from the left.
 * ctx: {current: RunBuffer, ideal: {sig: array}|null, base: {sig: array}|null, limit: {pos, neg}|null}
 */
export function plotData(spec, ctx) {
  const cur = ctx.current;
  if (!cur) return [EMPTY, ...spec.series.map(() => EMPTY)];
  const out = [cur.data.t];
  for (const s of spec.series) {
    switch (s.src) {
      case 'live':
        out.push(cur.view(s.signal));
        break;
      case 'ideal':
        out.push(ctx.ideal ? ctx.ideal[s.signal] : EMPTY);
        break;
      case 'base':
        out.push(ctx.base ? ctx.base[s.signal] : EMPTY);
        break;
      case 'limit+':
        out.push(ctx.limit ? ctx.limit.pos : EMPTY);
        break;
      case 'limit-':
        out.push(ctx.limit ? ctx.limit.neg : EMPTY);
        break;
      default:
        out.push(EMPTY);
    }
  }
  return out;
}

/** Constant ±u_max lines on an n-sample grid. */
export function limitLines(n, umax) {
  return { pos: new Float64Array(n).fill(umax), neg: new Float64Array(n).fill(-umax) };
}
