// The time-domain plots (uPlot): shared cursor (cursor.sync) and shared x zoom, a real-time
// cursor in step with the 3D view, progressive filling from the stream.

import { drawDisturbanceBands } from './disturbances.js';
import uPlot from 'uplot';
import { TIME_PLOTS, plotData } from './plotdata.js';
import { fmtNum, tickLabel } from './format.js';
import { compareData, drawEnvelopes, yRange } from './compare.js';

const SYNC_KEY = 'flexarm-time';

function axisValues(u, splits) {
  return splits.map(tickLabel);
}

/** y axis width from its longest tick label (uPlot calls it with the formatted values). */
function axisSize(u, values, axisIdx, cycleNum) {
  const axis = u.axes[axisIdx];
  if (cycleNum > 1) return axis._size;
  let longest = 0;
  for (const v of values ?? []) longest = Math.max(longest, String(v).length);
  return Math.ceil(longest * 7) + 22;
}

/** Key values of a plot as a sentence (its text alternative): per series, final, min and max. */
export function describePlot(spec, d) {
  const t = d[0];
  if (!t || !t.length) return `${spec.title}: no run yet`;
  const parts = [];
  spec.series.forEach((s, i) => {
    const y = d[i + 1];
    if (!y || !y.length) return;
    let lo = Infinity;
    let hi = -Infinity;
    let last = null;
    for (let k = 0; k < y.length; k++) {
      const v = y[k];
      if (v == null || !Number.isFinite(v)) continue;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
      last = v;
    }
    if (last == null) return;
    parts.push(`${s.label}: final ${fmtNum(last, 4)}, min ${fmtNum(lo, 4)}, max ${fmtNum(hi, 4)} ${spec.unit}`);
  });
  return `${spec.title} over 0 to ${fmtNum(t[t.length - 1], 4)} s. ${parts.join('; ')}.`;
}

export class TimePlots {
  /** @param {HTMLElement} root */
  constructor(root) {
    this.root = root;
    this.plots = [];
    this.zoom = null; // {min, max} of x, or null when showing the whole run
    this._programmatic = 0;
    this._ctx = { current: null, ideal: null, base: null, limit: null };
    this._cursorT = null;
    this.hidden = false; // the response view is hidden: redraws wait (skipHidden)
    this._stale = false;
    const sync = uPlot.sync(SYNC_KEY);
    this.sync = sync;
    for (const spec of TIME_PLOTS) {
      const card = document.createElement('section');
      card.className = 'plot-card';
      card.dataset.plot = spec.key;
      // the canvas has a text alternative: its key values, rewritten on every redraw
      card.setAttribute('role', 'img');
      card.setAttribute('aria-label', `${spec.title} [${spec.unit}]`);
      card.setAttribute('aria-describedby', `plot-alt-${spec.key}`);
      card.innerHTML = `<header><h3>${spec.title}</h3><span class="fig">${spec.fig}</span><span class="unit">[${spec.unit}]</span></header><div class="plot-body"></div><p class="sr-only" id="plot-alt-${spec.key}">no run yet</p>`;
      root.appendChild(card);
      const body = /** @type {HTMLElement} */ (card.querySelector('.plot-body'));
      const u = new uPlot(this._opts(spec, body.clientWidth || 600), plotData(spec, this._ctx), body);
      const line = document.createElement('div');
      line.className = 'time-cursor';
      u.over.appendChild(line);
      this.plots.push({ spec, u, card, body, line });
    }
    this._ro = new ResizeObserver(() => this.resize());
    this._ro.observe(root);
  }

  _opts(spec, width) {
    return {
      width,
      height: 170,
      pxAlign: false,
      cursor: {
        sync: { key: SYNC_KEY, setSeries: false },
        drag: { x: true, y: false, setScale: true },
        points: { size: 5 },
      },
      legend: { live: true },
      scales: { x: { time: false }, y: { range: yRange } },
      axes: [
        { values: axisValues, size: 30, stroke: '#57606a', grid: { stroke: '#eaeef2' }, ticks: { stroke: '#d0d7de' } },
        { values: axisValues, size: axisSize, stroke: '#57606a', grid: { stroke: '#eaeef2' }, ticks: { stroke: '#d0d7de' } },
      ],
      series: [
        { label: 't [s]', value: (u, v) => (v == null ? '—' : v.toFixed(3)) },
        ...spec.series.map((s) => ({
          label: s.label,
          stroke: s.stroke,
          width: s.width,
          dash: s.dash,
          points: { show: false },
          spanGaps: false,
          value: (u, v) => (v == null ? '—' : fmtNum(v, 4)),
        })),
      ],
      hooks: {
        setScale: [
          (u, key) => {
            if (key !== 'x' || this._programmatic) return;
            this._userZoom(u);
          },
        ],
        draw: [() => this._placeCursor()],
        drawClear: [(u) => drawDisturbanceBands(u, this._ctx.current?.scenario?.disturbances), drawEnvelopes],
      },
    };
  }

  /** A drag-zoom or double-click reset on one plot: share it with the others. */
  _userZoom(src) {
    const { min, max } = src.scales.x;
    const t = this._ctx.current ? this._ctx.current.data.t : null;
    const tEnd = t && t.length ? t[t.length - 1] : null;
    const full = tEnd == null || (min <= 1e-9 && max >= tEnd - 1e-9);
    this.zoom = full ? null : { min, max };
    this._programmatic++;
    try {
      for (const p of this.plots) {
        if (p.u === src) continue;
        p.u.setScale('x', { min, max });
      }
    } finally {
      this._programmatic--;
    }
  }

  resetZoom() {
    this.zoom = null;
    this.redraw();
  }

  /** New data context: {current, ideal, base, limit}. */
  setContext(ctx) {
    this._ctx = { ...this._ctx, ...ctx };
  }

  /** Redraw every plot from the context (cheap: views on typed arrays, no copies). */
  redraw() {
    if (this.skipHidden()) return;
    this._programmatic++;
    try {
      for (const p of this.plots) {
        const d = plotData(p.spec, this._ctx);
        const alt = p.card.querySelector('.sr-only');
        if (alt) alt.textContent = describePlot(p.spec, d);
        p.u.batch(() => {
          p.u.setData(compareData(p.u, p.spec, d), true);
          if (this.zoom) p.u.setScale('x', this.zoom);
        });
      }
    } finally {
      this._programmatic--;
    }
  }

  /**
   * The plots' view is hidden (another tab): redraws wait until it is shown again
   * (`setHidden(false)` draws once). Returns whether this redraw is skipped.
   */
  skipHidden() {
    if (!this.hidden) return false;
    this._stale = true;
    return true;
  }

  /** @param {boolean} hidden */
  setHidden(hidden) {
    this.hidden = hidden;
    if (!hidden && this._stale) {
      this._stale = false;
      this.redraw();
    }
  }

  /** Toggle the baseline series' legend entries (hidden when nothing is pinned). */
  showSource(src, show) {
    for (const p of this.plots) {
      p.spec.series.forEach((s, i) => {
        if (s.src === src && p.u.series[i + 1].show !== show) p.u.setSeries(i + 1, { show });
      });
    }
  }

  /** The real-time cursor (seconds) drawn over every plot; null hides it. */
  setCursorTime(t) {
    this._cursorT = t;
    this._placeCursor();
  }

  _placeCursor() {
    const t = this._cursorT;
    for (const p of this.plots) {
      if (t == null || !p.u.scales.x || p.u.scales.x.min == null) {
        p.line.style.display = 'none';
        continue;
      }
      const x = p.u.valToPos(t, 'x');
      const w = p.u.bbox.width / devicePixelRatio; // not over.clientWidth: a forced layout per frame
      if (!(x >= 0 && x <= w)) {
        p.line.style.display = 'none';
        continue;
      }
      p.line.style.display = 'block';
      p.line.style.transform = `translateX(${x.toFixed(1)}px)`;
    }
  }

  resize() {
    for (const p of this.plots) {
      const w = Math.max(200, p.body.clientWidth);
      if (Math.abs(w - p.u.width) > 1) p.u.setSize({ width: w, height: 170 });
    }
  }
}
