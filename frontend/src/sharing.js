// Sharing and export: the state in the URL (controls, view, trace mode, sweep settings, the
// baseline), the share link, CSV/JSON downloads and loading a run file back.

import { api, ApiError } from './api.js';
import { applyPreset, presetScenario, syncControls } from './controlpanel.js';
import { ALL_PATHS } from './controls.js';
import { buildCsv, runFileStem } from './csv.js';
import { $ } from './dom.js';
import { renderDisturbances } from './disturbances.js';
import { metricsDiffer, parseRunFile, runDocument } from './importrun.js';
import { currentView, pinBuffer, showView } from './panels.js';
import { bufferFromResponse } from './runbuffer.js';
import { clone, valuesFromScenario } from './scenario.js';
import { applyChanges, diffLeaves } from './scenariodiff.js';
import { ctx, run, scenario, state } from './state.js';
import { showError, toast } from './status.js';
import { SWEEP_FIELDS, decodeExtras, decodeState, encodeExtras, encodeState, presetFromQuery } from './urlstate.js';
import { compare, setTraceMode } from './compare.js';

let urlTimer = null;

/** The server's flexarm version (GET /healthz), for the files' metadata. */
export const meta = { version: /** @type {string | null} */ (null) };

export function loadVersion() {
  return api('/healthz')
    .then((h) => (meta.version = h?.version ?? null))
    .catch(() => null);
}

function sweepInputs() {
  const out = {};
  for (const name of SWEEP_FIELDS) {
    const el = /** @type {HTMLInputElement | null} */ (document.querySelector(`[data-panel="analysis"] [name="${name}"]`));
    if (!el) continue;
    // only what differs from the page's defaults (a <select>'s first metric is its default)
    const def = el.tagName === 'SELECT' ? null : el.defaultValue;
    if (el.value !== '' && el.value !== def) out[name] = el.value;
  }
  return out;
}

/** Fields of the scenario the controls do not hold, where it differs from its preset's. */
function baseExtras() {
  const preset = presetScenario(state.preset);
  if (!preset) return [];
  const controlled = new Set(ALL_PATHS);
  return diffLeaves(preset, state.base).filter((c) => !controlled.has(c.path) && !c.path.startsWith('reference.moves.0.'));
}

export function shareQuery() {
  const q0 = encodeState({ preset: state.preset, values: state.values, lockMass: state.lockMass }, state.base);
  const q = encodeExtras(q0, {
    view: currentView(),
    traces: compare.mode,
    sweep: sweepInputs(),
    baseline: run.baseline ? diffLeaves(scenario(), run.baseline.scenario) : null,
    extra: baseExtras(),
  });
  return state.exercise ? `exercise=${encodeURIComponent(state.exercise)}${q ? `&${q}` : ''}` : q;
}

export function shareUrl() {
  const q = shareQuery();
  return `${location.origin}${location.pathname}${q ? `?${q}` : ''}`;
}

export function scheduleUrlUpdate() {
  // history.replaceState is rate-limited by browsers: write at most ~3 times a second
  // and when the page is idle: replaceState costs a few ms, never in the frame of a redraw
  if (urlTimer) return;
  urlTimer = setTimeout(() => {
    const write = () => {
      urlTimer = null;
      writeUrl();
    };
    if (typeof requestIdleCallback === 'function') requestIdleCallback(write, { timeout: 1000 });
    else write();
  }, 300);
}

export function writeUrl() {
  const q = shareQuery();
  const url = `${location.pathname}${q ? `?${q}` : ''}`;
  if (url !== `${location.pathname}${location.search}`) history.replaceState(null, '', url);
}

export function restoreFromUrl() {
  const name = presetFromQuery(location.search);
  if (!(name && applyPreset(name))) applyPreset('paper');
  const extras = decodeExtras(location.search);
  if (extras.extra.length) {
    state.base = applyChanges(state.base, extras.extra);
    renderDisturbances();
  }
  const dec = decodeState(location.search, state.base, ALL_PATHS);
  Object.assign(state.values, dec.values);
  state.lockMass = dec.lockMass;
  if (state.lockMass) state.values['controller.design_tip_mass'] = state.values['plant.tip_mass'];
  syncControls();
  restoreView(extras);
}

/** The link's sweep settings, trace mode, view and baseline (the controls are restored). */
function restoreView(extras) {
  for (const [name, v] of Object.entries(extras.sweep)) {
    const el = /** @type {HTMLInputElement | null} */ (document.querySelector(`[data-panel="analysis"] [name="${name}"]`));
    if (!el) continue;
    if (el.tagName === 'SELECT' && ![.../** @type {HTMLSelectElement} */ (/** @type {unknown} */ (el)).options].some((o) => o.value === v)) continue;
    el.value = v;
  }
  if (extras.traces) setTraceMode(extras.traces, () => ctx.plots.redraw());
  if (extras.view) showView(extras.view);
  if (extras.baseline) restoreBaseline(extras.baseline);
}

/** Run the link's baseline (this scenario with the link's changes) and pin it. */
async function restoreBaseline(changes) {
  const sc = applyChanges(scenario(), changes);
  try {
    const resp = await api('/api/v1/simulate', { method: 'POST', body: sc });
    pinBuffer(bufferFromResponse(resp, { scenario: sc }));
  } catch (e) {
    toast(`The link's baseline could not be run: ${e.message}`);
  }
}

export function download(name, text, type) {
  const blob = new Blob([text], { type });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export function exportCsv() {
  const cur = run.current;
  if (!cur || cur.filled === 0) return;
  download(`${runFileStem(cur.scenario)}.csv`, buildCsv(cur, { version: meta.version }), 'text/csv');
}

/** The run as JSON (scenario, metrics, signals, version); before a run is done, the scenario. */
export function exportJson() {
  const cur = run.current?.done ? run.current : null;
  const doc = runDocument(cur ?? { scenario: scenario() }, { version: meta.version, preset: state.preset });
  download(`${runFileStem(doc.scenario)}.json`, `${JSON.stringify(doc)}\n`, 'application/json');
}

/** What the last import asked for: compared with the run it started once that is done. */
let pendingImport = null;

/**
 * Load a run file (or a bare scenario): validated first, here and by the server (which names
 * the field); only then the controls take its scenario and the run starts. A bad file leaves
 * everything as it was and says why in the error banner.
 * @param {string} text
 * @param {string} name
 * @param {() => void} startRun  scheduleRun of runcontrol.js
 */
export async function importRunText(text, name, startRun) {
  const status = $('[data-import-status]');
  let parsed;
  try {
    parsed = parseRunFile(text, name);
    await api('/api/v1/design', { method: 'POST', body: parsed.scenario });
  } catch (e) {
    const field = e instanceof ApiError && e.field ? String(e.field).replace(/^scenario\./, '') : null;
    const detail = String(e.message).replace(/^scenario\./, '');
    const why = e instanceof ApiError ? `${name}: scenario${field && !detail.startsWith(field) ? `.${field}: ` : '.'}${detail}` : e.message;
    showError(`Import failed, nothing changed: ${why}`);
    if (status) status.textContent = '';
    return false;
  }
  const sc = clone(parsed.scenario);
  if (parsed.preset && presetScenario(parsed.preset)) state.preset = parsed.preset;
  state.base = sc;
  state.values = valuesFromScenario(sc, ALL_PATHS);
  state.lockMass = false;
  syncControls();
  renderDisturbances();
  $('[data-error]').hidden = true;
  pendingImport = { name, metrics: parsed.metrics, seq: run.seq };
  if (status) status.textContent = `Imported ${name}: running it…`;
  startRun();
  return true;
}

/** A run finished: if it is the imported one, say whether it reproduced the file's metrics. */
export function checkImported(update) {
  const p = pendingImport;
  if (!p || run.seq <= p.seq || update.id !== run.latestId) return;
  pendingImport = null;
  const status = $('[data-import-status]');
  if (!status) return;
  if (update.error) {
    status.textContent = `Imported ${p.name}, but the server refused its run: ${update.error}`;
    return;
  }
  if (!p.metrics) {
    status.textContent = `Imported ${p.name} (a scenario): its run is shown.`;
    return;
  }
  const differ = metricsDiffer(p.metrics, update.metrics);
  const n = Object.keys(p.metrics).filter((k) => k in (update.metrics ?? {})).length;
  status.textContent = differ.length
    ? `Imported ${p.name}: this run differs from the file in ${differ.join(', ')} (another version of flexarm?).`
    : `Imported ${p.name}: the run reproduces its ${n} metrics.`;
}

/** The Import button: a file picker for run files. */
export function installImport(button, input, startRun) {
  button.addEventListener('click', () => input.click());
  input.addEventListener('change', async () => {
    const file = input.files?.[0];
    input.value = '';
    if (!file) return;
    if (file.size > 16 * 1024 * 1024) {
      showError(`Import failed, nothing changed: ${file.name} is too large (${(file.size / 1e6).toFixed(1)} MB)`);
      return;
    }
    await importRunText(await file.text(), file.name, startRun);
  });
  window.addEventListener('flexarm:update', (ev) => checkImported(/** @type {CustomEvent} */ (ev).detail));
}

export async function share() {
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
