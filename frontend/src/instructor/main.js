// The instructor's class view (/instructor): the hand-ins table, live (polling), the designs on
// the (a, p) plane, CSV export, closing and clearing an exercise. Every student-supplied string
// goes in with textContent, never as markup.

import '../style.css';
import './instructor.css';

import { errorDetail } from '../api.js';
import { fmtNum } from '../format.js';
import { installProjector } from '../projector.js';
import { checksText, dashboardLink, lastId, mergeRows, summary } from './classview.js';
import { DesignPlane } from './plane.js';

const $ = (sel, root = document) => root.querySelector(sel);
const TOKEN_KEY = 'flexarm.instructorToken';
const POLL_MS = 2000;
const FULL_EVERY = 10; // polls; a full reload also catches rows cleared elsewhere

const state = { token: null, exercises: [], sessions: {}, rows: [], exercise: '', polls: 0, timer: null, busy: false };
let plane = null;

function readToken() {
  const h = new URLSearchParams(location.hash.slice(1));
  if (h.get('token')) {
    sessionStorage.setItem(TOKEN_KEY, h.get('token'));
    history.replaceState(null, '', location.pathname + location.search); // the token leaves the URL
  }
  return sessionStorage.getItem(TOKEN_KEY);
}

class AuthError extends Error {}

/**
 * The API with the instructor's token; AuthError on 401/403.
 * @param {string} path
 * @param {{method?: string, body?: any, raw?: boolean}} [opts]
 */
async function call(path, { method = 'GET', body = undefined, raw = false } = {}) {
  const init = { method, headers: { Authorization: `Bearer ${state.token}` } };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  const res = await fetch(path, init);
  if (res.status === 401 || res.status === 403) {
    const data = await res.json().catch(() => null);
    throw new AuthError(data?.detail ?? `HTTP ${res.status}`);
  }
  if (!res.ok) {
    const data = await res.json().catch(() => null);
    throw new Error(errorDetail(data, res.status).detail);
  }
  return raw ? res : res.json();
}

function setStatus(kind, text) {
  $('[data-status]').dataset.status = kind;
  $('[data-status-text]').textContent = text;
}
function showError(text) {
  const b = $('[data-error]');
  b.textContent = text;
  b.hidden = !text;
}

function showLogin(message = '') {
  stopPolling();
  $('[data-login]').hidden = false;
  const err = $('[data-login-error]');
  err.textContent = message;
  err.hidden = !message;
  setStatus('offline', 'signed out');
  for (const b of ['csv', 'close', 'clear']) $(`[data-action="${b}"]`).disabled = true;
}

async function signIn(token) {
  state.token = token;
  try {
    await loadSessions();
  } catch (e) {
    sessionStorage.removeItem(TOKEN_KEY);
    showLogin(e instanceof AuthError ? e.message : `The server did not answer: ${e.message}`);
    return;
  }
  sessionStorage.setItem(TOKEN_KEY, token);
  $('[data-login]').hidden = true;
  $('[data-action="csv"]').disabled = false;
  await reload();
  startPolling();
}

async function loadSessions() {
  const list = await call('/api/v1/sessions');
  state.sessions = Object.fromEntries(list.map((s) => [s.exercise, s]));
  const sel = $('[name="exercise"]');
  const keep = sel.value;
  sel.replaceChildren(new Option('all exercises', ''));
  for (const s of list) sel.append(new Option(`${s.title} (${s.exercise})`, s.exercise));
  sel.value = keep in state.sessions || keep === '' ? keep : '';
  renderSessionControls();
}

function query(after) {
  const q = new URLSearchParams();
  if (state.exercise) q.set('exercise', state.exercise);
  if (after) q.set('after', String(after));
  return q.toString();
}

async function reload() {
  state.rows = mergeRows([], await call(`/api/v1/submissions?${query(0)}`));
  render();
}

async function poll() {
  if (state.busy) return;
  state.busy = true;
  try {
    state.polls++;
    if (state.polls % FULL_EVERY === 0) {
      await loadSessions();
      await reload();
    } else {
      const fresh = await call(`/api/v1/submissions?${query(lastId(state.rows))}`);
      if (fresh.length) {
        state.rows = mergeRows(state.rows, fresh);
        render();
      }
    }
    setStatus('ok', `live · ${state.rows.length} hand-ins`);
    $('[data-updated]').textContent = `updated ${new Date().toLocaleTimeString()}`;
    showError('');
  } catch (e) {
    if (e instanceof AuthError) {
      showLogin(e.message);
      return;
    }
    setStatus('offline', 'offline — retrying…');
  } finally {
    state.busy = false;
  }
}

function startPolling() {
  stopPolling();
  state.timer = setInterval(poll, POLL_MS);
  setStatus('ok', 'live');
}
function stopPolling() {
  if (state.timer) clearInterval(state.timer);
  state.timer = null;
}

function td(text, cls) {
  const el = document.createElement('td');
  el.textContent = text;
  if (cls) el.className = cls;
  return el;
}

function render() {
  const tbody = $('[data-class-table] tbody');
  const rows = [...state.rows].reverse(); // newest first
  const frag = document.createDocumentFragment();
  for (const r of rows) {
    const tr = document.createElement('tr');
    tr.dataset.id = String(r.id);
    tr.dataset.passed = String(!!r.passed);
    const c = r.scenario?.controller ?? {};
    const when = new Date(r.created_at);
    tr.append(
      td(Number.isNaN(when.getTime()) ? r.created_at : when.toLocaleTimeString()),
      td(r.student, 'student'),
      td(r.exercise),
      td(r.passed ? '✓ passed' : '✗ not yet', r.passed ? 'pass' : 'fail'),
      td(fmtNum(c.outer_pole), 'num'),
      td(fmtNum(c.inner_pole), 'num'),
      td(fmtNum(c.design_tip_mass), 'num'),
      td(checksText(r, (v) => fmtNum(v)), 'checks'),
    );
    const open = document.createElement('td');
    const a = document.createElement('a');
    a.href = dashboardLink(r);
    a.target = '_blank';
    a.rel = 'noopener';
    a.textContent = 'open';
    a.title = 'Open this design in the dashboard';
    open.append(a);
    tr.append(open);
    frag.append(tr);
  }
  tbody.replaceChildren(frag);
  $('[data-empty]').hidden = rows.length > 0;
  const s = summary(state.rows);
  $('[data-stat="submissions"]').textContent = String(s.submissions);
  $('[data-stat="students"]').textContent = String(s.students);
  $('[data-stat="passed"]').textContent = String(s.passed);
  plane.setRows(state.rows);
  $('[data-plane-note]').textContent = `${state.rows.length} designs`;
}

function renderSessionControls() {
  const ex = state.exercise;
  const s = ex ? state.sessions[ex] : null;
  const close = $('[data-action="close"]');
  const clear = $('[data-action="clear"]');
  close.disabled = !s;
  clear.disabled = !state.token;
  close.textContent = s?.closed ? 'Reopen exercise' : 'Close exercise';
  clear.textContent = ex ? 'Clear exercise…' : 'Clear all…';
  $('[data-stat="state"]').textContent = !s ? 'all' : s.closed ? 'closed' : 'open';
}

async function toggleClosed() {
  const ex = state.exercise;
  const s = state.sessions[ex];
  if (!s) return;
  try {
    await call(`/api/v1/sessions/${encodeURIComponent(ex)}`, { method: 'PUT', body: { closed: !s.closed } });
    await loadSessions();
  } catch (e) {
    showError(`Could not change the exercise: ${e.message}`);
  }
}

async function clearRows() {
  const ex = state.exercise;
  const what = ex ? `every hand-in of “${ex}”` : 'EVERY hand-in of every exercise';
  if (!window.confirm(`Delete ${what}? Export the CSV first: this cannot be undone.`)) return;
  try {
    await call(`/api/v1/submissions?${ex ? `exercise=${encodeURIComponent(ex)}` : 'all=true'}`, { method: 'DELETE' });
    await loadSessions();
    await reload();
  } catch (e) {
    showError(`Could not clear: ${e.message}`);
  }
}

async function exportCsv() {
  try {
    const res = await call(`/api/v1/submissions?${query(0)}&format=csv`, { raw: true });
    const blob = await res.blob();
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = `flexarm-${state.exercise || 'class'}-${new Date().toISOString().slice(0, 16).replace(':', '')}.csv`;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  } catch (e) {
    showError(`CSV export failed: ${e.message}`);
  }
}

async function tryPoleMap() {
  // the pole map (SPEC 7) where the server has it: stability of the exercise's base over (a, p)
  const ex = state.exercises.find((e) => e.id === state.exercise);
  if (!ex) {
    plane.setMap(null);
    return;
  }
  try {
    const res = await fetch('/api/v1/map', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({
        base: ex.base,
        x: { path: 'controller.outer_pole', start: 2, stop: 60, num: 30 },
        y: { path: 'controller.inner_pole', start: 20, stop: 600, num: 30 },
        metrics: ['overshoot'],
      }),
    });
    plane.setMap(res.ok ? await res.json() : null);
  } catch {
    plane.setMap(null);
  }
}

async function boot() {
  plane = new DesignPlane($('[data-plane]'));
  installProjector($('[data-action="projector"]'), { onChange: () => plane.draw() });
  try {
    state.exercises = await (await fetch('/api/v1/exercises')).json();
  } catch {
    state.exercises = [];
  }
  $('[data-login]').addEventListener('submit', (e) => {
    e.preventDefault();
    signIn($('[name="token"]').value.trim());
  });
  $('[name="exercise"]').addEventListener('change', async (e) => {
    state.exercise = e.target.value;
    renderSessionControls();
    await reload().catch((err) => showError(err.message));
    tryPoleMap();
  });
  $('[data-action="close"]').addEventListener('click', toggleClosed);
  $('[data-action="clear"]').addEventListener('click', clearRows);
  $('[data-action="csv"]').addEventListener('click', exportCsv);
  $('[data-action="signout"]').addEventListener('click', () => {
    sessionStorage.removeItem(TOKEN_KEY);
    state.token = null;
    state.rows = [];
    render();
    showLogin();
  });
  window.addEventListener('resize', () => plane.draw());
  const token = readToken();
  if (token) await signIn(token);
  else showLogin();
}

boot().catch((e) => showError(`The class view failed to start: ${e.message}`));
