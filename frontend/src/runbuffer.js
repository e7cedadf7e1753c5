// Assembly of a streamed run into preallocated typed arrays (one Float64Array per signal).

/** The signals of SPEC 4, in SPEC order (the CSV column order too). */
export const SIGNALS = ['t', 'theta_t_ref', 'theta_t', 'theta_m_ref', 'theta_mr', 'theta_m', 'error', 'u', 'gamma'];

export class RunBuffer {
  /**
   * @param {number} n   samples announced by the `started` frame
   * @param {number} dt  sample time [s] (pre-fills t = k dt so the x axis spans the whole run)
   */
  constructor(n, dt, { id = null, scenario = null, design = null } = {}) {
    if (!Number.isInteger(n) || n < 0) throw new RangeError(`bad sample count ${n}`);
    this.n = n;
    this.dt = dt;
    this.id = id;
    this.scenario = scenario;
    this.design = design;
    this.metrics = null;
    this.filled = 0; // samples received contiguously from 0
    this.received = 0; // samples received in total
    this.hasGaps = false; // a null / non-finite value arrived (diverged run)
    this.done = false;
    this.data = {};
    for (const s of SIGNALS) this.data[s] = new Float64Array(n);
    if (dt > 0) {
      const t = this.data.t;
      for (let i = 0; i < n; i++) t[i] = i * dt;
    }
    this._have = new Uint8Array(n);
  }

  /** Write one `chunk` frame ({offset, t: [...], theta_t: [...], ...}). Returns the new `filled`. */
  append(chunk) {
    const offset = chunk.offset | 0;
    let len = 0;
    for (const s of SIGNALS) {
      const arr = chunk[s];
      if (arr && arr.length > len) len = arr.length;
    }
    if (offset < 0 || offset >= this.n) return this.filled;
    len = Math.min(len, this.n - offset);
    for (const s of SIGNALS) {
      const arr = chunk[s];
      if (!arr) continue;
      const dst = this.data[s];
      const m = Math.min(arr.length, len);
      for (let i = 0; i < m; i++) {
        const v = arr[i];
        if (v === null || v === undefined || !Number.isFinite(v)) {
          dst[offset + i] = NaN;
          if (s !== 't') this.hasGaps = true;
        } else {
          dst[offset + i] = v;
        }
      }
    }
    const have = this._have;
    for (let i = 0; i < len; i++) {
      if (!have[offset + i]) {
        have[offset + i] = 1;
        this.received++;
      }
    }
    while (this.filled < this.n && have[this.filled]) this.filled++;
    return this.filled;
  }

  /** A signal's received part (a view, no copy); with gaps, a plain array with nulls for uPlot. */
  view(signal) {
    const a = this.data[signal].subarray(0, this.filled);
    return this.hasGaps ? toNullable(a) : a;
  }

  /** The whole signal (length n) as uPlot data. */
  full(signal) {
    return this.hasGaps ? toNullable(this.data[signal]) : this.data[signal];
  }

  get complete() {
    return this.filled === this.n;
  }
}

function toNullable(a) {
  const out = new Array(a.length);
  for (let i = 0; i < a.length; i++) out[i] = Number.isFinite(a[i]) ? a[i] : null;
  return out;
}

/** A RunBuffer from a whole /api/v1/simulate response (the ideal run). */
export function bufferFromResponse(resp, meta = {}) {
  const n = resp.t.length;
  const dt = n > 1 ? resp.t[1] - resp.t[0] : 0;
  const buf = new RunBuffer(n, dt, meta);
  const chunk = { offset: 0 };
  for (const s of SIGNALS) chunk[s] = resp[s];
  buf.append(chunk);
  buf.metrics = resp.metrics ?? null;
  buf.done = true;
  return buf;
}

/** A frozen copy of the received part of a run (for the baseline). */
export function snapshot(buf) {
  const out = new RunBuffer(buf.filled, buf.dt, { id: buf.id, scenario: buf.scenario, design: buf.design });
  for (const s of SIGNALS) out.data[s].set(buf.data[s].subarray(0, buf.filled));
  out._have.fill(1);
  out.filled = out.received = buf.filled;
  out.hasGaps = buf.hasGaps;
  out.metrics = buf.metrics ? { ...buf.metrics } : null;
  out.done = true;
  return out;
}

/**
 * Linear interpolation of (xs, ys) onto `xq` (all ascending); NaN outside [xs[0], xs[end]].
 * Used to overlay a baseline run whose time grid differs from the current one.
 */
export function resample(xs, ys, xq) {
  const out = new Float64Array(xq.length);
  const n = xs.length;
  if (n === 0) return out.fill(NaN);
  let j = 0;
  for (let i = 0; i < xq.length; i++) {
    const x = xq[i];
    if (x < xs[0] - 1e-12 || x > xs[n - 1] + 1e-12) {
      out[i] = NaN;
      continue;
    }
    while (j < n - 2 && xs[j + 1] < x) j++;
    if (n === 1) {
      out[i] = ys[0];
      continue;
    }
    const x0 = xs[j];
    const x1 = xs[j + 1];
    const w = x1 > x0 ? Math.min(1, Math.max(0, (x - x0) / (x1 - x0))) : 0;
    out[i] = ys[j] + w * (ys[j + 1] - ys[j]);
  }
  return out;
}

/** True when two runs share the same time grid (same n and dt): no resampling needed. */
export function sameGrid(a, b) {
  return a.n === b.n && Math.abs(a.dt - b.dt) <= 1e-12;
}
