// A small canvas pole map: design poles (×) and the true sampled loop's poles (○), in the
// s-plane (log(z)/Ts) or the z-plane (with the unit circle).

import { prepareCanvas } from './canvas.js';

const CSS = { grid: '#eaeef2', axis: '#8c959f', text: '#57606a', design: '#1f6feb', dsgInner: '#2da44e', truth: '#cf222e', stable: 'rgba(45,164,78,0.06)', unstable: 'rgba(207,34,46,0.06)' };

function niceStep(span, target = 6) {
  const raw = span / target;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const f = raw / mag;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
}

export function finitePoles(list) {
  return (list ?? []).filter((p) => p && Number.isFinite(p[0]) && Number.isFinite(p[1]));
}

/** z = exp(s Ts) of a list of [re, im] s-plane poles. */
export function toZ(list, ts) {
  return finitePoles(list).map(([re, im]) => {
    const r = Math.exp(re * ts);
    return [r * Math.cos(im * ts), r * Math.sin(im * ts)];
  });
}

/** Axis limits that hold every point with a margin, square-ish aspect not enforced. */
export function poleBounds(groups, { zPlane = false } = {}) {
  let xmin = Infinity, xmax = -Infinity, ymin = Infinity, ymax = -Infinity;
  for (const g of groups) {
    for (const [x, y] of g) {
      xmin = Math.min(xmin, x); xmax = Math.max(xmax, x);
      ymin = Math.min(ymin, y); ymax = Math.max(ymax, y);
    }
  }
  if (zPlane) {
    xmin = Math.min(xmin, -1.05); xmax = Math.max(xmax, 1.05);
    ymin = Math.min(ymin, -1.05); ymax = Math.max(ymax, 1.05);
  } else {
    if (!Number.isFinite(xmin)) { xmin = -10; xmax = 1; ymin = -1; ymax = 1; }
    xmax = Math.max(xmax, 0);
    const yabs = Math.max(Math.abs(ymin), Math.abs(ymax), 0.1 * (xmax - xmin), 1);
    ymin = -yabs; ymax = yabs;
  }
  const px = 0.08 * (xmax - xmin || 1);
  const py = 0.1 * (ymax - ymin || 1);
  return { xmin: xmin - px, xmax: xmax + px, ymin: ymin - py, ymax: ymax + py };
}

export class PoleMap {
  constructor(canvas) {
    this.canvas = canvas;
    this.data = null;
    this.zPlane = false;
    this._ro = new ResizeObserver(() => this.draw());
    this._ro.observe(canvas.parentElement);
  }

  /** data: the `poles` object of /api/v1/analysis, plus ts (sample time). */
  set(data, ts) {
    this.data = data;
    this.ts = ts;
    this.draw();
  }

  setPlane(z) {
    this.zPlane = z;
    this.draw();
  }

  draw() {
    const surface = prepareCanvas(this.canvas, 300);
    if (!surface) return;
    const { g, w, h } = surface;
    const d = this.data;
    const outer = d ? finitePoles(d.outer_design) : [];
    const inner = d ? finitePoles(d.inner_design) : [];
    const truth = d ? finitePoles(this.zPlane ? d.sampled_true_z : d.sampled_true_s) : [];
    const od = this.zPlane ? toZ(outer, this.ts) : outer;
    const id = this.zPlane ? toZ(inner, this.ts) : inner;
    const b = poleBounds([od, id, truth], { zPlane: this.zPlane });
    const L = 48, R = 10, T = 10, B = 28;
    const pw = w - L - R, ph = h - T - B;
    if (this.zPlane) {
      // equal scales: the unit circle is a circle
      const k = Math.max((b.xmax - b.xmin) / pw, (b.ymax - b.ymin) / ph);
      const cx = (b.xmax + b.xmin) / 2, cy = (b.ymax + b.ymin) / 2;
      b.xmin = cx - (k * pw) / 2; b.xmax = cx + (k * pw) / 2;
      b.ymin = cy - (k * ph) / 2; b.ymax = cy + (k * ph) / 2;
    }
    const X = (x) => L + ((x - b.xmin) / (b.xmax - b.xmin)) * pw;
    const Y = (y) => T + ((b.ymax - y) / (b.ymax - b.ymin)) * ph;
    // stability region
    g.save();
    g.beginPath(); g.rect(L, T, pw, ph); g.clip();
    if (this.zPlane) {
      g.fillStyle = CSS.unstable; g.fillRect(L, T, pw, ph);
      g.fillStyle = '#fff';
      g.beginPath(); g.ellipse(X(0), Y(0), X(1) - X(0), Y(0) - Y(1), 0, 0, 2 * Math.PI); g.fill();
      g.fillStyle = CSS.stable; g.fill();
    } else {
      g.fillStyle = CSS.stable; g.fillRect(L, T, Math.max(0, X(0) - L), ph);
      g.fillStyle = CSS.unstable; g.fillRect(X(0), T, L + pw - X(0), ph);
    }
    // grid
    g.strokeStyle = CSS.grid; g.lineWidth = 1; g.fillStyle = CSS.text;
    const sx = niceStep(b.xmax - b.xmin), sy = niceStep(b.ymax - b.ymin, 4);
    for (let x = Math.ceil(b.xmin / sx) * sx; x <= b.xmax; x += sx) {
      g.beginPath(); g.moveTo(X(x), T); g.lineTo(X(x), T + ph); g.stroke();
    }
    for (let y = Math.ceil(b.ymin / sy) * sy; y <= b.ymax; y += sy) {
      g.beginPath(); g.moveTo(L, Y(y)); g.lineTo(L + pw, Y(y)); g.stroke();
    }
    g.strokeStyle = CSS.axis;
    g.beginPath(); g.moveTo(X(0), T); g.lineTo(X(0), T + ph); g.moveTo(L, Y(0)); g.lineTo(L + pw, Y(0)); g.stroke();
    if (this.zPlane) {
      g.setLineDash([4, 3]);
      g.beginPath(); g.ellipse(X(0), Y(0), X(1) - X(0), Y(0) - Y(1), 0, 0, 2 * Math.PI); g.stroke();
      g.setLineDash([]);
    }
    // poles
    const cross = (p, color) => {
      const x = X(p[0]), y = Y(p[1]), r = 5;
      g.strokeStyle = color; g.lineWidth = 2;
      g.beginPath(); g.moveTo(x - r, y - r); g.lineTo(x + r, y + r); g.moveTo(x - r, y + r); g.lineTo(x + r, y - r); g.stroke();
    };
    const ring = (p, color) => {
      g.strokeStyle = color; g.lineWidth = 1.75;
      g.beginPath(); g.arc(X(p[0]), Y(p[1]), 6, 0, 2 * Math.PI); g.stroke();
    };
    od.forEach((p) => cross(p, CSS.design));
    id.forEach((p) => cross(p, CSS.dsgInner));
    truth.forEach((p) => ring(p, CSS.truth));
    g.restore();
    // frame and labels
    g.strokeStyle = '#d0d7de'; g.lineWidth = 1; g.strokeRect(L, T, pw, ph);
    g.fillStyle = CSS.text; g.textAlign = 'center'; g.textBaseline = 'top';
    for (let x = Math.ceil(b.xmin / sx) * sx; x <= b.xmax; x += sx) g.fillText(fmtTick(x), X(x), T + ph + 4);
    g.textAlign = 'right'; g.textBaseline = 'middle';
    for (let y = Math.ceil(b.ymin / sy) * sy; y <= b.ymax; y += sy) g.fillText(fmtTick(y), L - 4, Y(y));
    g.textAlign = 'left'; g.textBaseline = 'top';
    g.fillText(this.zPlane ? 'Im z' : 'Im s [rad/s]', L + 4, T + 2);
    g.textAlign = 'right'; g.textBaseline = 'bottom';
    g.fillText(this.zPlane ? 'Re z' : 'Re s [1/s]', L + pw - 4, T + ph - 2);
  }
}

function fmtTick(v) {
  if (Math.abs(v) < 1e-12) return '0';
  const a = Math.abs(v);
  if (a >= 1e4 || a < 1e-2) return v.toExponential(0).replace('e+', 'e');
  return String(Number(v.toPrecision(3)));
}

/**
 * Repeated poles grouped: [{pole: [re, im], count}], poles within `rel` (relative to their
 * magnitude) of each other counted once. Design poles are exactly repeated (−a ×3, −p ×4).
 */
export function groupPoles(list, rel = 1e-6) {
  const out = [];
  for (const p of finitePoles(list)) {
    const tol = rel * Math.max(1, Math.hypot(p[0], p[1]));
    const g = out.find((q) => Math.hypot(q.pole[0] - p[0], q.pole[1] - p[1]) <= tol);
    if (g) g.count += 1;
    else out.push({ pole: p, count: 1 });
  }
  return out;
}
