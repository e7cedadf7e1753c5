// The pole map's heatmap: a metric over a grid of (x, y) cells (e.g. outer pole a, inner pole
// p) from POST /api/v1/map, with the stability boundary drawn between stable and unstable
// cells and the current design marked. A click picks the cell under the pointer.

import { prepareCanvas } from './canvas.js';

const CSS = { text: '#57606a', frame: '#d0d7de', boundary: '#cf222e', missing: '#d0d7de', marker: '#1f2328' };

// viridis, 9 stops (perceptually uniform, readable in grey)
const STOPS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
];

/** Colour of t in [0, 1] on the map's scale, as [r, g, b]. */
export function colorAt(t) {
  const u = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0)) * (STOPS.length - 1);
  const i = Math.min(STOPS.length - 2, Math.floor(u));
  const f = u - i;
  return STOPS[i].map((c, k) => Math.round(c + f * (STOPS[i + 1][k] - c)));
}

/**
 * The colour scale of a grid of values: {min, max, log}. Log when every finite value is
 * positive and they span more than two decades (errors, voltages).
 */
export function colorScale(rows) {
  let min = Infinity, max = -Infinity, allPos = true;
  for (const r of rows ?? []) {
    for (const v of r) {
      if (v == null || !Number.isFinite(v)) continue;
      min = Math.min(min, v);
      max = Math.max(max, v);
      if (v <= 0) allPos = false;
    }
  }
  if (!Number.isFinite(min)) return { min: 0, max: 1, log: false };
  const log = allPos && max / min > 100;
  return { min, max, log };
}

/** Position of v in [0, 1] on a scale. */
export function scalePos(scale, v) {
  if (v == null || !Number.isFinite(v)) return null;
  const { min, max, log } = scale;
  if (max === min) return 0.5;
  if (log) return (Math.log(v) - Math.log(min)) / (Math.log(max) - Math.log(min));
  return (v - min) / (max - min);
}

/** Cell edges of evenly spaced centres: [lo, hi] of the whole axis and the cell width. */
export function axisExtent(values) {
  const n = values.length;
  if (n === 0) return { lo: 0, hi: 1, step: 1 };
  const step = n > 1 ? (values[n - 1] - values[0]) / (n - 1) : Math.max(Math.abs(values[0]) * 0.1, 1);
  return { lo: values[0] - step / 2, hi: values[n - 1] + step / 2, step };
}

/** Index of the cell holding value v on an axis of evenly spaced centres (or -1). */
export function cellIndex(values, v) {
  const { lo, hi, step } = axisExtent(values);
  if (!(v >= lo && v <= hi)) return -1;
  return Math.min(values.length - 1, Math.max(0, Math.floor((v - lo) / step)));
}

/**
 * The stability boundary as cell-edge segments in index space: an edge between a stable and an
 * unstable neighbour. Returns [[x0, y0, x1, y1], ...] with x, y in cell units from the
 * lower-left corner (cell (i, j) spans x in [j, j + 1], y in [i, i + 1]).
 */
export function boundarySegments(stable) {
  const segs = [];
  const ny = stable?.length ?? 0;
  for (let i = 0; i < ny; i++) {
    const nx = stable[i].length;
    for (let j = 0; j < nx; j++) {
      const s = stable[i][j];
      if (j + 1 < nx && stable[i][j + 1] !== s) segs.push([j + 1, i, j + 1, i + 1]);
      if (i + 1 < ny && stable[i + 1][j] !== s) segs.push([j, i + 1, j + 1, i + 1]);
    }
  }
  return segs;
}

export class Heatmap {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {{onPick?: (cell: {x: number, y: number, i: number, j: number}) => void, onHover?: (text: string) => void}} opts
   */
  constructor(canvas, { onPick, onHover } = {}) {
    this.canvas = canvas;
    this.data = null;
    this.metric = null;
    this.marker = null;
    this.labels = { x: 'x', y: 'y', metric: '' };
    this.onPick = onPick;
    this.onHover = onHover;
    this._box = null;
    canvas.addEventListener('click', (e) => {
      const cell = this.cellAtEvent(e);
      if (cell && this.onPick) this.onPick(cell);
    });
    canvas.addEventListener('mousemove', (e) => {
      if (!this.onHover) return;
      const cell = this.cellAtEvent(e);
      this.onHover(cell ? this.describe(cell) : '');
    });
    this._ro = new ResizeObserver(() => this.draw());
    this._ro.observe(canvas.parentElement);
  }

  /** data: the /api/v1/map response; metric: the key shown; labels: axis titles. */
  set(data, metric, labels) {
    this.data = data;
    this.metric = metric;
    if (labels) this.labels = labels;
    this.draw();
  }

  setMetric(metric, label) {
    this.metric = metric;
    if (label != null) this.labels = { ...this.labels, metric: label };
    this.draw();
  }

  /** The current design, {x, y} in axis units (drawn as a ring), or null. */
  setMarker(m) {
    this.marker = m;
    this.draw();
  }

  rows() {
    return this.data?.metrics?.[this.metric] ?? this.data?.spectral_radius ?? null;
  }

  describe(cell) {
    const v = this.rows()?.[cell.i]?.[cell.j];
    const st = this.data?.stable?.[cell.i]?.[cell.j];
    const f = (x) => (x == null || !Number.isFinite(x) ? '—' : Number(x.toPrecision(4)).toString());
    return `${this.labels.x} = ${f(cell.x)}, ${this.labels.y} = ${f(cell.y)}: ${this.labels.metric || this.metric} = ${f(v)}${st === false ? ' (unstable)' : ''}`;
  }

  /** The cell under a mouse event: {i, j, x, y} (x, y the cell's axis values) or null. */
  cellAtEvent(e) {
    const b = this._box;
    if (!b || !this.data) return null;
    const r = this.canvas.getBoundingClientRect();
    const px = e.clientX - r.left, py = e.clientY - r.top;
    if (px < b.L || px > b.L + b.pw || py < b.T || py > b.T + b.ph) return null;
    const xv = b.xlo + ((px - b.L) / b.pw) * (b.xhi - b.xlo);
    const yv = b.yhi - ((py - b.T) / b.ph) * (b.yhi - b.ylo);
    const j = cellIndex(this.data.x, xv), i = cellIndex(this.data.y, yv);
    if (i < 0 || j < 0) return null;
    return { i, j, x: this.data.x[j], y: this.data.y[i] };
  }

  /** Pixel centre of cell (i, j) in CSS pixels of the canvas (for tests and tooltips). */
  cellCenter(i, j) {
    const b = this._box;
    if (!b || !this.data) return null;
    const X = (x) => b.L + ((x - b.xlo) / (b.xhi - b.xlo)) * b.pw;
    const Y = (y) => b.T + ((b.yhi - y) / (b.yhi - b.ylo)) * b.ph;
    return { x: X(this.data.x[j]), y: Y(this.data.y[i]) };
  }

  draw() {
    const surface = prepareCanvas(this.canvas, 320);
    if (!surface) return;
    const { g, w, h } = surface;
    const d = this.data;
    const rows = this.rows();
    if (!d || !rows) {
      this._box = null;
      g.fillStyle = CSS.text;
      g.fillText('Compute a map: the metric over a grid of (a, p).', 12, 20);
      return;
    }
    const L = 52, R = 74, T = 10, B = 34;
    const pw = Math.max(10, w - L - R), ph = Math.max(10, h - T - B);
    const xe = axisExtent(d.x), ye = axisExtent(d.y);
    this._box = { L, T, pw, ph, xlo: xe.lo, xhi: xe.hi, ylo: ye.lo, yhi: ye.hi };
    const X = (x) => L + ((x - xe.lo) / (xe.hi - xe.lo)) * pw;
    const Y = (y) => T + ((ye.hi - y) / (ye.hi - ye.lo)) * ph;
    const scale = colorScale(rows);
    this.scale = scale;
    const ny = d.y.length, nx = d.x.length;
    const cw = pw / nx, ch = ph / ny;
    for (let i = 0; i < ny; i++) {
      for (let j = 0; j < nx; j++) {
        const t = scalePos(scale, rows[i]?.[j]);
        if (t == null) g.fillStyle = CSS.missing;
        else {
          const [r, gg, b] = colorAt(t);
          g.fillStyle = `rgb(${r},${gg},${b})`;
        }
        // +0.5 px overlap hides seams between cells
        g.fillRect(L + j * cw, T + (ny - 1 - i) * ch, cw + 0.5, ch + 0.5);
        if (d.stable?.[i]?.[j] === false) {
          // unstable cells: hatched, so the region reads without the colour
          g.save();
          g.strokeStyle = 'rgba(255,255,255,0.55)';
          g.lineWidth = 1;
          g.beginPath();
          const x0 = L + j * cw, y0 = T + (ny - 1 - i) * ch;
          g.moveTo(x0, y0 + ch);
          g.lineTo(x0 + cw, y0);
          g.stroke();
          g.restore();
        }
      }
    }
    // the stability boundary
    g.strokeStyle = CSS.boundary;
    g.lineWidth = 2.5;
    g.beginPath();
    for (const [x0, y0, x1, y1] of boundarySegments(d.stable)) {
      g.moveTo(L + x0 * cw, T + ph - y0 * ch);
      g.lineTo(L + x1 * cw, T + ph - y1 * ch);
    }
    g.stroke();
    // the current design
    const m = this.marker;
    if (m && Number.isFinite(m.x) && Number.isFinite(m.y)) {
      const mx = X(m.x), my = Y(m.y);
      if (mx >= L && mx <= L + pw && my >= T && my <= T + ph) {
        g.lineWidth = 2;
        g.strokeStyle = '#fff';
        g.beginPath(); g.arc(mx, my, 7, 0, 2 * Math.PI); g.stroke();
        g.strokeStyle = CSS.marker;
        g.lineWidth = 1.5;
        g.beginPath(); g.arc(mx, my, 8.5, 0, 2 * Math.PI); g.stroke();
        g.beginPath(); g.moveTo(mx - 3, my); g.lineTo(mx + 3, my); g.moveTo(mx, my - 3); g.lineTo(mx, my + 3); g.stroke();
      }
    }
    // frame, ticks, labels
    g.strokeStyle = CSS.frame; g.lineWidth = 1; g.strokeRect(L, T, pw, ph);
    g.fillStyle = CSS.text;
    g.textAlign = 'center'; g.textBaseline = 'top';
    for (const v of ticks(xe.lo, xe.hi, 6)) g.fillText(fmt(v), X(v), T + ph + 4);
    g.fillText(this.labels.x, L + pw / 2, T + ph + 18);
    g.textAlign = 'right'; g.textBaseline = 'middle';
    for (const v of ticks(ye.lo, ye.hi, 5)) g.fillText(fmt(v), L - 4, Y(v));
    g.save();
    g.translate(12, T + ph / 2);
    g.rotate(-Math.PI / 2);
    g.textAlign = 'center';
    g.fillText(this.labels.y, 0, 0);
    g.restore();
    // colour bar
    const bx = L + pw + 14, bw = 12;
    for (let k = 0; k < ph; k++) {
      const [r, gg, b] = colorAt(1 - k / ph);
      g.fillStyle = `rgb(${r},${gg},${b})`;
      g.fillRect(bx, T + k, bw, 1.5);
    }
    g.strokeStyle = CSS.frame; g.strokeRect(bx, T, bw, ph);
    g.fillStyle = CSS.text; g.textAlign = 'left'; g.textBaseline = 'middle';
    g.fillText(fmt(scale.max), bx + bw + 3, T + 5);
    g.fillText(fmt(scale.min), bx + bw + 3, T + ph - 5);
    if (scale.log) g.fillText('log', bx + bw + 3, T + ph / 2);
  }
}

function ticks(lo, hi, target) {
  const span = hi - lo;
  if (!(span > 0)) return [];
  const raw = span / target;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const f = raw / mag;
  const step = (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}

function fmt(v) {
  if (v == null || !Number.isFinite(v)) return '—';
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 1e4 || a < 1e-2) return v.toExponential(1).replace('e+', 'e').replace('-', '\u2212');
  return String(Number(v.toPrecision(3))).replace('-', '\u2212');
}
