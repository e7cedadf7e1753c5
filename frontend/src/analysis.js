// Analysis view: closed-loop poles, Bode of each loop with margins, robustness sweep over tip mass.

import uPlot from 'uplot';
import { api, isAbort } from './api.js';
import { PoleMap, finitePoles } from './polemap.js';
import { fmtNum, fmtPole, gmDb, METRIC_DEFS } from './format.js';
import { COLORS } from './plotdata.js';
import { linspace, submitSweep, sweepColumns, sweepStateText } from './sweep.js';

const LOOPS = [
  { key: 'outer', label: 'Outer (design mass)', stroke: COLORS.live },
  { key: 'outer_true', label: 'Outer (true mass)', stroke: COLORS.ideal },
  { key: 'inner', label: 'Inner (motor)', stroke: COLORS.inner },
];

export const SWEEP_METRICS = ['max_abs_error', 'rms_error', 'final_error', 'overshoot', 'settling_time', 'peak_voltage', 'saturated_fraction', 'peak_torque', 'spectral_radius'];

function logAxisValues(u, splits) {
  return splits.map((v) => {
    if (v == null) return '';
    const l = Math.log10(v);
    return Math.abs(l - Math.round(l)) < 1e-6 ? (v >= 1000 || v < 0.1 ? `1e${Math.round(l)}` : String(v)) : '';
  });
}

export class AnalysisView {
  constructor(root, { getScenario }) {
    this.root = root;
    this.getScenario = getScenario;
    this._abort = null;
    this._timer = null;
    this.lastKey = null;
    this.visible = false;
    this.sweepJob = null;
    this._build();
  }

  _build() {
    const r = this.root;
    this.poleMap = new PoleMap(r.querySelector('#pole-canvas'));
    r.querySelectorAll('[name="pole_plane"]').forEach((el) =>
      el.addEventListener('change', () => this.poleMap.setPlane(r.querySelector('[name="pole_plane"]:checked')?.value === 'z')),
    );
    const bodeOpts = (title, unit, h) => ({
      width: 500,
      height: h,
      cursor: { sync: { key: 'flexarm-bode' }, points: { size: 5 } },
      legend: { live: true },
      scales: { x: { time: false, distr: 3 } },
      axes: [
        { values: logAxisValues, space: 30, stroke: '#57606a', grid: { stroke: '#eaeef2' }, size: 28 },
        { stroke: '#57606a', grid: { stroke: '#eaeef2' }, size: 52, label: `${title} [${unit}]`, labelSize: 16, labelFont: '11px system-ui' },
      ],
      series: [
        { label: 'ω [rad/s]', value: (u, v) => (v == null ? '—' : fmtNum(v, 3)) },
        ...LOOPS.map((l) => ({ label: l.label, stroke: l.stroke, width: 1.75, points: { show: false }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) })),
      ],
      hooks: { draw: [(u) => this._drawRef(u, title === 'Magnitude' ? 0 : -180)] },
    });
    const empty = /** @type {uPlot.AlignedData} */ ([[], [], [], []]);
    this.bodeMag = new uPlot(bodeOpts('Magnitude', 'dB', 200), empty, r.querySelector('#bode-mag'));
    this.bodePhase = new uPlot(bodeOpts('Phase', 'deg', 200), empty, r.querySelector('#bode-phase'));
    this.sweepPlot = new uPlot(
      {
        width: 500,
        height: 240,
        cursor: { points: { size: 7 } },
        scales: { x: { time: false } },
        axes: [
          { stroke: '#57606a', grid: { stroke: '#eaeef2' }, label: 'true tip mass [kg]', labelSize: 18, labelFont: '11px system-ui', size: 30 },
          { stroke: '#57606a', grid: { stroke: '#eaeef2' }, size: 60, values: (u, s) => s.map((v) => (v == null ? '' : fmtNum(v, 3))) },
        ],
        series: [
          { label: 'm [kg]', value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) },
          { label: 'metric', stroke: '#8c959f', width: 1, points: { show: false }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) },
          { label: 'stable', stroke: COLORS.inner, fill: COLORS.inner, width: 0, paths: () => null, points: { show: true, size: 8, fill: COLORS.inner, stroke: COLORS.inner }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) },
          { label: 'unstable', stroke: COLORS.limit, fill: COLORS.limit, width: 0, paths: () => null, points: { show: true, size: 9, fill: '#fff', stroke: COLORS.limit }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) },
        ],
        hooks: { draw: [(u) => this._drawDesignMass(u)] },
      },
      [[], [], [], []],
      r.querySelector('#sweep-plot'),
    );
    const hint = document.createElement('p');
    hint.className = 'plot-hint';
    hint.dataset.sweepHint = '';
    hint.textContent = 'Run a sweep: the same controller against a range of true tip masses.';
    r.querySelector('#sweep-plot').appendChild(hint);
    const metricSel = r.querySelector('[name="sweep_metric"]');
    for (const k of SWEEP_METRICS) {
      const def = METRIC_DEFS.find((d) => d.key === k);
      const o = document.createElement('option');
      o.value = k;
      o.textContent = `${def.label}${def.unit && def.unit !== '–' ? ` [${def.unit}]` : ''}`;
      metricSel.appendChild(o);
    }
    metricSel.addEventListener('change', () => this._renderSweep());
    r.querySelector('[data-action="sweep"]').addEventListener('click', () => this.runSweep());
    r.querySelector('[data-action="sweep-cancel"]').addEventListener('click', () => this.cancelSweep());
    this._ro = new ResizeObserver(() => this.resize());
    this._ro.observe(r);
  }

  _drawRef(u, level) {
    const y = u.valToPos(level, 'y', true);
    const { left, top, width, height } = u.bbox;
    if (!(y >= top && y <= top + height)) return;
    const g = u.ctx;
    g.save();
    g.strokeStyle = '#cf222e';
    g.setLineDash([4, 4]);
    g.lineWidth = 1;
    g.beginPath();
    g.moveTo(left, y);
    g.lineTo(left + width, y);
    g.stroke();
    g.restore();
  }

  _drawDesignMass(u) {
    const m = this.getScenario()?.controller?.design_tip_mass;
    if (!Number.isFinite(m) || u.scales.x.min == null) return;
    const x = u.valToPos(m, 'x', true);
    const { left, top, width, height } = u.bbox;
    if (!(x >= left && x <= left + width)) return;
    const g = u.ctx;
    g.save();
    g.strokeStyle = COLORS.live;
    g.setLineDash([5, 4]);
    g.beginPath();
    g.moveTo(x, top);
    g.lineTo(x, top + height);
    g.stroke();
    g.fillStyle = COLORS.live;
    g.font = `${11 * devicePixelRatio}px system-ui`;
    g.fillText(' design mass', x, top + 12 * devicePixelRatio);
    g.restore();
  }

  resize() {
    const w = (sel) => Math.max(240, this.root.querySelector(sel).clientWidth);
    const set = (u, sel) => {
      const width = w(sel);
      if (Math.abs(width - u.width) > 1) u.setSize({ width, height: u.height });
    };
    set(this.bodeMag, '#bode-mag');
    set(this.bodePhase, '#bode-phase');
    set(this.sweepPlot, '#sweep-plot');
    this.poleMap.draw();
  }

  setVisible(v) {
    this.visible = v;
    if (v) {
      this.resize();
      this.refresh();
      if (!this.sweep && !this.sweepJob && !this._autoSwept) {
        this._autoSwept = true; // a first sweep is cheap (a few ms of batch work): show it
        this.runSweep();
      }
    }
  }

  /** The scenario changed: re-analyse (debounced, latest wins) when the view is visible. */
  refresh({ immediate = false } = {}) {
    if (!this.visible) return;
    clearTimeout(this._timer);
    this._timer = setTimeout(() => this._fetch(), immediate ? 0 : 60);
  }

  async _fetch() {
    const sc = this.getScenario();
    const key = JSON.stringify(sc);
    if (key === this.lastKey) return;
    if (this._abort) this._abort.abort();
    const ctl = new AbortController();
    this._abort = ctl;
    const status = this.root.querySelector('[data-analysis-status]');
    status.textContent = 'analysing…';
    try {
      const a = await api('/api/v1/analysis', { method: 'POST', body: sc, signal: ctl.signal });
      if (ctl.signal.aborted) return;
      this.lastKey = key;
      this.render(a, sc);
      status.textContent = '';
    } catch (e) {
      if (isAbort(e)) return;
      status.textContent = `analysis failed: ${e.message}`;
    }
  }

  render(a, sc) {
    this.analysis = a;
    const ts = sc.sample_time ?? 0.002;
    this.poleMap.set(a.poles, ts);
    const sr = a.poles?.spectral_radius;
    const srEl = this.root.querySelector('[data-analysis="spectral_radius"]');
    srEl.textContent = sr == null ? '—' : sr.toFixed(5);
    srEl.className = sr != null && sr < 1 ? 'ok' : 'bad';
    // pole table
    const tb = this.root.querySelector('#pole-table tbody');
    const rows = [];
    const add = (kind, list) => finitePoles(list).forEach((p) => rows.push(`<tr><td>${kind}</td><td>${fmtPole(p)}</td></tr>`));
    add('design outer', a.poles?.outer_design);
    add('design inner', a.poles?.inner_design);
    add('true sampled (s)', a.poles?.sampled_true_s);
    tb.innerHTML = rows.join('');
    // bode
    const omega = a.bode?.outer?.omega ?? [];
    const col = (k, f) => a.bode?.[k]?.[f] ?? [];
    this.bodeMag.setData([omega, ...LOOPS.map((l) => col(l.key, 'mag_db'))]);
    this.bodePhase.setData([omega, ...LOOPS.map((l) => col(l.key, 'phase_deg'))]);
    // margins
    const mt = this.root.querySelector('#margin-table tbody');
    mt.innerHTML = LOOPS.map((l) => {
      const m = a.margins?.[l.key] ?? {};
      const gm = gmDb(m.gain_margin);
      return `<tr data-margins="${l.key}"><td><span class="swatch" style="background:${l.stroke}"></span>${l.label}</td>
        <td data-margin="gain_margin">${m.gain_margin == null ? '∞' : `${fmtNum(gm, 3)} dB`}</td>
        <td data-margin="phase_margin">${m.phase_margin == null ? '—' : `${fmtNum(m.phase_margin, 3)}°`}</td>
        <td>${m.gain_crossover == null ? '—' : fmtNum(m.gain_crossover, 3)}</td>
        <td>${m.phase_crossover == null ? '—' : fmtNum(m.phase_crossover, 3)}</td></tr>`;
    }).join('');
  }

  // ---- robustness sweep over the true tip mass (batch API) ----

  async runSweep() {
    const r = this.root;
    const lo = Number(r.querySelector('[name="sweep_min"]').value);
    const hi = Number(r.querySelector('[name="sweep_max"]').value);
    const n = Number(r.querySelector('[name="sweep_n"]').value);
    const msg = r.querySelector('[data-sweep-status]');
    if (!(lo > 0 && hi > lo && n >= 2 && n <= 200)) {
      msg.textContent = 'need 0 < min < max and 2 ≤ points ≤ 200';
      return;
    }
    await this.cancelSweep();
    const values = linspace(lo, hi, n);
    const base = this.getScenario();
    const progress = r.querySelector('#sweep-progress');
    progress.value = 0;
    progress.max = values.length;
    msg.textContent = 'starting…';
    r.querySelector('[data-action="sweep"]').disabled = true;
    r.querySelector('[data-action="sweep-cancel"]').disabled = false;
    const job = { id: null, cancelled: false };
    this.sweepJob = job;
    try {
      // a class opening this view together may meet a busy server: retry, saying so
      const submitted = await submitSweep((b) => api('/api/v1/batch', { method: 'POST', body: b }),
        { base, sweep: { 'plant.tip_mass': values }, mode: 'grid' }, {
          isCancelled: () => job.cancelled,
          onState: (s) => {
            msg.dataset.sweepState = s.state;
            msg.textContent = sweepStateText(s);
          },
        });
      if (!submitted) return;
      const { id } = submitted;
      job.id = id;
      const t0 = performance.now();
      for (;;) {
        if (job.cancelled) return;
        const st = await api(`/api/v1/batch/${encodeURIComponent(id)}`);
        if (job.cancelled) return;
        progress.max = st.total || values.length;
        progress.value = st.done ?? 0;
        msg.dataset.sweepState = st.status;
        msg.textContent = st.status === 'running' && !st.done ? 'queued…' : `${st.done ?? 0} / ${st.total ?? values.length} runs`;
        if (st.status === 'done') {
          this.sweep = { results: st.results, base };
          this._renderSweep();
          const cols = sweepColumns(st.results, 'plant.tip_mass', 'max_abs_error');
          msg.textContent = `done: ${cols.rows.length} runs in ${((performance.now() - t0) / 1000).toFixed(2)} s, ${cols.nStable} stable`;
          break;
        }
        if (st.status !== 'running') {
          msg.textContent = `sweep ${st.status}${st.detail ? `: ${st.detail}` : ''}`;
          break;
        }
        if (performance.now() - t0 > 120000) {
          msg.textContent = 'sweep timed out';
          break;
        }
        await new Promise((res) => setTimeout(res, 150));
      }
    } catch (e) {
      msg.textContent = `sweep failed: ${e.message}`;
    } finally {
      if (this.sweepJob === job) {
        this.sweepJob = null;
        r.querySelector('[data-action="sweep"]').disabled = false;
        r.querySelector('[data-action="sweep-cancel"]').disabled = true;
      }
    }
  }

  async cancelSweep() {
    const job = this.sweepJob;
    if (!job) return;
    job.cancelled = true;
    this.sweepJob = null;
    this.root.querySelector('[data-action="sweep"]').disabled = false;
    this.root.querySelector('[data-action="sweep-cancel"]').disabled = true;
    this.root.querySelector('[data-sweep-status]').textContent = 'cancelled';
    if (job.id) {
      try {
        await api(`/api/v1/batch/${encodeURIComponent(job.id)}`, { method: 'DELETE' });
      } catch {
        /* already finished */
      }
    }
  }

  _renderSweep() {
    if (!this.sweep) return;
    const metric = this.root.querySelector('[name="sweep_metric"]').value;
    const c = sweepColumns(this.sweep.results, 'plant.tip_mass', metric);
    this.sweepPlot.setData([c.x, c.line, c.stable, c.unstable]);
    this.root.querySelector('[data-sweep-hint]').hidden = c.x.length > 0;
  }
}
