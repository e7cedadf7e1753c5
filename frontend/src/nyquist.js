// Nyquist plot of the real loop broken at the actuator: L(e^{jωTs}) for 0 < ω ≤ π/Ts (solid)
// and its mirror for negative frequencies (dashed), the unit circle and the critical point −1.
// The view is a window around −1 (the loop gain is huge at low frequency): the curve leaves it.

import { prepareCanvas } from './canvas.js';

const CSS = { grid: '#eaeef2', axis: '#8c959f', text: '#57606a', curve: '#1f6feb', mirror: 'rgba(31,111,235,0.35)', critical: '#cf222e', circle: '#8c959f', cross: '#e8590c' };

/** The window shown: square around −1 holding the unit circle, widened to 1/lower-GM-ish. */
export function nyquistWindow(re, im, { radius = 2.5 } = {}) {
  // points near −1 set the scale; far ones (|L| > 10) would squash it
  let r = 1.6;
  for (let k = 0; k < (re?.length ?? 0); k++) {
    const x = re[k], y = im[k];
    if (x == null || y == null) continue;
    const d = Math.hypot(x + 1, y);
    if (d < radius) r = Math.max(r, Math.min(radius, Math.hypot(x + 0.5, y) + 0.2));
  }
  return { cx: -0.5, cy: 0, r };
}

export class NyquistPlot {
  constructor(canvas) {
    this.canvas = canvas;
    this.data = null;
    this.margins = null;
    this._ro = new ResizeObserver(() => this.draw());
    this._ro.observe(canvas.parentElement);
  }

  /** data: {omega, re, im}; margins: margins.actuator of /api/v1/analysis. */
  set(data, margins) {
    this.data = data;
    this.margins = margins;
    this.draw();
  }

  draw() {
    const surface = prepareCanvas(this.canvas, 300);
    if (!surface) return;
    const { g, w, h } = surface;
    const d = this.data;
    const re = d?.re ?? [], im = d?.im ?? [];
    const win = nyquistWindow(re, im);
    const L = 40, R = 10, T = 10, B = 26;
    const pw = w - L - R, ph = h - T - B;
    const k = (2 * win.r) / Math.min(pw, ph); // units per pixel, equal on both axes
    const x0 = win.cx - (k * pw) / 2, y1 = win.cy + (k * ph) / 2;
    const X = (x) => L + (x - x0) / k;
    const Y = (y) => T + (y1 - y) / k;
    g.save();
    g.beginPath(); g.rect(L, T, pw, ph); g.clip();
    // grid and axes
    g.strokeStyle = CSS.grid; g.lineWidth = 1;
    const step = win.r > 2 ? 1 : 0.5;
    for (let x = Math.ceil(x0 / step) * step; x <= x0 + k * pw; x += step) { g.beginPath(); g.moveTo(X(x), T); g.lineTo(X(x), T + ph); g.stroke(); }
    for (let y = Math.ceil((y1 - k * ph) / step) * step; y <= y1; y += step) { g.beginPath(); g.moveTo(L, Y(y)); g.lineTo(L + pw, Y(y)); g.stroke(); }
    g.strokeStyle = CSS.axis;
    g.beginPath(); g.moveTo(X(0), T); g.lineTo(X(0), T + ph); g.moveTo(L, Y(0)); g.lineTo(L + pw, Y(0)); g.stroke();
    // unit circle
    g.strokeStyle = CSS.circle; g.setLineDash([4, 3]);
    g.beginPath(); g.arc(X(0), Y(0), 1 / k, 0, 2 * Math.PI); g.stroke();
    g.setLineDash([]);
    // the curve and its mirror
    const path = (sign) => {
      g.beginPath();
      let pen = false;
      for (let i = 0; i < re.length; i++) {
        if (re[i] == null || im[i] == null || Math.hypot(re[i], im[i]) > 1e6) { pen = false; continue; }
        const px = X(re[i]), py = Y(sign * im[i]);
        if (pen) g.lineTo(px, py); else g.moveTo(px, py);
        pen = true;
      }
      g.stroke();
    };
    g.lineWidth = 1.25; g.strokeStyle = CSS.mirror; g.setLineDash([5, 4]); path(-1);
    g.setLineDash([]); g.lineWidth = 2; g.strokeStyle = CSS.curve; path(1);
    // direction of increasing frequency: an arrow halfway along the part inside the window
    const inside = [];
    for (let i = 0; i < re.length; i++) if (re[i] != null && Math.hypot(re[i] - win.cx, im[i] - win.cy) < win.r) inside.push(i);
    if (inside.length > 4) {
      const i = inside[Math.floor(inside.length / 2)], j = Math.min(re.length - 1, i + 1);
      const ang = Math.atan2(-(im[j] - im[i]), re[j] - re[i]);
      const px = X(re[i]), py = Y(im[i]);
      g.fillStyle = CSS.curve;
      g.beginPath();
      g.moveTo(px + 7 * Math.cos(ang), py + 7 * Math.sin(ang));
      g.lineTo(px + 7 * Math.cos(ang + 2.5), py + 7 * Math.sin(ang + 2.5));
      g.lineTo(px + 7 * Math.cos(ang - 2.5), py + 7 * Math.sin(ang - 2.5));
      g.fill();
    }
    // the gain crossover of the phase margin
    const m = this.margins;
    if (m?.phase_margin_deg != null) {
      const a = Math.PI * (m.phase_margin_deg / 180 - 1); // arg L = PM − 180°
      g.fillStyle = CSS.cross;
      g.beginPath(); g.arc(X(Math.cos(a)), Y(Math.sin(a)), 4, 0, 2 * Math.PI); g.fill();
    }
    // the critical point
    g.strokeStyle = CSS.critical; g.lineWidth = 2;
    const cx = X(-1), cy = Y(0);
    g.beginPath(); g.moveTo(cx - 6, cy - 6); g.lineTo(cx + 6, cy + 6); g.moveTo(cx - 6, cy + 6); g.lineTo(cx + 6, cy - 6); g.stroke();
    g.fillStyle = CSS.critical; g.textAlign = 'left'; g.textBaseline = 'bottom';
    g.fillText('−1', cx + 7, cy - 4);
    g.restore();
    g.strokeStyle = '#d0d7de'; g.lineWidth = 1; g.strokeRect(L, T, pw, ph);
    g.fillStyle = CSS.text; g.textAlign = 'center'; g.textBaseline = 'top';
    for (let x = Math.ceil(x0 / step) * step; x <= x0 + k * pw; x += step) g.fillText(String(Number(x.toFixed(1))).replace('-', '\u2212'), X(x), T + ph + 4);
    g.textAlign = 'right'; g.textBaseline = 'middle';
    for (let y = Math.ceil((y1 - k * ph) / step) * step; y <= y1; y += step) g.fillText(String(Number(y.toFixed(1))).replace('-', '\u2212'), L - 4, Y(y));
    g.textAlign = 'left'; g.textBaseline = 'top';
    g.fillText('Im L', L + 4, T + 2);
    g.textAlign = 'right'; g.textBaseline = 'bottom';
    g.fillText('Re L', L + pw - 4, T + ph - 2);
  }
}
