// Analysis view: the real loop's margins (broken at the actuator) with its Nyquist curve, the
// closed-loop poles, the pole map over (a, p), Bode of every loop (−180° convention) with the
// continuous per-loop margins as a labelled design view, and a robustness sweep over tip mass.

import uPlot from 'uplot';
import { ApiError, api, isAbort } from './api.js';
import { PoleMap, groupPoles } from './polemap.js';
import { Heatmap } from './heatmap.js';
import { NyquistPlot } from './nyquist.js';
import { loadMetricInfo } from './metrichelp.js';
import { fmtNum, fmtPole, gmDb, METRIC_DEFS } from './format.js';
import { COLORS } from './plotdata.js';
import { linspace, submitSweep, sweepColumns, sweepStateText } from './sweep.js';
import { installSweepExtras, keptSeries, markSweep, renderSweep } from './sweepview.js';

// each loop its own line pattern as well as its colour (nothing told by colour alone)
const LOOPS = [
  { key: 'actuator', label: 'Real loop (actuator, solid)', stroke: '#24292f', dash: undefined },
  { key: 'outer', label: 'Outer, design view (dashed)', stroke: COLORS.live, dash: [6, 3] },
  { key: 'outer_true', label: 'Outer, true mass (dotted)', stroke: COLORS.ideal, dash: [2, 3] },
  { key: 'inner', label: 'Inner, design view (dash-dot)', stroke: COLORS.inner, dash: [10, 3, 2, 3] },
];
const DESIGN_LOOPS = LOOPS.filter((l) => l.key !== 'actuator');

export const SWEEP_METRICS = ['max_abs_error', 'rms_error', 'final_error', 'overshoot', 'settling_time', 'settle_after_move', 'residual_vibration', 'max_deflection', 'peak_voltage', 'rms_voltage_after_move', 'saturated_fraction', 'peak_torque', 'spectral_radius'];
/** What the pole map offers (every metric of a run that is a number). */
export const MAP_METRICS = ['max_abs_error', 'rms_error', 'final_error', 'overshoot', 'settling_time', 'settle_after_move', 'residual_vibration', 'max_deflection', 'peak_voltage', 'rms_voltage_after_move', 'saturated_fraction', 'peak_torque', 'spectral_radius'];
const MAP_X = 'controller.outer_pole';
const MAP_Y = 'controller.inner_pole';

function metricLabel(key) {
  const def = METRIC_DEFS.find((d) => d.key === key);
  if (!def) return key;
  return `${def.label}${def.unit && def.unit !== '–' ? ` [${def.unit}]` : ''}`;
}

function logAxisValues(u, splits) {
  return splits.map((v) => {
    if (v == null) return '';
    const l = Math.log10(v);
    return Math.abs(l - Math.round(l)) < 1e-6 ? (v >= 1000 || v < 0.1 ? `1e${Math.round(l)}` : String(v)) : '';
  });
}

/** Margins as text: a number with its unit, or what its absence means. */
export function fmtMargin(key, v, m) {
  if (key === 'stable') return v === true ? 'yes' : v === false ? 'no' : '—';
  if (v == null) {
    if (m && m.stable === false && key !== 'phase_margin_deg' && key !== 'crossover_rad_s') return 'none (unstable)';
    if (key === 'gain_margin_upper') return '∞';
    if (key === 'gain_margin_lower') return 'none';
    return '—';
  }
  if (key === 'phase_margin_deg') return `${fmtNum(v, 3)}°`;
  if (key === 'crossover_rad_s') return `${fmtNum(v, 4)} rad/s`;
  if (key === 'delay_margin_s') return `${fmtNum(v * 1000, 3)} ms`;
  if (key.startsWith('gain_margin')) return `${fmtNum(v, 3)} (${fmtNum(gmDb(v), 3)} dB)`;
  return fmtNum(v, 3);
}

export class AnalysisView {
  constructor(root, { getScenario, setValues }) {
    this.root = root;
    this.getScenario = getScenario;
    this.setValues = setValues;
    this._abort = null;
    this._timer = null;
    this.lastKey = null;
    this.visible = false;
    this.sweepJob = null;
    this.map = null;
    this.mapAbort = null;
    this.mapsDone = 0;
    this.metricInfo = {};
    this._build();
  }

  _build() {
    const r = this.root;
    this.poleMap = new PoleMap(r.querySelector('#pole-canvas'));
    this.nyquist = new NyquistPlot(r.querySelector('#nyquist-canvas'));
    this.heatmap = new Heatmap(r.querySelector('#heatmap-canvas'), {
      onPick: (cell) => this.pick(cell),
      onHover: (text) => {
        r.querySelector('[data-map-hover]').textContent = text;
      },
    });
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
        ...LOOPS.map((l) => ({ label: l.label, stroke: l.stroke, width: l.key === 'actuator' ? 2.25 : 1.5, dash: l.dash, points: { show: false }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) })),
      ],
      hooks: { draw: [(u) => this._drawRef(u, title === 'Magnitude' ? [0] : [-180, -540])] },
    });
    const empty = /** @type {uPlot.AlignedData} */ ([[], [], [], [], []]);
    this.bodeMag = new uPlot(bodeOpts('Magnitude', 'dB', 220), empty, r.querySelector('#bode-mag'));
    this.bodePhase = new uPlot(bodeOpts('Phase', 'deg', 220), empty, r.querySelector('#bode-phase'));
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
          ...keptSeries(),
        ],
        hooks: { draw: [(u) => this._drawDesignMass(u)] },
      },
      [[], [], [], [], []],
      r.querySelector('#sweep-plot'),
    );
    installSweepExtras(this);
    const hint = document.createElement('p');
    hint.className = 'plot-hint';
    hint.dataset.sweepHint = '';
    hint.textContent = 'Run a sweep: the same controller against a range of true tip masses.';
    r.querySelector('#sweep-plot').appendChild(hint);
    const fill = (sel, keys) => {
      for (const k of keys) {
        const o = document.createElement('option');
        o.value = k;
        o.textContent = metricLabel(k);
        sel.appendChild(o);
      }
    };
    const metricSel = r.querySelector('[name="sweep_metric"]');
    fill(metricSel, SWEEP_METRICS);
    metricSel.addEventListener('change', () => this._renderSweep());
    const mapSel = r.querySelector('[name="map_metric"]');
    fill(mapSel, MAP_METRICS);
    mapSel.addEventListener('change', () => this._renderMap());
    r.querySelector('[data-action="sweep"]').addEventListener('click', () => this.runSweep());
    r.querySelector('[data-action="sweep-cancel"]').addEventListener('click', () => this.cancelSweep());
    r.querySelector('[data-action="map"]').addEventListener('click', () => this.runMap());
    loadMetricInfo().then((info) => {
      this.metricInfo = info;
      for (const sel of [metricSel, mapSel]) {
        for (const o of sel.options) if (info[o.value]) o.title = info[o.value].definition;
      }
      this._renderMapHelp();
    });
    this._ro = new ResizeObserver(() => this.resize());
    this._ro.observe(r);
  }

  _drawRef(u, levels) {
    const { left, top, width, height } = u.bbox;
    const g = u.ctx;
    g.save();
    g.strokeStyle = '#cf222e';
    g.setLineDash([4, 4]);
    g.lineWidth = 1;
    for (const level of levels) {
      const y = u.valToPos(level, 'y', true);
      if (!(y >= top && y <= top + height)) continue;
      g.beginPath();
      g.moveTo(left, y);
      g.lineTo(left + width, y);
      g.stroke();
    }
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
    this.nyquist.draw();
    this.heatmap.draw();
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
      if (!this.map && !this.mapAbort && !this._autoMapped) {
        this._autoMapped = true; // so is a first map (40 x 40 runs, well under a second)
        this.runMap();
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
    const r = this.root;
    const ts = sc.sample_time ?? 0.002;
    this.poleMap.set(a.poles, ts);
    const sr = a.poles?.spectral_radius;
    const srEl = r.querySelector('[data-analysis="spectral_radius"]');
    srEl.textContent = sr == null ? '—' : sr.toFixed(5);
    srEl.className = sr != null && sr < 1 ? 'ok' : 'bad';
    // the true arm's modes (SPEC 8) beside the design's omega_0
    const fr = (v) => (Array.isArray(v) && v.length ? v.map((w) => w.toFixed(2)).join(', ') : '—');
    r.querySelector('[data-analysis="clamped_frequencies"]').textContent = fr(a.plant?.clamped_frequencies);
    r.querySelector('[data-analysis="free_frequencies"]').textContent = fr(a.plant?.free_frequencies);
    const w0 = a.plant?.design_omega0;
    r.querySelector('[data-analysis="design_omega0"]').textContent = w0 == null ? '—' : w0.toFixed(2);
    // pole table: repeated poles once, with their multiplicity
    const rows = [];
    const add = (kind, list) =>
      groupPoles(list).forEach(({ pole, count }) => rows.push(`<tr><td>${kind}</td><td data-pole>${fmtPole(pole)}${count > 1 ? ` (×${count})` : ''}</td></tr>`));
    add('design outer', a.poles?.outer_design);
    add('design inner', a.poles?.inner_design);
    add('true sampled (s)', a.poles?.sampled_true_s);
    r.querySelector('#pole-table tbody').innerHTML = rows.join('');
    // the real loop's margins
    const act = a.margins?.actuator ?? {};
    for (const el of r.querySelectorAll('[data-actuator]')) {
      const k = el.dataset.actuator;
      el.textContent = fmtMargin(k, act[k], act);
      el.dataset.value = act[k] == null ? '' : String(act[k]);
      const bad = (k === 'stable' && act.stable === false) || (k === 'phase_margin_deg' && act[k] != null && act[k] <= 0);
      const warn = !bad && ((k === 'phase_margin_deg' && act[k] != null && act[k] < 30) || (k === 'gain_margin_upper' && act[k] != null && act[k] < 2));
      el.className = bad ? 'bad' : warn ? 'warn' : '';
    }
    const delay = a.computation_delay ?? 0;
    r.querySelector('[data-actuator-delay]').textContent = delay ? `, and ${delay} sample of computation delay` : ', no computation delay';
    this.nyquist.set(a.nyquist?.actuator, act);
    // bode
    const omega = a.bode?.actuator?.omega ?? a.bode?.outer?.omega ?? [];
    const col = (k, f) => a.bode?.[k]?.[f] ?? [];
    this.bodeMag.setData([omega, ...LOOPS.map((l) => col(l.key, 'mag_db'))]);
    this.bodePhase.setData([omega, ...LOOPS.map((l) => col(l.key, 'phase_deg'))]);
    // the design view, labelled as such
    r.querySelector('[data-design-view-note]').textContent = a.margins?.design_view_note ?? '';
    const dv = a.margins?.design_view ?? {};
    r.querySelector('#margin-table tbody').innerHTML = DESIGN_LOOPS.map((l) => {
      const m = dv[l.key] ?? {};
      const lower = m.gain_margin_lower == null ? 'none' : fmtNum(m.gain_margin_lower, 3);
      const upper = m.gain_margin_upper == null ? '∞' : fmtNum(m.gain_margin_upper, 3);
      return `<tr data-margins="${l.key}"><td><span class="swatch" data-color="${l.stroke}"></span>${l.label}</td>
        <td data-margin="phase_margin">${m.phase_margin_deg == null ? '—' : `${fmtNum(m.phase_margin_deg, 3)}°`}</td>
        <td>${m.crossover_rad_s == null ? '—' : fmtNum(m.crossover_rad_s, 4)}</td>
        <td>${upper} / ${lower}</td>
        <td>${m.delay_margin_s == null ? '—' : `${fmtNum(m.delay_margin_s * 1000, 3)} ms`}</td>
        <td>${m.stable ? 'stable' : 'unstable'}</td></tr>`;
    }).join('');
    // colours through the CSSOM: the page's CSP refuses inline style attributes
    for (const sw of /** @type {NodeListOf<HTMLElement>} */ (r.querySelectorAll('#margin-table .swatch[data-color]'))) sw.style.background = sw.dataset.color;
    this._markDesign(sc);
  }

  // ---- the pole map over (a, p) (POST /api/v1/map) ----

  _mapKey(sc) {
    // everything but the two map axes: a change there makes the map stale
    const c = JSON.parse(JSON.stringify(sc ?? {}));
    if (c.controller) {
      delete c.controller.outer_pole;
      delete c.controller.inner_pole;
    }
    return JSON.stringify(c);
  }

  _markDesign(sc) {
    const c = sc?.controller ?? {};
    this.heatmap.setMarker({ x: c.outer_pole, y: c.inner_pole });
    const st = this.root.querySelector('[data-map-status]');
    if (this.map && this.map.key !== this._mapKey(sc) && !this.mapAbort) st.textContent = 'the plant or sensors changed since this map: compute it again';
  }

  async runMap() {
    const r = this.root;
    const num = (n) => Number(r.querySelector(`[name="${n}"]`).value);
    const [a0, a1, p0, p1, n] = ['map_a_min', 'map_a_max', 'map_p_min', 'map_p_max', 'map_n'].map(num);
    const st = r.querySelector('[data-map-status]');
    if (!(a0 > 0 && a1 > a0 && p0 > 0 && p1 > p0 && Number.isInteger(n) && n >= 2 && n <= 100)) {
      st.textContent = 'need 0 < from < to on both axes and 2 to 100 cells per axis';
      return;
    }
    if (this.mapAbort) this.mapAbort.abort();
    const ctl = new AbortController();
    this.mapAbort = ctl;
    const base = this.getScenario();
    const body = {
      base,
      x: { path: MAP_X, start: a0, stop: a1, num: n },
      y: { path: MAP_Y, start: p0, stop: p1, num: n },
      metrics: MAP_METRICS.filter((m) => m !== 'spectral_radius'),
    };
    st.textContent = `computing ${n * n} runs…`;
    r.querySelector('[data-action="map"]').disabled = true;
    const t0 = performance.now();
    try {
      let m = null;
      for (let attempt = 0; ; attempt++) {
        try {
          m = await api('/api/v1/map', { method: 'POST', body, signal: ctl.signal });
          break;
        } catch (e) {
          // the server computes a few maps at once and asks the rest to retry (429)
          if (!(e instanceof ApiError && e.status === 429) || attempt >= 20) throw e;
          st.textContent = 'the server is busy with other maps: retrying…';
          await new Promise((res) => setTimeout(res, 1000));
          if (ctl.signal.aborted) return;
        }
      }
      if (ctl.signal.aborted) return;
      m.metrics.spectral_radius = m.spectral_radius;
      this.map = { data: m, key: this._mapKey(base) };
      const nStable = m.stable.flat().filter(Boolean).length;
      st.textContent = `${n * n} runs in ${((performance.now() - t0) / 1000).toFixed(2)} s · ${nStable} stable`;
      this._renderMap();
      this._markDesign(this.getScenario());
      this.mapsDone += 1;
    } catch (e) {
      if (isAbort(e)) return;
      st.textContent = `map failed: ${e.message}`;
    } finally {
      if (this.mapAbort === ctl) {
        this.mapAbort = null;
        r.querySelector('[data-action="map"]').disabled = false;
      }
    }
  }

  _renderMap() {
    const metric = this.root.querySelector('[name="map_metric"]').value;
    if (this.map) this.heatmap.set(this.map.data, metric, { x: 'outer pole a [rad/s]', y: 'inner pole p [rad/s]', metric: metricLabel(metric) });
    this._renderMapHelp();
  }

  _renderMapHelp() {
    const metric = this.root.querySelector('[name="map_metric"]').value;
    const def = this.metricInfo?.[metric]?.definition;
    this.root.querySelector('[data-map-help]').textContent = def ? `${metricLabel(metric)}: ${def}` : '';
  }

  /** A click on the map: try that cell's (a, p) — the sliders move and the run starts. */
  pick(cell) {
    if (!this.setValues) return;
    this.setValues({ [MAP_X]: cell.x, [MAP_Y]: cell.y });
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
    renderSweep(this); // sweepview.js: with the kept sweep and the stale mark
  }

  /** The controls changed (or not): grey and label the sweep if it is no longer theirs. */
  markSweep(sc) {
    return markSweep(this, sc);
  }
}
