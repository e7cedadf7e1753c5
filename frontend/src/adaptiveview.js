// Adaptive GPI on the page (SPEC 9): the toggle and the estimator's settings in the sidebar, the
// estimate ω̂0 plotted against the true ω0 with the identification instant marked, and the
// "fixed vs adaptive" compare view (two real runs: the streamed one and its twin with the
// toggle flipped, from POST /api/v1/simulate). The logic it shows is adaptive.js's.

import './adaptive.css';
import uPlot from 'uplot';
import { api, isAbort } from './api.js';
import { $ } from './dom.js';
import { COLORS } from './plotdata.js';
import { fmtNum, tickLabel } from './format.js';
import { lab } from './exercise.js';
import { lockedControls } from './exercisecheck.js';
import { scheduleRun } from './runcontrol.js';
import { bufferFromResponse } from './runbuffer.js';
import { isCurrentFrame } from './stream.js';
import { ctx, run, scenario, state } from './state.js';
import { noteAdaptive } from './testhooks.js';
import {
  ADAPTIVE_SETTINGS,
  COMPARE_PRESET,
  ENABLED_PATH,
  adaptiveFieldOf,
  checkSetting,
  compareSummary,
  estimateCaption,
  estimateOf,
  estimatePlotData,
  isAdaptive,
  markerLabel,
  pairRuns,
  serverReason,
  withAdaptive,
} from './adaptive.js';

const EST_COLOR = COLORS.live;
const TRUE_COLOR = COLORS.ref;
const DESIGN_COLOR = '#6e7781';
const FIXED_COLOR = COLORS.ideal;
const LOCK_REASON = 'fixed by the exercise';

/** The omega0_hat signal of the latest run, as its chunks arrive (RunBuffer keeps SPEC 4's). */
const est = { id: /** @type {string | null} */ (null), hat: new Float64Array(0), filled: 0 };
/** The compare view: open or not, the twin run being fetched, the last comparison shown. */
const cmp = {
  open: false,
  abort: /** @type {AbortController | null} */ (null),
  key: '',
  lastPreset: /** @type {string | null} */ (null),
};
/** @type {Record<string, {row: HTMLElement, num: HTMLInputElement, why: HTMLElement, server: boolean}>} */
const rows = {};
const els = {};
/** @type {{estimate: any, compare: any}} */
const plots = { estimate: null, compare: null };

function h(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

// ------------------------------------------------------------------ sidebar: toggle + settings

function buildSidebar() {
  const sec = h('section', 'group adaptive-group');
  sec.dataset.card = 'adaptive';
  sec.innerHTML = `
    <h2>Adaptive GPI</h2>
    <label class="check"><input type="checkbox" name="${ENABLED_PATH}" aria-describedby="adaptive-help" /> Identify the payload online and retune</label>
    <p class="muted small adaptive-help" id="adaptive-help">An algebraic estimator finds ω0 of the real arm from the measured hub angle and torque while the move excites it; the outer loop, the hub reference and the feedforward then switch to it without a jump in the voltage (SPEC 9).</p>
    <details class="adaptive-settings" data-adaptive-settings><summary>Estimator settings</summary><div data-adaptive-rows></div></details>
    <button type="button" data-action="adaptive-compare" title="Run this scenario with the fixed and the adaptive controller and compare them">Compare fixed vs adaptive</button>`;
  const box = /** @type {HTMLElement} */ (sec.querySelector('[data-adaptive-rows]'));
  for (const def of ADAPTIVE_SETTINGS) {
    const id = `ctl-${def.path.replaceAll('.', '-')}`;
    const row = h('div', 'ctl adaptive-ctl');
    row.dataset.ctl = def.path;
    const b = ctx.fieldBounds[def.path];
    const help = b?.doc ? `${def.help} — ${b.doc}` : def.help;
    row.innerHTML = `
      <div class="ctl-head">
        <label for="${id}" title="${help}">${def.label}</label>
        <span class="ctl-num"><input type="number" id="${id}" name="${def.path}" data-num="${def.path}" step="${def.step}" aria-describedby="${id}-why" /><span class="unit">${def.unit}</span></span>
      </div>
      <p class="invalid-reason" id="${id}-why" aria-live="polite"></p>`;
    box.appendChild(row);
    const num = /** @type {HTMLInputElement} */ (row.querySelector('input'));
    const why = /** @type {HTMLElement} */ (row.querySelector('.invalid-reason'));
    rows[def.path] = { row, num, why, server: false };
    num.addEventListener('input', () => onSetting(def));
    num.addEventListener('change', () => onSetting(def));
  }
  const toggle = /** @type {HTMLInputElement} */ (sec.querySelector(`[name="${ENABLED_PATH}"]`));
  toggle.addEventListener('change', () => {
    state.values[ENABLED_PATH] = toggle.checked;
    const why = $('[data-export-why]');
    if (why) why.hidden = true; // a reason given for the other controller
    scheduleRun();
  });
  sec.querySelector('[data-action="adaptive-compare"]').addEventListener('click', () => setCompareOpen(!cmp.open));
  $('#controls').after(sec);
  els.toggle = toggle;
  els.sidebar = sec;
}

function setReason(path, text, { server = false } = {}) {
  const r = rows[path];
  if (!r) return;
  r.why.textContent = text;
  r.server = !!text && server;
  r.row.classList.toggle('invalid', !!text);
  r.num.setAttribute('aria-invalid', String(!!text));
  r.num.title = text;
  if (text) /** @type {HTMLDetailsElement} */ (els.sidebar.querySelector('[data-adaptive-settings]')).open = true;
}

function onSetting(def) {
  const r = rows[def.path];
  const res = checkSetting(def, r.num.value, ctx.fieldBounds[def.path], state.values[def.path]);
  setReason(def.path, res.why);
  if (!res.ok || state.values[def.path] === res.value) return;
  state.values[def.path] = res.value;
  scheduleRun();
}

/** ctx.syncHooks: the controls' values into the toggle and the boxes; exercise locks. */
function syncAdaptive() {
  els.toggle.checked = state.values[ENABLED_PATH] === true;
  const locked = new Set(lab.current ? lockedControls(lab.current, [ENABLED_PATH, ...ADAPTIVE_SETTINGS.map((d) => d.path)]) : []);
  els.toggle.disabled = locked.has(ENABLED_PATH);
  els.toggle.title = els.toggle.disabled ? LOCK_REASON : '';
  for (const def of ADAPTIVE_SETTINGS) {
    const r = rows[def.path];
    const v = state.values[def.path];
    const editing = document.activeElement === r.num && r.row.classList.contains('invalid');
    if (!editing) {
      r.num.value = v === undefined || v === null ? '' : String(Number(Number(v).toPrecision(10)));
      if (!r.server) setReason(def.path, '');
    }
    r.num.disabled = locked.has(def.path);
  }
  // choosing the preset whose lesson is the comparison opens it; leaving that preset closes it
  if (state.preset !== cmp.lastPreset) {
    if (state.preset === COMPARE_PRESET) setCompareOpen(true);
    else if (cmp.lastPreset === COMPARE_PRESET) setCompareOpen(false);
    cmp.lastPreset = state.preset;
  }
}

// ------------------------------------------------------------------ the estimate card

function axes() {
  const ax = { values: (u, splits) => splits.map(tickLabel), stroke: '#57606a', grid: { stroke: '#eaeef2' }, ticks: { stroke: '#d0d7de' } };
  return [{ ...ax, size: 30 }, { ...ax, size: 46 }];
}

/** uPlot options shared by this view's time plots (estimate, compare): the rest is theirs. */
function timePlotOptions(width, height, series, extra = {}) {
  return {
    width,
    height,
    pxAlign: false,
    cursor: { drag: { x: false, y: false } },
    legend: { live: false },
    scales: { x: { time: false } },
    axes: axes(),
    series,
    ...extra,
  };
}

function buildEstimateCard() {
  const card = h('section', 'card adaptive-estimate');
  card.dataset.card = 'adaptive-estimate';
  card.hidden = true;
  card.innerHTML = `
    <header><h3>Adaptive: ω0 estimate</h3><span class="muted">estimate against the true arm</span><span class="unit">[rad/s]</span></header>
    <div class="plot-body adaptive-plot" role="img" aria-label="Estimated ω0 against the true ω0 of the arm [rad/s], with the identification instant" aria-describedby="adaptive-est-alt"></div>
    <p class="adaptive-caption" data-adaptive-caption aria-live="polite"></p>
    <p class="sr-only" id="adaptive-est-alt"></p>`;
  $('.card.metrics').after(card);
  const body = /** @type {HTMLElement} */ (card.querySelector('.plot-body'));
  const u = new uPlot(
    timePlotOptions(body.clientWidth || 400, 170, [
      { label: 't [s]' },
      { label: 'ω̂0 estimate', stroke: EST_COLOR, width: 2, spanGaps: false, points: { show: false } },
      { label: 'true ω0', stroke: TRUE_COLOR, width: 1.25, dash: [5, 4], points: { show: false } },
      { label: 'design ω0', stroke: DESIGN_COLOR, width: 1.25, dash: [2, 3], points: { show: false } },
    ], { hooks: { draw: [() => placeMarker()] } }),
    [[], [], [], []],
    body,
  );
  const marker = h('div', 'id-marker');
  marker.dataset.identifiedMarker = '';
  marker.hidden = true;
  const label = h('span', 'id-marker-label');
  marker.appendChild(label);
  u.over.appendChild(marker);
  plots.estimate = u;
  els.estimate = card;
  els.estBody = body;
  els.marker = marker;
  els.markerLabel = label;
  els.caption = card.querySelector('[data-adaptive-caption]');
  els.estAlt = card.querySelector('#adaptive-est-alt');
  new ResizeObserver(() => resizePlot(plots.estimate, els.estBody)).observe(body);
}

function resizePlot(u, body) {
  if (!u || !body) return;
  const w = Math.max(200, body.clientWidth);
  if (Math.abs(w - u.width) > 1) u.setSize({ width: w, height: u.height });
}

let markerAt = null; // identified_at of the run drawn [s]

/** The identification marker: a vertical line over the plot at identified_at, labelled. */
function placeMarker() {
  const u = plots.estimate;
  const m = els.marker;
  if (!u || !m) return;
  if (markerAt == null || u.scales.x.min == null) {
    m.hidden = true;
    return;
  }
  const x = u.valToPos(markerAt, 'x');
  const w = u.over.clientWidth || u.bbox.width / devicePixelRatio;
  if (!(x >= 0 && x <= w)) {
    m.hidden = true;
    return;
  }
  m.hidden = false;
  m.style.transform = `translateX(${x.toFixed(1)}px)`;
  m.classList.toggle('flip', x > w * 0.6); // the label on the side with room
  noteAdaptive({ marker: { t: markerAt, x, tAtX: u.posToVal(x, 'x'), label: els.markerLabel.textContent } });
}

function renderEstimate() {
  const buf = run.current;
  const card = els.estimate;
  if (!buf || !isAdaptive(buf.scenario)) {
    card.hidden = true;
    markerAt = null;
    noteAdaptive({ estimate: null, marker: null });
    return;
  }
  card.hidden = false;
  const design = buf.design ?? {};
  const filled = est.id === buf.id ? est.filled : 0;
  const hat = est.id === buf.id ? est.hat : new Float64Array(buf.n).fill(NaN);
  const data = estimatePlotData(buf.data.t, hat, filled, design.true_omega0, design.omega0);
  const m = buf.done ? buf.metrics : null;
  markerAt = m && Number.isFinite(m.identified_at) ? m.identified_at : null;
  els.markerLabel.textContent = markerLabel(markerAt);
  const cap = estimateCaption(buf.scenario, m, design);
  els.caption.textContent = cap.text;
  els.caption.dataset.kind = cap.kind;
  const e = estimateOf(hat, filled);
  els.estAlt.textContent = `${cap.text} True ω0 ${fmtNum(design.true_omega0, 5)} rad/s, design ω0 ${fmtNum(design.omega0, 5)} rad/s.`;
  resizePlot(plots.estimate, els.estBody);
  plots.estimate.setData(data, true);
  noteAdaptive({
    estimate: {
      id: buf.id,
      done: buf.done,
      kind: cap.kind,
      caption: cap.text,
      first_index: e.index,
      first_t: e.index >= 0 ? buf.data.t[e.index] : null,
      omega0_hat: Number.isFinite(e.last) ? e.last : null,
      true_omega0: data[2][0],
      design_omega0: data[3][0],
      identified_at: markerAt,
    },
  });
}

// ------------------------------------------------------------------ the compare view

function buildCompareCard() {
  const card = h('section', 'card adaptive-compare');
  card.dataset.card = 'adaptive-compare';
  card.hidden = true;
  card.setAttribute('aria-labelledby', 'adaptive-compare-title');
  card.innerHTML = `
    <header><h3 id="adaptive-compare-title">Fixed vs adaptive GPI, same plant</h3><span class="muted" data-compare-status aria-live="polite"></span><button type="button" class="compare-close" data-action="compare-close">Close comparison</button></header>
    <div class="compare-grid">
      <div class="plot-body compare-plot" role="img" aria-label="Tip angle of the fixed and the adaptive run against the reference [rad]" aria-describedby="compare-alt"></div>
      <table class="small-table compare-table">
        <thead><tr><th scope="col">Metric</th><th scope="col" class="num">Fixed design</th><th scope="col" class="num">Adaptive</th></tr></thead>
        <tbody data-compare-rows></tbody>
      </table>
    </div>
    <p class="compare-summary" data-compare-summary></p>
    <p class="sr-only" id="compare-alt"></p>`;
  $('[data-panel="response"] .response-grid').before(card);
  const body = /** @type {HTMLElement} */ (card.querySelector('.plot-body'));
  plots.compare = new uPlot(
    timePlotOptions(body.clientWidth || 600, 220, [
      { label: 't [s]' },
      { label: 'θt* reference', stroke: TRUE_COLOR, width: 1.25, dash: [5, 4], points: { show: false } },
      { label: 'θt fixed design', stroke: FIXED_COLOR, width: 1.75, points: { show: false } },
      { label: 'θt adaptive', stroke: EST_COLOR, width: 2, points: { show: false } },
    ]),
    [[], [], [], []],
    body,
  );
  card.querySelector('[data-action="compare-close"]').addEventListener('click', () => setCompareOpen(false));
  els.compare = card;
  els.cmpBody = body;
  els.cmpStatus = card.querySelector('[data-compare-status]');
  els.cmpRows = card.querySelector('[data-compare-rows]');
  els.cmpSummary = card.querySelector('[data-compare-summary]');
  els.cmpAlt = card.querySelector('#compare-alt');
  new ResizeObserver(() => resizePlot(plots.compare, els.cmpBody)).observe(body);
}

function setCompareOpen(open) {
  cmp.open = open;
  els.compare.hidden = !open;
  const btn = els.sidebar.querySelector('[data-action="adaptive-compare"]');
  btn.setAttribute('aria-pressed', String(open));
  if (!open) {
    if (cmp.abort) cmp.abort.abort();
    cmp.key = '';
    noteAdaptive({ compare: null });
    return;
  }
  resizePlot(plots.compare, els.cmpBody);
  // the streamed run of what the controls say now is one side; else wait for its `done`
  const cur = run.current;
  if (cur?.done && cur.metrics && JSON.stringify(cur.scenario) === JSON.stringify(scenario())) refreshCompare();
  else els.cmpStatus.textContent = 'waiting for the run…';
}

/** Both runs of the comparison: the streamed one (run.current) and its twin from REST. */
async function refreshCompare() {
  const cur = run.current;
  if (!cmp.open || !cur?.done || !cur.metrics) return;
  const twinSc = withAdaptive(cur.scenario, !isAdaptive(cur.scenario));
  const key = `${cur.id}|${JSON.stringify(twinSc)}`;
  if (key === cmp.key) return;
  if (cmp.abort) cmp.abort.abort();
  const ctl = new AbortController();
  cmp.abort = ctl;
  cmp.key = key;
  els.cmpStatus.textContent = `running the ${isAdaptive(twinSc) ? 'adaptive' : 'fixed'} twin…`;
  try {
    const resp = await api('/api/v1/simulate', { method: 'POST', body: twinSc, signal: ctl.signal });
    if (ctl.signal.aborted || run.current !== cur) return;
    const twin = bufferFromResponse(resp, { scenario: twinSc });
    renderCompare(pairRuns(cur, twin));
  } catch (e) {
    if (isAbort(e)) return;
    cmp.key = '';
    els.cmpStatus.textContent = `the twin run failed: ${e.message}`;
  }
}

function renderCompare({ fixed, adaptive }) {
  const n = Math.min(fixed.filled, adaptive.filled);
  const t = Array.from(fixed.data.t.subarray(0, n));
  const ref = Array.from(adaptive.data.theta_t_ref.subarray(0, n));
  const nul = (a) => Array.from(a.subarray(0, n), (v) => (Number.isFinite(v) ? v : null));
  resizePlot(plots.compare, els.cmpBody);
  plots.compare.setData([t, ref, nul(fixed.data.theta_t), nul(adaptive.data.theta_t)], true);
  const mass = adaptive.scenario?.plant?.tip_mass;
  const { rows: table, text } = compareSummary(fixed.metrics, adaptive.metrics, mass);
  els.cmpRows.innerHTML = '';
  for (const r of table) {
    const tr = document.createElement('tr');
    tr.dataset.compareRow = r.key;
    const th = h('th', '', `${r.label}${r.unit ? ` [${r.unit}]` : ''}`);
    th.scope = 'row';
    const cell = (side, v, s) => {
      const td = h('td', 'num', s);
      td.dataset.compare = side;
      td.dataset.key = r.key;
      td.dataset.value = v == null ? '' : String(v);
      return td;
    };
    tr.append(th, cell('fixed', r.fixed, r.fixedText), cell('adaptive', r.adaptive, r.adaptiveText));
    els.cmpRows.appendChild(tr);
  }
  els.cmpSummary.textContent = text;
  els.cmpAlt.textContent = `Tip angle against the reference. ${text}`;
  els.cmpStatus.textContent = `both runs ready (${n} samples each)`;
  const pick = (b) => ({ id: b.id ?? null, scenario: b.scenario, metrics: b.metrics });
  noteAdaptive({ compare: { fixed: pick(fixed), adaptive: pick(adaptive), n, summary: text } });
}

// ------------------------------------------------------------------ the stream's frames

/** Every frame of the stream (after runcontrol's onFrame): the estimate signal, rejections. */
export function onAdaptiveFrame(msg) {
  if (!isCurrentFrame(msg, run.latestId)) return;
  if (msg.type === 'started') {
    est.id = msg.id;
    est.hat = new Float64Array(msg.n ?? 0).fill(NaN);
    est.filled = 0;
    for (const r of Object.values(rows)) {
      if (r.server) setReason(r.row.dataset.ctl, '');
      else if (r.why.textContent) r.row.classList.add('invalid'); // runcontrol clears every .ctl.invalid
    }
    if (cmp.open) els.cmpStatus.textContent = 'a new run: updating both…';
    renderEstimate();
  } else if (msg.type === 'chunk' && msg.id === est.id) {
    const a = msg.omega0_hat;
    const off = msg.offset | 0;
    if (!a || off < 0) return;
    const m = Math.min(a.length, est.hat.length - off);
    for (let i = 0; i < m; i++) {
      const v = a[i];
      est.hat[off + i] = v === null || v === undefined || !Number.isFinite(v) ? NaN : v;
    }
    est.filled = Math.max(est.filled, off + Math.max(m, 0));
  } else if (msg.type === 'done' && msg.id === est.id) {
    renderEstimate();
    refreshCompare();
  } else if (msg.type === 'error') {
    const field = adaptiveFieldOf(msg);
    if (field && field !== ENABLED_PATH) setReason(field, serverReason(msg, field), { server: true });
  }
}

/** Build the section, the cards and the hooks; call after the field bounds arrived, before the
 * URL state is restored (so a link to the comparison's preset opens it). */
export function installAdaptive() {
  buildSidebar();
  buildEstimateCard();
  buildCompareCard();
  ctx.syncHooks.push(syncAdaptive);
  syncAdaptive();
}
