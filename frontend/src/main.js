// flexarm dashboard: controls -> websocket run stream -> live plots, metrics, 3D view.

import 'uplot/dist/uPlot.min.css';
import './style.css';

import { api, isAbort } from './api.js';
import { CONTROL_GROUPS, CONTROLS, ALL_PATHS, DISCRETIZATIONS, stepDecimals, withinBounds } from './controls.js';
import { DEFAULT_SCENARIO, buildScenario, clone, getPath, idealScenario, valuesFromScenario } from './scenario.js';
import { encodeState, decodeState, presetFromQuery } from './urlstate.js';
import { RunBuffer, bufferFromResponse, snapshot } from './runbuffer.js';
import { buildCsv, runFileStem } from './csv.js';
import { baselineOnGrid, idealOnGrid, limitLines } from './plotdata.js';
import { METRIC_DEFS, fmtMetric, fmtNum, fmtTf, metricDelta, fmtCoef } from './format.js';
import { Stream, getTabId, newTabId, isCurrentFrame, streamUrl } from './stream.js';
import { TimePlots } from './plots.js';
import { AnalysisView } from './analysis.js';
import { RunScheduler } from './scheduler.js';
import { FrameCap, detectRenderer, frameInterval, hideViserChrome, isSoftwareRenderer } from './viewer3d.js';

const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));

// ---------------------------------------------------------------- state

const state = {
  preset: 'paper',
  base: clone(DEFAULT_SCENARIO), // the preset's scenario; controls are written over it
  values: valuesFromScenario(DEFAULT_SCENARIO, ALL_PATHS),
  lockMass: false,
  realtime: false,
};
let presets = [];
let fieldBounds = {}; // path -> {gt, ge, lt, le} from GET /api/v1/fields

const run = {
  seq: 0,
  latestId: null,
  latestScenario: null,
  sentAt: 0,
  current: null, // RunBuffer of the latest run
  ideal: null, // {key, buf}
  idealAbort: null,
  baseline: null, // RunBuffer snapshot
  cursorStart: null,
  cursorEnd: 0,
};

function scenario() {
  return buildScenario(state.base, state.values, { lockMass: state.lockMass });
}

// ---------------------------------------------------------------- tab id

async function uniqueTabId() {
  // sessionStorage survives reloads (same viser scene) but a duplicated tab copies it: ask the
  // other tabs whether the id is taken, and take a fresh one if so.
  let id = getTabId(window.sessionStorage);
  if (typeof BroadcastChannel === 'undefined') return { id, channel: null };
  const channel = new BroadcastChannel('flexarm-tab-ids');
  const nonce = newTabId();
  const taken = await new Promise((resolve) => {
    const timer = setTimeout(() => resolve(false), 60);
    channel.onmessage = (ev) => {
      if (ev.data?.type === 'taken' && ev.data.nonce === nonce) {
        clearTimeout(timer);
        resolve(true);
      }
    };
    channel.postMessage({ type: 'who', id, nonce });
  });
  if (taken) {
    id = newTabId();
    try {
      window.sessionStorage.setItem('flexarm.tabId', id);
    } catch {
      /* ignore */
    }
  }
  channel.onmessage = (ev) => {
    if (ev.data?.type === 'who' && ev.data.id === id && ev.data.nonce !== nonce) {
      channel.postMessage({ type: 'taken', id, nonce: ev.data.nonce });
    }
  };
  return { id, channel };
}

// ---------------------------------------------------------------- controls

const ctlEls = {}; // path -> {row, range, num, def}

function buildControls() {
  const root = $('#controls');
  for (const group of CONTROL_GROUPS) {
    const sec = document.createElement('section');
    sec.className = 'group';
    sec.innerHTML = `<h2>${group.title}</h2>`;
    for (const def of group.controls) {
      const row = document.createElement('div');
      row.className = 'ctl';
      row.dataset.ctl = def.path;
      const id = `ctl-${def.path.replaceAll('.', '-')}`;
      row.innerHTML = `
        <div class="ctl-head">
          <label for="${id}" title="${def.help}">${def.label}</label>
          <span class="ctl-num"><input type="number" data-num="${def.path}" aria-label="${def.label} [${def.unit}]" step="any" /><span class="unit">${def.unit}</span></span>
        </div>
        <input type="range" id="${id}" name="${def.path}" min="${def.min}" max="${def.max}" step="${def.step}" title="${def.help}" />`;
      sec.appendChild(row);
      const range = row.querySelector('input[type=range]');
      const num = row.querySelector('input[type=number]');
      ctlEls[def.path] = { row, range, num, def };
      range.addEventListener('input', () => onControl(def.path, Number(range.value), 'range'));
      num.addEventListener('input', () => onNumber(def.path));
      num.addEventListener('change', () => onNumber(def.path));
      if (def.path === 'controller.design_tip_mass') {
        const lock = document.createElement('label');
        lock.className = 'check lock';
        lock.innerHTML = '<input type="checkbox" name="lock_mass" /> Design mass = true mass';
        sec.appendChild(lock);
      }
    }
    if (group.title === 'Controller') {
      const opts = document.createElement('div');
      opts.className = 'ctl-opts';
      opts.innerHTML = `
        <label>Discretization
          <select name="controller.discretization">${DISCRETIZATIONS.map((d) => `<option value="${d}">${d}</option>`).join('')}</select>
        </label>
        <label class="check"><input type="checkbox" name="controller.anti_windup" /> Anti-windup</label>`;
      sec.appendChild(opts);
    }
    root.appendChild(sec);
  }
  $('[name="controller.discretization"]').addEventListener('change', (e) => onControl('controller.discretization', e.target.value));
  $('[name="controller.anti_windup"]').addEventListener('change', (e) => onControl('controller.anti_windup', e.target.checked));
  $('[name="lock_mass"]').addEventListener('change', (e) => {
    state.lockMass = e.target.checked;
    if (state.lockMass) state.values['controller.design_tip_mass'] = state.values['plant.tip_mass'];
    syncControls();
    scheduleRun();
  });
  $('[name="realtime"]').addEventListener('change', (e) => {
    state.realtime = e.target.checked;
    scheduleRun();
  });
}

/** Bound the sliders by the API's validation bounds (GET /api/v1/fields). */
function applyFieldBounds(fields) {
  fieldBounds = {};
  for (const f of fields ?? []) fieldBounds[f.path] = f;
  for (const def of CONTROLS) {
    const b = boundsOf(def.path);
    const el = ctlEls[def.path];
    if (!b || !el) continue;
    let { min, max } = def;
    if (b.le != null && b.le < max) max = b.le;
    if (b.lt != null && b.lt <= max) max = b.lt - def.step;
    if (b.ge != null && b.ge > min) min = b.ge;
    if (b.gt != null && b.gt >= min) min = b.gt + def.step;
    el.range.min = String(min);
    el.range.max = String(max);
    if (b.doc) el.row.querySelector('label').title = `${def.help} — ${b.doc}${b.unit ? ` [${b.unit}]` : ''}`;
  }
}

function boundsOf(path) {
  if (fieldBounds[path]) return fieldBounds[path];
  if (path === 'reference.moves.0.to') return fieldBounds['reference.moves.to'] ?? null;
  if (path === 'reference.moves.0.duration') return fieldBounds['reference.moves.duration'] ?? { gt: 0 };
  return null;
}

function boundsText(b) {
  const parts = [];
  if (b.gt != null) parts.push(`> ${b.gt}`);
  if (b.ge != null) parts.push(`≥ ${b.ge}`);
  if (b.lt != null) parts.push(`< ${b.lt}`);
  if (b.le != null) parts.push(`≤ ${b.le}`);
  return parts.join(' and ');
}

function onNumber(path) {
  const el = ctlEls[path];
  const raw = el.num.value;
  const v = raw.trim() === '' ? NaN : Number(raw);
  const b = boundsOf(path) ?? {};
  const ok = withinBounds(v, b);
  el.row.classList.toggle('invalid', !ok);
  el.num.title = ok ? '' : `must be ${boundsText(b) || 'a number'}; the last valid value (${formatValue(path, state.values[path])}) is used`;
  if (!ok) return;
  onControl(path, v, 'num');
}

function onControl(path, value, from) {
  if (typeof value === 'number' && !Number.isFinite(value)) return;
  if (state.values[path] === value && from === 'num') {
    ctlEls[path]?.row.classList.remove('invalid');
    return; // a `change` after the `input` events: nothing new to run
  }
  state.values[path] = value;
  if (state.lockMass && (path === 'plant.tip_mass' || path === 'controller.design_tip_mass')) {
    state.values['plant.tip_mass'] = value;
    state.values['controller.design_tip_mass'] = value;
  }
  syncControls(from === 'range' ? path : null, from === 'num' ? path : null);
  scheduleRun();
}

/** Set several controls at once (the pole map's click) and run. */
function setControlValues(values) {
  Object.assign(state.values, values);
  syncControls();
  scheduleRun();
}

function formatValue(path, v) {
  const def = ctlEls[path]?.def;
  if (typeof v !== 'number' || !def) return String(v ?? '');
  const d = Math.max(stepDecimals(def.step), 0);
  // show what the value needs, at least the slider's precision, without float noise
  const s = Number(v.toPrecision(10));
  const fixed = s.toFixed(d);
  return Number(fixed) === s ? fixed : String(s);
}

/** Write the state into every control (skipping the element the user is editing). */
function syncControls(skipRange = null, skipNum = null) {
  for (const def of CONTROLS) {
    const el = ctlEls[def.path];
    const v = state.values[def.path];
    if (def.path !== skipRange) el.range.value = String(v);
    if (def.path !== skipNum) {
      el.num.value = formatValue(def.path, v);
      el.row.classList.remove('invalid');
    }
  }
  const locked = state.lockMass;
  ctlEls['controller.design_tip_mass'].range.disabled = locked;
  ctlEls['controller.design_tip_mass'].num.disabled = locked;
  ctlEls['controller.design_tip_mass'].row.classList.toggle('locked', locked);
  $('[name="lock_mass"]').checked = locked;
  $('[name="controller.discretization"]').value = state.values['controller.discretization'];
  $('[name="controller.anti_windup"]').checked = !!state.values['controller.anti_windup'];
  $('[name="realtime"]').checked = state.realtime;
  const sel = $('[name="preset"]');
  if (sel.value !== state.preset && presets.some((p) => p.name === state.preset)) sel.value = state.preset;
  const p = presets.find((x) => x.name === state.preset);
  $('[data-preset-desc]').textContent = p ? p.description : '';
}

// ---------------------------------------------------------------- presets

function fillPresets() {
  const sel = $('[name="preset"]');
  sel.innerHTML = '';
  for (const p of presets) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.title || p.name;
    o.title = p.description || '';
    sel.appendChild(o);
  }
  if (!presets.some((p) => p.name === 'paper')) {
    const o = document.createElement('option');
    o.value = 'paper';
    o.textContent = "The paper's platform";
    sel.prepend(o);
  }
  sel.addEventListener('change', () => {
    applyPreset(sel.value);
    scheduleRun();
  });
}

function presetScenario(name) {
  const p = presets.find((x) => x.name === name);
  return p ? clone(p.scenario) : name === 'paper' ? clone(DEFAULT_SCENARIO) : null;
}

function applyPreset(name) {
  const sc = presetScenario(name);
  if (!sc) return false;
  state.preset = name;
  state.base = sc;
  state.values = valuesFromScenario(sc, ALL_PATHS);
  const m = state.values['plant.tip_mass'];
  const md = state.values['controller.design_tip_mass'];
  if (Math.abs(m - md) > 1e-12) state.lockMass = false;
  syncControls();
  return true;
}

// ---------------------------------------------------------------- URL state

let urlTimer = null;
function shareQuery() {
  return encodeState({ preset: state.preset, values: state.values, lockMass: state.lockMass }, state.base);
}
function shareUrl() {
  const q = shareQuery();
  return `${location.origin}${location.pathname}${q ? `?${q}` : ''}`;
}
function scheduleUrlUpdate() {
  // history.replaceState is rate-limited by browsers: write at most ~3 times a second
  if (urlTimer) return;
  urlTimer = setTimeout(() => {
    urlTimer = null;
    writeUrl();
  }, 300);
}
function writeUrl() {
  const q = shareQuery();
  const url = `${location.pathname}${q ? `?${q}` : ''}`;
  if (url !== `${location.pathname}${location.search}`) history.replaceState(null, '', url);
}

function restoreFromUrl() {
  const name = presetFromQuery(location.search);
  if (!(name && applyPreset(name))) applyPreset('paper');
  const dec = decodeState(location.search, state.base, ALL_PATHS);
  Object.assign(state.values, dec.values);
  state.lockMass = dec.lockMass;
  if (state.lockMass) state.values['controller.design_tip_mass'] = state.values['plant.tip_mass'];
  syncControls();
}

// ---------------------------------------------------------------- runs

const scheduler = new RunScheduler({ start: () => startRun(), canHold: () => !state.realtime });
function scheduleRun() {
  scheduler.request();
}
function runSettled() {
  scheduler.settled();
}

let stream = null;
let tabId = null;
let plots = null;
let analysis = null;

function startRun() {
  const sc = scenario();
  const id = `${tabId}-${++run.seq}`;
  run.latestId = id;
  run.latestScenario = sc;
  run.sentAt = performance.now();
  window.__lastSent = { id, t: run.sentAt };
  stream.run({ type: 'run', id, scenario: sc, pace: state.realtime ? 'realtime' : 'fast' });
  // a fast run takes the main thread for a moment: the (software) 3D waits; a real-time run
  // trickles in and the 3D arm is what the student watches
  setBusy(!state.realtime);
  setStatus('running', `run ${run.seq}: computing…`);
  scheduleUrlUpdate();
}

function idealKey(sc) {
  return JSON.stringify(idealScenario(sc));
}

let idealTimer = null;
function scheduleIdeal(sc) {
  // the ideal overlay is a second simulation: fetch it once the controls rest for a moment,
  // so a drag does not double the server's work (and the first load gets it at once)
  clearTimeout(idealTimer);
  const delay = run.ideal || run.idealPending ? 120 : 0;
  idealTimer = setTimeout(() => fetchIdeal(sc), delay);
}

async function fetchIdeal(sc) {
  const key = idealKey(sc);
  if (run.ideal && run.ideal.key === key) return; // friction / noise changed only: same ideal run
  if (run.idealPending === key) return;
  if (run.idealAbort) run.idealAbort.abort();
  const ctl = new AbortController();
  run.idealAbort = ctl;
  run.idealPending = key;
  try {
    const resp = await api('/api/v1/simulate', { method: 'POST', body: idealScenario(sc), signal: ctl.signal });
    if (ctl.signal.aborted) return;
    run.ideal = { key, buf: bufferFromResponse(resp) };
    if (run.current && idealKey(run.current.scenario) === key) {
      plots.setContext({ ideal: idealOnGrid(run.ideal.buf, run.current) });
      requestRedraw();
      renderMetrics();
    }
  } catch (e) {
    if (!isAbort(e)) run.ideal = null;
  } finally {
    if (run.idealPending === key) run.idealPending = null;
  }
}

function onFrame(msg) {
  if (!isCurrentFrame(msg, run.latestId)) return;
  switch (msg.type) {
    case 'started':
      return onStarted(msg);
    case 'chunk':
      if (!run.current || run.current.id !== msg.id) return;
      run.current.append(msg);
      requestRedraw();
      return;
    case 'done':
      return onDone(msg);
    case 'error':
      return onError(msg);
    case 'replay':
      startCursor();
      window.__lastReplay = { id: msg.id ?? null, t: performance.now() };
      return;
    default:
  }
}

function onStarted(msg) {
  const sc = run.latestScenario;
  const n = msg.n ?? 0;
  const dt = msg.dt ?? sc.sample_time ?? 0.002;
  const buf = new RunBuffer(n, dt, { id: msg.id, scenario: sc, design: msg.design ?? null });
  run.current = buf;
  clearError();
  $$('.ctl.invalid').forEach((r) => r.classList.remove('invalid'));
  const ideal = run.ideal && run.ideal.key === idealKey(sc) ? idealOnGrid(run.ideal.buf, buf) : null;
  plots.setContext({
    current: buf,
    ideal,
    base: baselineOnGrid(run.baseline, buf),
    limit: limitLines(n, getPath(sc, 'plant.voltage_limit') ?? 10),
  });
  requestRedraw();
  renderDesign(msg.design);
  // the server accepted the scenario: now the ideal overlay and the analysis of the same one
  // (asking before could only add a second error for an invalid scenario)
  scheduleIdeal(sc);
  analysis.refresh();
  $('#metric-rows').classList.add('stale');
  setStatus('running', `run ${run.seq}: streaming ${n} samples…`);
  startCursor();
  window.__lastStarted = { id: msg.id, t: performance.now(), n };
}

function onDone(msg) {
  const buf = run.current;
  if (!buf || buf.id !== msg.id) return;
  buf.metrics = msg.metrics ?? {};
  buf.done = true;
  cancelRedraw();
  plots.redraw();
  renderMetrics();
  renderWarnings();
  $('#metric-rows').classList.remove('stale');
  $('[data-action="csv"]').disabled = false;
  stream.settled(msg.id);
  setBusy(false);
  const ms = performance.now() - run.sentAt;
  setStatus('ok', `run ${run.seq}: ${buf.filled} samples · ${ms.toFixed(0)} ms`);
  window.__lastUpdate = { id: msg.id, t: performance.now(), metrics: buf.metrics, n: buf.filled };
  window.dispatchEvent(new CustomEvent('flexarm:update', { detail: window.__lastUpdate }));
  runSettled();
}

function onError(msg) {
  if (typeof msg.detail === 'string' && msg.detail.startsWith('replay')) {
    toast(msg.detail.replace(/^replay:\s*/, 'Replay: '));
    return;
  }
  const field = typeof msg.field === 'string' ? msg.field.replace(/^scenario\./, '') : null;
  const detail = String(msg.detail ?? 'error').replace(/^scenario\./, '');
  showError(field && !detail.startsWith(field) ? `${field}: ${detail}` : detail);
  if (field && ctlEls[field]) ctlEls[field].row.classList.add('invalid');
  $('#metric-rows').classList.remove('stale');
  stream.settled(msg.id);
  setBusy(false);
  setStatus('error', `run ${run.seq}: rejected`);
  window.__lastUpdate = { id: msg.id, t: performance.now(), error: msg.detail ?? 'error' };
  window.dispatchEvent(new CustomEvent('flexarm:update', { detail: window.__lastUpdate }));
  runSettled();
}

// Progressive redraws while chunks arrive: every frame for the usual runs; a long run (its cost
// grows with what is already drawn) at most every STREAM_REDRAW_MS. `done` always redraws.
const STREAM_REDRAW_MS = 150;
let redrawRaf = 0;
let redrawTimer = null;
let lastRedraw = 0;
function requestRedraw() {
  if (redrawRaf || redrawTimer) return;
  const n = run.current ? run.current.n : 0;
  const wait = n > 5000 ? STREAM_REDRAW_MS - (performance.now() - lastRedraw) : 0;
  const go = () => {
    redrawTimer = null;
    redrawRaf = requestAnimationFrame(() => {
      redrawRaf = 0;
      lastRedraw = performance.now();
      plots.redraw();
    });
  };
  if (wait > 0) redrawTimer = setTimeout(go, wait);
  else go();
}
function cancelRedraw() {
  if (redrawRaf) cancelAnimationFrame(redrawRaf);
  if (redrawTimer) clearTimeout(redrawTimer);
  redrawRaf = 0;
  redrawTimer = null;
}

// ---------------------------------------------------------------- real-time cursor

let cursorRaf = 0;
function startCursor() {
  const buf = run.current;
  if (!buf) return;
  run.cursorStart = performance.now();
  run.cursorEnd = buf.n > 0 ? (buf.n - 1) * buf.dt : 0;
  if (!cursorRaf) cursorRaf = requestAnimationFrame(tickCursor);
}
function tickCursor() {
  cursorRaf = 0;
  if (run.cursorStart == null) return;
  const t = (performance.now() - run.cursorStart) / 1000;
  const clock = $('[data-clock]');
  if (t > run.cursorEnd) {
    plots.setCursorTime(null);
    run.cursorStart = null;
    clock.textContent = `t = ${run.cursorEnd.toFixed(2)} s`;
    return;
  }
  plots.setCursorTime(t);
  clock.textContent = `t = ${t.toFixed(2)} s`;
  cursorRaf = requestAnimationFrame(tickCursor);
}

// ---------------------------------------------------------------- metrics, design, warnings

function buildMetricRows() {
  $('#metric-rows').innerHTML = METRIC_DEFS.map(
    (d) => `<tr>
      <th scope="row">${d.label}</th>
      <td class="num"><span data-metric="${d.key}"><b class="v">—</b>${d.unit ? ` <span class="unit">${d.unit}</span>` : ''}</span></td>
      <td class="num ideal-col"><span data-ideal="${d.key}">—</span></td>
      <td class="num delta-col"><span data-delta="${d.key}"></span></td>
    </tr>`,
  ).join('');
}

function renderMetrics() {
  // while a run streams, the previous run's numbers stay (greyed) until the new ones arrive
  if (run.current?.metrics) run.shown = { metrics: run.current.metrics, scenario: run.current.scenario };
  const cur = run.shown?.metrics ?? null;
  const base = run.baseline?.metrics ?? null;
  const shownSc = run.shown?.scenario ?? run.current?.scenario;
  const idealM = run.ideal && shownSc && run.ideal.key === idealKey(shownSc) ? run.ideal.buf.metrics : null;
  for (const d of METRIC_DEFS) {
    const el = $(`[data-metric="${d.key}"]`);
    const v = cur ? cur[d.key] : undefined;
    el.querySelector('.v').textContent = cur ? fmtMetric(d, v) : '—';
    el.dataset.value = v === undefined ? '' : String(v);
    el.classList.toggle('bad', (d.key === 'stable' && v === false) || (d.key === 'diverged' && v === true));
    $(`[data-ideal="${d.key}"]`).textContent = idealM ? fmtMetric(d, idealM[d.key]) : '—';
    const de = $(`[data-delta="${d.key}"]`);
    if (base && cur) {
      const { text, cls } = metricDelta(d, v, base[d.key]);
      de.textContent = text;
      de.className = `delta ${cls}`;
    } else {
      de.textContent = '';
      de.className = 'delta';
    }
  }
  document.body.classList.toggle('has-baseline', !!base);
}

function renderWarnings() {
  const m = run.current?.metrics ?? {};
  const sc = run.current?.scenario ?? scenario();
  const un = $('[data-warning="unstable"]');
  const unstable = m.stable === false;
  un.hidden = !unstable;
  un.textContent = unstable
    ? `Unstable: the sampled closed loop (true tip mass, discrete controller) has a pole outside the unit circle — spectral radius ${fmtNum(m.spectral_radius, 5)}.`
    : '';
  const sat = $('[data-warning="saturating"]');
  const saturating = (m.saturated_fraction ?? 0) > 0;
  sat.hidden = !saturating;
  sat.textContent = saturating
    ? `Saturating: |u| reaches the ±${fmtNum(getPath(sc, 'plant.voltage_limit'), 3)} V limit in ${(100 * m.saturated_fraction).toFixed(1)} % of the samples (peak ${fmtNum(m.peak_voltage, 3)} V).`
    : '';
  const dv = $('[data-warning="diverged"]');
  dv.hidden = !m.diverged;
  dv.textContent = m.diverged ? 'Diverged: the simulation blew up; the signals stop where they became non-finite.' : '';
}

function renderDesign(d) {
  if (!d) return;
  $('[data-controller="outer"]').textContent = fmtTf(d.outer);
  $('[data-controller="inner"]').textContent = fmtTf(d.inner);
  const thff = d.theta_m_ff;
  $('[data-controller="theta_m_ff"]').textContent = Number.isFinite(thff) ? `θm* = ${fmtCoef(thff)} θt*″ + θt*` : '—';
  const uc = d.uc_ff ?? {};
  $('[data-controller="uc_ff"]').textContent =
    Number.isFinite(uc.accel) && Number.isFinite(uc.vel) ? `u_c* = ${fmtCoef(uc.accel)} θm*″ + ${fmtCoef(uc.vel)} θm*′` : '—';
  const parts = [];
  if (Number.isFinite(d.omega0)) parts.push(`design ω₀ = ${fmtNum(d.omega0, 4)} rad/s`);
  if (Number.isFinite(d.A)) parts.push(`A = ${fmtNum(d.A, 4)}`);
  if (Number.isFinite(d.B)) parts.push(`B = ${fmtNum(d.B, 4)}`);
  const sc = run.current?.scenario;
  if (sc) {
    const c = getPath(sc, 'plant.stiffness'), m = getPath(sc, 'plant.tip_mass'), L = getPath(sc, 'plant.length');
    if (c > 0 && m > 0 && L > 0) parts.push(`true ω₀ = ${fmtNum(Math.sqrt(c / (m * L * L)), 4)} rad/s`);
  }
  $('[data-design-params]').textContent = parts.join(' · ');
  const method = getPath(sc, 'controller.discretization');
  $('[data-design-note]').textContent = method ? `${method}, Ts = ${fmtNum(getPath(sc, 'sample_time'), 3)} s` : '';
}

// ---------------------------------------------------------------- baseline

function pin() {
  const cur = run.current;
  if (!cur || !cur.done) {
    toast('Wait for the run to finish, then pin it.');
    return;
  }
  run.baseline = snapshot(cur);
  plots.setContext({ base: baselineOnGrid(run.baseline, cur) });
  plots.showSource('base', true);
  plots.redraw();
  renderMetrics();
  const c = cur.scenario.controller, p = cur.scenario.plant;
  const chip = $('[data-baseline-chip]');
  chip.hidden = false;
  chip.textContent = `baseline: a = ${c.outer_pole}, p = ${c.inner_pole}, m = ${p.tip_mass} kg`;
  $('[data-action="clear-baseline"]').disabled = false;
}

function clearBaseline() {
  run.baseline = null;
  plots.setContext({ base: null });
  plots.showSource('base', false);
  plots.redraw();
  renderMetrics();
  $('[data-baseline-chip]').hidden = true;
  $('[data-action="clear-baseline"]').disabled = true;
}

// ---------------------------------------------------------------- export

function download(name, text, type) {
  const blob = new Blob([text], { type });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

function exportCsv() {
  const cur = run.current;
  if (!cur || cur.filled === 0) return;
  download(`${runFileStem(cur.scenario)}.csv`, buildCsv(cur), 'text/csv');
}

function exportJson() {
  download(`${runFileStem(scenario())}.json`, `${JSON.stringify(scenario(), null, 2)}\n`, 'application/json');
}

async function share() {
  writeUrl();
  const url = shareUrl();
  const btn = $('[data-action="share"]');
  btn.dataset.shareUrl = url;
  let copied = false;
  try {
    if (navigator.clipboard && window.isSecureContext) {
      await navigator.clipboard.writeText(url);
      copied = true;
    }
  } catch {
    copied = false;
  }
  toast(copied ? 'Link copied to the clipboard' : 'Copy this link:', copied ? null : url);
}

let toastTimer = null;
function toast(text, url = null) {
  const el = $('[data-toast]');
  el.innerHTML = '';
  el.append(text);
  if (url) {
    const inp = document.createElement('input');
    inp.value = url;
    inp.readOnly = true;
    inp.className = 'toast-url';
    el.append(inp);
    setTimeout(() => inp.select(), 0);
  }
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => (el.hidden = true), url ? 8000 : 2200);
}

// ---------------------------------------------------------------- status, errors

function setStatus(kind, text) {
  const el = $('[data-status]');
  el.dataset.status = kind;
  $('[data-status-text]').textContent = text;
}
let connState = 'connecting';
function onConn(s) {
  connState = s;
  if (s === 'open') setStatus('ok', run.current ? $('[data-status-text]').textContent.replace('offline — ', '') : 'connected');
  else if (s === 'closed') setStatus('offline', 'offline — reconnecting…');
}

function showError(text) {
  const b = $('[data-error]');
  b.textContent = text;
  b.hidden = false;
}
function clearError() {
  $('[data-error]').hidden = true;
}

// ---------------------------------------------------------------- 3D frame-rate cap

const viewer = { cap: new FrameCap(), software: false, renderer: null, mode: 'auto', busy: false };
function setBusy(b) {
  viewer.busy = b;
  updateCap();
}
function updateCap() {
  viewer.cap.set(frameInterval(viewer.mode, { software: viewer.software, busy: viewer.busy }));
}

// ---------------------------------------------------------------- views

function showView(name) {
  $$('[data-view]').forEach((b) => b.setAttribute('aria-selected', String(b.dataset.view === name)));
  $$('[data-panel]').forEach((p) => (p.hidden = p.dataset.panel !== name));
  analysis.setVisible(name === 'analysis');
  if (name === 'response') plots.resize();
}

// ---------------------------------------------------------------- boot

async function boot() {
  buildControls();
  buildMetricRows();
  plots = new TimePlots($('#plots'));
  plots.showSource('base', false);
  analysis = new AnalysisView($('[data-panel="analysis"]'), { getScenario: () => run.current?.scenario ?? scenario(), setValues: setControlValues });

  const [{ id }, presetResp, fieldResp] = await Promise.all([
    uniqueTabId(),
    api('/api/v1/presets').catch(() => null),
    api('/api/v1/fields').catch(() => null),
  ]);
  tabId = id;
  window.__tabId = tabId;
  presets = presetResp?.presets ?? [];
  fillPresets();
  applyFieldBounds(fieldResp?.fields);
  restoreFromUrl();

  viewer.renderer = detectRenderer();
  viewer.software = isSoftwareRenderer(viewer.renderer);
  const frame = $('#viewer');
  frame.addEventListener('load', () => {
    viewer.cap.install(frame.contentWindow);
    hideViserChrome(frame.contentWindow);
  });
  $('[name="viewer_rate"]').addEventListener('change', (e) => {
    viewer.mode = e.target.value;
    updateCap();
  });
  if (viewer.software) $('[name="viewer_rate"] option[value="auto"]').textContent = '3D: auto (capped)';
  updateCap();
  frame.src = `/viser/?tab=${encodeURIComponent(tabId)}`;
  // viser starts drawing before `load`: cap it as soon as its document exists
  const early = setInterval(() => {
    try {
      const w = frame.contentWindow;
      if (w && w.location.pathname.startsWith('/viser')) {
        viewer.cap.install(w);
        hideViserChrome(w);
        clearInterval(early);
      }
    } catch {
      clearInterval(early);
    }
  }, 20);
  setTimeout(() => clearInterval(early), 10000);
  stream = new Stream(streamUrl(location, tabId), { onMessage: onFrame, onStatus: onConn });

  $$('[data-view]').forEach((b) => b.addEventListener('click', () => showView(b.dataset.view)));
  $('[data-action="reset"]').addEventListener('click', () => {
    state.lockMass = false;
    applyPreset('paper');
    scheduleRun();
  });
  $('[data-action="pin"]').addEventListener('click', pin);
  $('[data-action="clear-baseline"]').addEventListener('click', clearBaseline);
  $('[data-action="csv"]').addEventListener('click', exportCsv);
  $('[data-action="json"]').addEventListener('click', exportJson);
  $('[data-action="share"]').addEventListener('click', share);
  $('[data-action="viewer-size"]').addEventListener('click', () => $('.viewer').classList.toggle('big'));
  $('[data-action="replay"]').addEventListener('click', () => {
    if (!stream.send({ type: 'replay' })) toast('Not connected');
  });

  window.__flexarm = { state, run, scenario, shareUrl, plots, analysis, viewer, get tabId() { return tabId; }, get conn() { return connState; } };
  scheduleRun();
}

boot().catch((e) => {
  showError(`The dashboard failed to start: ${e.message}`);
});
