// Run control: one run at a time over the stream (latest wins), its frames into the plots,
// the ideal overlay, progressive redraws and the real-time cursor.

import { api, isAbort } from './api.js';
import { $, $$ } from './dom.js';
import { getPath, idealScenario } from './scenario.js';
import { RunScheduler } from './scheduler.js';
import { scheduleUrlUpdate } from './sharing.js';
import { ctx, run, scenario, state } from './state.js';
import { clearError, onConn, setStatus, showError, status, toast } from './status.js';
import { noteMarks, noteReplay, noteSent, noteStarted, noteUpdate } from './testhooks.js';
import { markViewerOffline, seekArm, setBusy, viewer, viewerReconnected } from './viewerpanel.js';
import { metricsNote, plotMark, scenarioKey } from './livestate.js';
import { markMetrics, markPlots } from './livemarks.js';
import { fmtNum } from './format.js';
import { RunBuffer, bufferFromResponse } from './runbuffer.js';
import { baselineOnGrid, idealOnGrid, limitLines } from './plotdata.js';
import { ctlEls } from './controlpanel.js';
import { isCurrentFrame } from './stream.js';
import { renderDesign, renderMetrics, renderWarnings } from './panels.js';

const scheduler = new RunScheduler({ start: () => startRun(), canHold: () => !state.realtime });

export function scheduleRun() {
  scheduler.request();
  refreshMarks();
}

export function runSettled() {
  scheduler.settled();
}

export function startRun() {
  const sc = scenario();
  const id = `${ctx.tabId}-${++run.seq}`;
  run.latestId = id;
  run.latestScenario = sc;
  run.sentAt = performance.now();
  clearTimeout(idealTimer); // the ideal twin waits for controls at rest (scheduleIdeal at done)
  noteSent(id, run.sentAt);
  ctx.stream.run({ type: 'run', id, scenario: sc, pace: state.realtime ? 'realtime' : 'fast' });
  // a fast run takes the main thread for a moment: the (software) 3D waits; a real-time run
  // trickles in and the 3D arm is what the student watches
  setBusy(!state.realtime);
  setStatus('running', `run ${run.seq}: computing…`);
  scheduleUrlUpdate();
}

export function idealKey(sc) {
  return JSON.stringify(idealScenario(sc));
}

let idealTimer = null;

export function scheduleIdeal(sc) {
  // the ideal overlay is a second simulation: fetch it once the controls rest for a moment,
  // so a drag does not double the server's work (and the first load gets it at once)
  clearTimeout(idealTimer);
  const delay = run.ideal || run.idealPending ? 120 : 0;
  idealTimer = setTimeout(() => fetchIdeal(sc), delay);
}

export async function fetchIdeal(sc) {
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
      ctx.plots.setContext({ ideal: idealOnGrid(run.ideal.buf, run.current) });
      requestRedraw();
      renderMetrics();
    }
  } catch (e) {
    if (!isAbort(e)) run.ideal = null;
  } finally {
    if (run.idealPending === key) run.idealPending = null;
  }
}

export function onFrame(msg) {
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
      noteReplay(msg.id ?? null, performance.now());
      return;
    default:
  }
}

export function onStarted(msg) {
  const sc = run.latestScenario;
  const n = msg.n ?? 0;
  const dt = msg.dt ?? sc.sample_time ?? 0.002;
  const buf = new RunBuffer(n, dt, { id: msg.id, scenario: sc, design: msg.design ?? null });
  run.current = buf;
  run.failed = null;
  clearError();
  $$('.ctl.invalid').forEach((r) => r.classList.remove('invalid'));
  const ideal = run.ideal && run.ideal.key === idealKey(sc) ? idealOnGrid(run.ideal.buf, buf) : null;
  ctx.plots.setContext({
    current: buf,
    ideal,
    base: baselineOnGrid(run.baseline, buf),
    limit: limitLines(n, getPath(sc, 'plant.voltage_limit') ?? 10),
  });
  requestRedraw();
  renderDesign(msg.design);
  // the server accepted the scenario: now the analysis of the same one (asking before could
  // only add a second error for an invalid scenario); the ideal overlay once this run is drawn
  ctx.analysis.refresh();
  $('#metric-rows').classList.add('stale');
  setStatus('running', `run ${run.seq}: streaming ${n} samples…`);
  startCursor();
  noteStarted(msg.id, performance.now(), n);
  refreshMarks();
}

export function onDone(msg) {
  const buf = run.current;
  if (!buf || buf.id !== msg.id) return;
  buf.metrics = msg.metrics ?? {};
  buf.done = true;
  cancelRedraw();
  ctx.plots.redraw();
  renderMetrics();
  renderWarnings();
  $('#metric-rows').classList.remove('stale');
  $('[data-action="csv"]').disabled = false;
  ctx.stream.settled(msg.id);
  setBusy(false);
  const ms = performance.now() - run.sentAt;
  setStatus('ok', `run ${run.seq}: ${buf.filled} samples · ${ms.toFixed(0)} ms`);
  noteUpdate({ id: msg.id, t: performance.now(), metrics: buf.metrics, n: buf.filled });
  refreshMarks();
  // the ideal twin is a second simulation: asked after this run is drawn, so that it never
  // competes with it (on the server or for this page's main thread)
  scheduleIdeal(buf.scenario);
  runSettled();
}

export function onError(msg) {
  if (typeof msg.detail === 'string' && msg.detail.startsWith('replay')) {
    toast(msg.detail.replace(/^replay:\s*/, 'Replay: '));
    return;
  }
  const field = typeof msg.field === 'string' ? msg.field.replace(/^scenario\./, '') : null;
  const detail = String(msg.detail ?? 'error').replace(/^scenario\./, '');
  showError(field && !detail.startsWith(field) ? `${field}: ${detail}` : detail);
  if (field && ctlEls[field]) ctlEls[field].row.classList.add('invalid');
  $('#metric-rows').classList.remove('stale');
  ctx.stream.settled(msg.id);
  setBusy(false);
  setStatus('error', `run ${run.seq}: rejected`);
  run.failed = field ?? 'error';
  noteUpdate({ id: msg.id, t: performance.now(), error: msg.detail ?? 'error' });
  refreshMarks();
  runSettled();
}

// Progressive redraws while chunks arrive: every frame for the usual runs; a long run (its cost
// grows with what is already drawn) at most every STREAM_REDRAW_MS. `done` always redraws.

const STREAM_REDRAW_MS = 150;

let redrawRaf = 0;

let redrawTimer = null;

let lastRedraw = 0;

export function requestRedraw() {
  if (redrawRaf || redrawTimer) return;
  const n = run.current ? run.current.n : 0;
  // a fast run of the usual length is whole within a few ms: its `done` frame draws it once;
  // progressive redraws of it would only take the frames a drag needs (bench_dashboard.py)
  if (!state.realtime && n <= 5000 && run.current && !run.current.done) return;
  const wait = n > 5000 ? STREAM_REDRAW_MS - (performance.now() - lastRedraw) : 0;
  const go = () => {
    redrawTimer = null;
    redrawRaf = requestAnimationFrame(() => {
      redrawRaf = 0;
      lastRedraw = performance.now();
      ctx.plots.redraw();
    });
  };
  if (wait > 0) redrawTimer = setTimeout(go, wait);
  else go();
}

export function cancelRedraw() {
  if (redrawRaf) cancelAnimationFrame(redrawRaf);
  if (redrawTimer) clearTimeout(redrawTimer);
  redrawRaf = 0;
  redrawTimer = null;
}

let cursorRaf = 0;

export function startCursor() {
  const buf = run.current;
  if (!buf) return;
  run.cursorStart = performance.now();
  run.cursorEnd = buf.n > 0 ? (buf.n - 1) * buf.dt : 0;
  if (!cursorRaf) cursorRaf = requestAnimationFrame(tickCursor);
}

export function tickCursor() {
  cursorRaf = 0;
  if (run.cursorStart == null) return;
  const t = (performance.now() - run.cursorStart) / 1000;
  const clock = $('[data-clock]');
  if (t > run.cursorEnd) {
    ctx.plots.setCursorTime(null);
    run.cursorStart = null;
    clock.textContent = `t = ${run.cursorEnd.toFixed(2)} s`;
    return;
  }
  ctx.plots.setCursorTime(t);
  clock.textContent = `t = ${t.toFixed(2)} s`;
  cursorRaf = requestAnimationFrame(tickCursor);
}

// ---- live states that never lie: offline and stale marks, reconnection ----

/** A stale mark waits this long [ms] for the run on its way (a drag would flicker otherwise). */
const STALE_GRACE_MS = 400;

let staleTimer = null;

/** Mark the plots, the metrics and the sweep for what they show now (livestate.plotMark). */
export function refreshMarks() {
  if (!ctx.plots) return;
  const m = plotMark({
    online: status.conn === 'connected',
    hasRun: !!run.current,
    shownKey: scenarioKey(run.current?.scenario),
    controlsKey: scenarioKey(scenario()),
    failed: run.failed ?? null,
    inFlight: run.latestId != null && run.current?.id !== run.latestId,
  });
  clearTimeout(staleTimer);
  if (m.mark === 'stale' && !run.failed && !document.querySelector('[data-plot-mark][data-mark="stale"]:not([hidden])')) {
    staleTimer = setTimeout(() => applyMarks(m), STALE_GRACE_MS);
    applyMarks({ mark: null, text: '' });
  } else {
    applyMarks(m);
  }
  markViewerOffline(status.conn !== 'connected' && status.everOpen);
  ctx.analysis?.markSweep?.(scenario());
}

let lastMark = '';

function applyMarks(m) {
  const key = `${m.mark}|${m.text}`;
  if (key === lastMark) return; // a drag calls this per input: touch the DOM only on a change
  lastMark = key;
  markPlots(ctx.plots, m);
  markMetrics(document.querySelector('.card.metrics'), metricsNote(m), m.mark);
  noteMarks(m);
}

/**
 * The stream's state changed (Stream onStatus). Once it is open again after a loss (a restarted
 * server knows nothing of this tab), the 3D view gets its scale and camera back and, unless the
 * stream re-asks a run in flight itself, the controls' run is asked again: the plots are then
 * the server's again and the new 3D arm has a run to replay.
 * @param {'connecting' | 'open' | 'closed'} s
 */
export function onConnection(s) {
  const back = onConn(s);
  if (s === 'open') {
    viewerReconnected();
    if (back && !ctx.stream?.lastRun) scheduleRun();
  }
  refreshMarks();
}

/** The plots' cursor moved (hover or keys) to t: the arm and the clock follow. */
export function onCursorTime(t, idx) {
  run.cursorStart = null; // a replay's moving cursor gives way to the user's
  ctx.plots.setCursorTime(null);
  viewer.cursor = { t, idx };
  const clock = $('[data-clock]');
  if (clock) clock.textContent = `t = ${t.toFixed(3)} s`;
  seekArm(t);
}

/** The values at the cursor, for the screen reader's announcement. */
export function describeCursor(t, idx) {
  const buf = run.current;
  if (!buf) return `t = ${fmtNum(t, 4)} s`;
  const v = (sig) => {
    const a = buf.data[sig];
    return a && idx < buf.filled ? fmtNum(a[idx], 4) : '—';
  };
  return `t = ${fmtNum(t, 4)} s: tip angle ${v('theta_t')} rad, error ${v('error')} rad, voltage ${v('u')} V`;
}
