// The submitted designs as points on the (a, p) plane: a canvas scatter, green passed, red not.
// When the server has the pole map (POST /api/v1/map), its stability grid is drawn underneath.

import { axisRange, designPoint } from './classview.js';

function cssVar(name, fallback) {
  const v = getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  return v || fallback;
}

function ticks(lo, hi, n = 5) {
  const span = hi - lo;
  const step0 = span / n;
  const mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) ?? step0;
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9; t += step) out.push(Number(t.toPrecision(10)));
  return out;
}

export class DesignPlane {
  constructor(canvas) {
    this.canvas = canvas;
    this.points = [];
    this.map = null; // {x, y, stable} from /api/v1/map
  }

  setRows(rows) {
    this.points = rows.map(designPoint).filter((d) => Number.isFinite(d.a) && Number.isFinite(d.p));
    this.draw();
  }

  setMap(map) {
    this.map = map;
    this.draw();
  }

  draw() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth || 520;
    const h = c.clientHeight || 420;
    c.width = Math.round(w * dpr);
    c.height = Math.round(h * dpr);
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const font = parseFloat(getComputedStyle(c).fontSize) || 12;
    const m = { l: font * 4.2, r: font, t: font, b: font * 3.2 };
    const xs = this.points.map((d) => d.a);
    const ys = this.points.map((d) => d.p);
    if (this.map) {
      xs.push(this.map.x[0], this.map.x[this.map.x.length - 1]);
      ys.push(this.map.y[0], this.map.y[this.map.y.length - 1]);
    }
    const [x0, x1] = axisRange(xs, [0, 40]);
    const [y0, y1] = axisRange(ys, [0, 400]);
    const px = (a) => m.l + ((a - x0) / (x1 - x0)) * (w - m.l - m.r);
    const py = (p) => h - m.b - ((p - y0) / (y1 - y0)) * (h - m.t - m.b);
    const text = cssVar('--text', '#1f2328');
    const muted = cssVar('--muted', '#656d76');
    const grid = cssVar('--border-soft', '#eaeef2');
    if (this.map && Array.isArray(this.map.stable)) {
      const { x, y, stable } = this.map;
      for (let j = 0; j < y.length; j++) {
        for (let i = 0; i < x.length; i++) {
          const xa = px(i ? (x[i - 1] + x[i]) / 2 : x[i]);
          const xb = px(i < x.length - 1 ? (x[i] + x[i + 1]) / 2 : x[i]);
          const ya = py(j ? (y[j - 1] + y[j]) / 2 : y[j]);
          const yb = py(j < y.length - 1 ? (y[j] + y[j + 1]) / 2 : y[j]);
          g.fillStyle = stable[j]?.[i] ? 'rgba(26,127,55,0.10)' : 'rgba(207,34,46,0.12)';
          g.fillRect(Math.min(xa, xb), Math.min(ya, yb), Math.abs(xb - xa) + 0.5, Math.abs(yb - ya) + 0.5);
        }
      }
    }
    g.strokeStyle = grid;
    g.fillStyle = muted;
    g.lineWidth = 1;
    g.font = `${font}px system-ui, sans-serif`;
    g.textAlign = 'center';
    g.textBaseline = 'top';
    for (const t of ticks(x0, x1)) {
      g.beginPath();
      g.moveTo(px(t), m.t);
      g.lineTo(px(t), h - m.b);
      g.stroke();
      g.fillText(String(t), px(t), h - m.b + 4);
    }
    g.textAlign = 'right';
    g.textBaseline = 'middle';
    for (const t of ticks(y0, y1)) {
      g.beginPath();
      g.moveTo(m.l, py(t));
      g.lineTo(w - m.r, py(t));
      g.stroke();
      g.fillText(String(t), m.l - 5, py(t));
    }
    g.fillStyle = text;
    g.textAlign = 'center';
    g.textBaseline = 'bottom';
    g.fillText('outer pole a [rad/s]', (m.l + w - m.r) / 2, h - 2);
    g.save();
    g.translate(font * 1.1, (m.t + h - m.b) / 2);
    g.rotate(-Math.PI / 2);
    g.textBaseline = 'middle';
    g.fillText('inner pole p [rad/s]', 0, 0);
    g.restore();
    const good = cssVar('--good', '#1a7f37');
    const bad = cssVar('--bad', '#cf222e');
    const r = Math.max(4, font * 0.42);
    for (const d of this.points) {
      g.beginPath();
      g.arc(px(d.a), py(d.p), r, 0, 2 * Math.PI);
      g.fillStyle = d.passed ? good : bad;
      g.globalAlpha = 0.75;
      g.fill();
      g.globalAlpha = 1;
    }
    c.dataset.points = String(this.points.length);
  }
}
