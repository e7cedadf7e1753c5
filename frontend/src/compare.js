// Comparing noisy traces: two noisy voltages drawn raw overlap into one band. In "envelope" mode
// each trace (this run, its ideal twin, the baseline) is drawn as its min/max band per pixel
// column (light, the trace's colour) with its 20 ms centred mean as the line on top, so two
// runs stay two bands with two lines. Pure helpers (tested against brute force) plus the two
// hooks plots.js calls: `compareData` (the data uPlot gets), `drawEnvelopes` (drawClear) and
// `yRange` (the y scale, widened so the bands fit).

import uPlot from 'uplot';

/** Window of the centred moving mean drawn as the line in envelope mode [s]. */
export const MEAN_WINDOW_S = 0.02;
/** Sources that get an envelope (not the reference lines, not the voltage limits). */
const NOISY_SOURCES = new Set(['live', 'ideal', 'base']);

export const compare = { mode: /** @type {'raw' | 'envelope'} */ ('raw') };

/** Finite number or null (uPlot's gap). */
function val(v) {
  return v != null && Number.isFinite(v) ? v : null;
}

/**
 * Centred moving mean over `w` samples (odd; the ends use what the window holds), skipping
 * gaps (null / non-finite stay gaps). O(n) with running sums.
 * @param {ArrayLike<number | null>} y
 * @param {number} w
 * @returns {Float64Array | (number | null)[]}
 */
export function movingMean(y, w) {
  const n = y.length;
  const h = Math.max(0, Math.floor(w / 2));
  let gaps = false;
  const sum = new Float64Array(n + 1);
  const cnt = new Uint32Array(n + 1);
  for (let i = 0; i < n; i++) {
    const v = val(y[i]);
    if (v == null) gaps = true;
    sum[i + 1] = sum[i] + (v ?? 0);
    cnt[i + 1] = cnt[i] + (v == null ? 0 : 1);
  }
  const out = gaps ? new Array(n) : new Float64Array(n);
  for (let i = 0; i < n; i++) {
    if (gaps && val(y[i]) == null) {
      out[i] = null;
      continue;
    }
    const a = Math.max(0, i - h);
    const b = Math.min(n, i + h + 1);
    out[i] = (sum[b] - sum[a]) / (cnt[b] - cnt[a]);
  }
  return out;
}

/**
 * Min and max of `ys` per column: `cols` equal columns over [x0, x1], sample i in column
 * floor((xs[i] - x0) / (x1 - x0) * cols) (x1 itself in the last one); samples outside [x0, x1]
 * and gaps are skipped; an empty column has NaN. One pass over the samples in range (xs
 * ascending: binary search for the first).
 * @param {ArrayLike<number>} xs
 * @param {ArrayLike<number | null>} ys
 * @returns {{lo: Float64Array, hi: Float64Array}}
 */
export function envelope(xs, ys, x0, x1, cols) {
  const lo = new Float64Array(cols).fill(NaN);
  const hi = new Float64Array(cols).fill(NaN);
  const n = Math.min(xs.length, ys.length);
  if (!(cols > 0) || !(x1 > x0) || n === 0) return { lo, hi };
  let a = 0;
  let b = n;
  while (a < b) {
    const m = (a + b) >> 1;
    if (xs[m] < x0) a = m + 1;
    else b = m;
  }
  const span = x1 - x0;
  for (let i = a; i < n; i++) {
    const x = xs[i];
    if (x > x1) break;
    const v = val(ys[i]);
    if (v == null) continue;
    let c = Math.floor(((x - x0) / span) * cols);
    if (c >= cols) c = cols - 1;
    if (!(v >= lo[c])) lo[c] = v; // NaN start: the first value wins
    if (!(v <= hi[c])) hi[c] = v;
  }
  return { lo, hi };
}

/** Samples in the mean window for a sample time `dt` (odd, at least 3). */
export function windowSamples(dt, seconds = MEAN_WINDOW_S) {
  if (!(dt > 0)) return 3;
  const w = Math.max(3, Math.round(seconds / dt));
  return w % 2 ? w : w + 1;
}

// --- the hooks of plots.js ---------------------------------------------------------------

const raw = new WeakMap(); // uPlot -> {spec, d}: what the envelopes are drawn from

/**
 * The data uPlot draws for one plot: as given in raw mode; in envelope mode each noisy
 * series replaced by its centred moving mean (the raw data kept for the bands).
 * @param {any} u  the uPlot instance
 * @param {{series: {src: string}[]}} spec
 * @param {any[]} d  [x, y1, y2, ...]
 */
export function compareData(u, spec, d) {
  if (compare.mode !== 'envelope' || !d[0] || d[0].length < 3) {
    raw.delete(u);
    return d;
  }
  let lo = Infinity;
  let hi = -Infinity;
  d.forEach((y, i) => {
    if (i === 0 || !NOISY_SOURCES.has(spec.series[i - 1].src)) return;
    for (let k = 0; k < y.length; k++) {
      const v = y[k];
      if (v == null || !Number.isFinite(v)) continue;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  });
  raw.set(u, { spec, d, lo, hi });
  const x = d[0];
  const w = windowSamples(x[1] - x[0]);
  return d.map((y, i) => (i > 0 && NOISY_SOURCES.has(spec.series[i - 1].src) && y.length ? movingMean(y, w) : y));
}

/**
 * The y scale's range: uPlot's default, widened in envelope mode to the raw traces' extent.
 * @returns {[number, number]}
 */
export function yRange(u, min, max) {
  const r = compare.mode === 'envelope' ? raw.get(u) : null;
  if (r && r.lo <= r.hi) {
    min = min == null ? r.lo : Math.min(min, r.lo);
    max = max == null ? r.hi : Math.max(max, r.hi);
  }
  return min == null ? [null, null] : /** @type {[number, number]} */ (uPlot.rangeNum(min, max, 0.1, true));
}

function withAlpha(color, alpha) {
  const m = /^#([0-9a-f]{6})$/i.exec(color ?? '');
  if (!m) return color;
  const n = parseInt(m[1], 16);
  return `rgba(${n >> 16}, ${(n >> 8) & 255}, ${n & 255}, ${alpha})`;
}

/** drawClear hook: the min/max bands, behind the lines (nothing in raw mode). */
export function drawEnvelopes(u) {
  const r = raw.get(u);
  if (!r || compare.mode !== 'envelope') return;
  const { spec, d } = r;
  const { left, top, width, height } = u.bbox;
  const sx = u.scales.x;
  if (sx.min == null || !(width > 0)) return;
  const cols = Math.max(1, Math.round(width / (devicePixelRatio || 1)));
  const colW = width / cols;
  const ctx = u.ctx;
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, width, height);
  ctx.clip();
  spec.series.forEach((s, i) => {
    const y = d[i + 1];
    if (!NOISY_SOURCES.has(s.src) || !y || !y.length || !u.series[i + 1].show) return;
    const { lo, hi } = envelope(d[0], y, sx.min, sx.max, cols);
    ctx.fillStyle = withAlpha(s.stroke, 0.22);
    // one polygon per run of non-empty columns: the top edge forward, the bottom edge back
    let c = 0;
    while (c < cols) {
      while (c < cols && Number.isNaN(lo[c])) c++;
      const start = c;
      while (c < cols && !Number.isNaN(lo[c])) c++;
      if (c === start) continue;
      ctx.beginPath();
      for (let k = start; k < c; k++) {
        const py = u.valToPos(hi[k], 'y', true);
        ctx.lineTo(left + k * colW, py);
        ctx.lineTo(left + (k + 1) * colW, py);
      }
      for (let k = c - 1; k >= start; k--) {
        const py = u.valToPos(lo[k], 'y', true);
        ctx.lineTo(left + (k + 1) * colW, py);
        ctx.lineTo(left + k * colW, py);
      }
      ctx.closePath();
      ctx.fill();
    }
  });
  ctx.restore();
}

/**
 * The "Traces: raw / envelope" switch above the plots (radio buttons, keyboard-operable).
 * @param {HTMLElement} host
 * @param {(mode: 'raw' | 'envelope') => void} onChange
 */
export function mountTraceToggle(host, onChange) {
  const box = document.createElement('fieldset');
  box.className = 'trace-mode';
  box.dataset.traceMode = '';
  box.innerHTML = `<legend>Traces</legend>
    <label><input type="radio" name="trace_mode" value="raw" checked /> raw</label>
    <label><input type="radio" name="trace_mode" value="envelope" /> envelope: min/max band + ${MEAN_WINDOW_S * 1000} ms mean</label>
    <span class="muted small" data-trace-help>for noisy runs: two voltages stay two bands with two lines</span>`;
  host.prepend(box);
  for (const inp of /** @type {NodeListOf<HTMLInputElement>} */ (box.querySelectorAll('input'))) {
    inp.addEventListener('change', () => {
      if (inp.checked) setTraceMode(/** @type {'raw' | 'envelope'} */ (inp.value), onChange);
    });
  }
  return box;
}

/**
 * Set the mode (from the switch or a share link) and redraw through `onChange`.
 * @param {string} mode
 * @param {(mode: 'raw' | 'envelope') => void} [onChange]
 */
export function setTraceMode(mode, onChange = (_m) => {}) {
  compare.mode = mode === 'envelope' ? 'envelope' : 'raw';
  for (const inp of /** @type {NodeListOf<HTMLInputElement>} */ (document.querySelectorAll('input[name="trace_mode"]'))) {
    inp.checked = inp.value === compare.mode;
  }
  onChange(compare.mode);
}
