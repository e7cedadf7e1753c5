// Exercises in the dashboard: pick one, read its goal, watch each criterion turn ✓/✗ as the
// runs come in, with every field outside its `free` list locked (and saying why); enter a
// name once, hand in. The server re-runs and grades the hand-in: its answer is the grade.

import './exercise.css';

import { api } from './api.js';
import { ctlEls, syncControls } from './controlpanel.js';
import { ALL_PATHS, CONTROLS } from './controls.js';
import { $ } from './dom.js';
import { evaluate, lockedControls, lockedDiffs, opText } from './exercisecheck.js';
import { checkName, loadStudent, saveStudentKey, saveStudentName } from './exercisestore.js';
import { fmtNum } from './format.js';
import { scheduleRun } from './runcontrol.js';
import { clone, getPath, valuesFromScenario } from './scenario.js';
import { ctx, run, scenario, state } from './state.js';
import { scheduleUrlUpdate } from './sharing.js';
import { toast } from './status.js';
import { decodeState } from './urlstate.js';
import { noteLab } from './testhooks.js';

const CHOICE_CONTROLS = { 'controller.discretization': 'select', 'controller.anti_windup': 'checkbox' };
const LOCK_REASON = 'fixed by the exercise';

export const lab = {
  exercises: [],
  current: null, // the exercise being worked on (or null: free play)
  checks: [], // live checks of the latest run
  student: { name: '', key: null },
  lastResult: null,
};

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function buildPanel() {
  const sec = el('section', 'group ex-panel');
  sec.dataset.exercisePanel = '';
  sec.innerHTML = `
    <h2>Exercise</h2>
    <select name="exercise" aria-label="Exercise"><option value="">— free play (no exercise) —</option></select>
    <div class="ex-body" data-ex-body hidden>
      <p class="ex-closed" data-ex-closed hidden>The instructor has closed this exercise to hand-ins.</p>
      <p class="ex-goal" data-ex-goal></p>
      <ul class="ex-checks" data-ex-checks></ul>
      <p class="ex-free muted" data-ex-free></p>
      <div class="ex-handin">
        <label class="ex-name">Your name <input type="text" name="student" maxlength="80" autocomplete="name" /></label>
        <button type="button" class="primary" data-action="submit">Hand in</button>
      </div>
      <div class="ex-result" data-ex-result hidden></div>
      <details class="ex-mine"><summary>My hand-ins</summary><ul data-ex-mine></ul></details>
    </div>`;
  return sec;
}

/** Lock every control outside the exercise's `free` list (disabled, with a visible reason). */
export function applyLocks() {
  const locked = new Set(lockedControls(lab.current, [...CONTROLS.map((c) => c.path), ...Object.keys(CHOICE_CONTROLS)]));
  for (const def of CONTROLS) {
    const e = ctlEls[def.path];
    if (!e) continue;
    const lock = locked.has(def.path);
    let reason = e.row.querySelector('.lock-reason');
    if (lock) {
      e.range.disabled = true;
      e.num.disabled = true;
      if (!reason) {
        reason = el('span', 'lock-reason', `🔒 ${LOCK_REASON}`);
        e.row.querySelector('.ctl-head').append(reason);
      }
      e.row.classList.add('ex-locked');
      e.row.title = `${LOCK_REASON}: only ${lab.current.free.join(', ')} may change`;
    } else {
      if (reason) reason.remove();
      if (e.row.classList.contains('ex-locked')) {
        e.row.classList.remove('ex-locked');
        e.row.title = '';
        const massLocked = def.path === 'controller.design_tip_mass' && state.lockMass;
        e.range.disabled = massLocked;
        e.num.disabled = massLocked;
      }
    }
  }
  for (const path of Object.keys(CHOICE_CONTROLS)) {
    const input = $(`[name="${path}"]`);
    if (!input) continue;
    input.disabled = locked.has(path);
    input.closest('label')?.classList.toggle('ex-locked', locked.has(path));
    if (locked.has(path)) input.title = LOCK_REASON;
  }
  // presets, reset and "design mass = true mass" would rewrite locked fields
  const massLock = $('[name="lock_mass"]');
  const anyMassLocked = locked.has('plant.tip_mass') || locked.has('controller.design_tip_mass');
  if (massLock) {
    massLock.disabled = !!lab.current && anyMassLocked;
    massLock.closest('label')?.classList.toggle('ex-locked', massLock.disabled);
  }
  for (const sel of ['[name="preset"]', '[data-action="reset"]']) {
    const e = $(sel);
    if (e) {
      e.disabled = !!lab.current;
      e.title = lab.current ? `${LOCK_REASON}: leave the exercise (free play) to use presets` : '';
    }
  }
}

function exerciseScenario(ex) {
  return clone(ex.base);
}

/** Start an exercise (or free play with null): its base scenario, its locks, its checks. */
export function selectExercise(id, { keepValues = null, run: doRun = true } = {}) {
  const ex = lab.exercises.find((e) => e.id === id) ?? null;
  lab.current = ex;
  state.exercise = ex ? ex.id : null;
  if (ex) {
    state.lockMass = false;
    state.preset = '';
    state.base = exerciseScenario(ex);
    state.values = valuesFromScenario(state.base, ALL_PATHS);
    // values from a link or a saved design: the free ones only (the rest is the exercise's)
    for (const [path, v] of Object.entries(keepValues ?? {})) if (ex.free.includes(path)) state.values[path] = v;
  } else if (!keepValues) {
    state.preset = 'paper';
  }
  $('[name="exercise"]').value = ex ? ex.id : '';
  syncControls();
  renderExercise();
  scheduleUrlUpdate();
  if (doRun) scheduleRun();
}

function renderExercise() {
  const ex = lab.current;
  $('[data-ex-body]').hidden = !ex;
  document.body.classList.toggle('in-exercise', !!ex);
  if (!ex) {
    lab.checks = [];
    applyLocks();
    noteLab({ exercise: null, checks: [], allPassed: false, submitted: null });
    return;
  }
  $('[data-ex-goal]').textContent = ex.goal;
  $('[data-ex-closed]').hidden = !ex.closed;
  $('[data-action="submit"]').disabled = !!ex.closed;
  $('[data-ex-free]').textContent = `You may change: ${ex.free.join(', ')}. Everything else is fixed by the exercise.`;
  $('[data-ex-result]').hidden = true;
  const sameRun = run.current?.done && lockedDiffs(ex, run.current.scenario).length === 0;
  renderChecks(sameRun ? run.current.metrics : null);
  applyLocks();
  loadMine();
}

function fmtValue(v) {
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (v === null || v === undefined) return '—';
  return fmtNum(v);
}

/** Each criterion with its target, the latest run's value and ✓/✗ (pending before a run). */
export function renderChecks(metrics) {
  const ex = lab.current;
  if (!ex) return;
  lab.checks = evaluate(ex.criteria, metrics);
  const ul = $('[data-ex-checks]');
  ul.replaceChildren(
    ...lab.checks.map((c) => {
      const li = el('li', `ex-check ${c.passed === null ? 'pending' : c.passed ? 'pass' : 'fail'}`);
      li.dataset.check = c.metric; // not data-metric: the metrics table owns that name
      li.dataset.passed = c.passed === null ? '' : String(c.passed);
      li.append(
        el('span', 'mark', c.passed === null ? '…' : c.passed ? '✓' : '✗'),
        el('span', 'what', `${c.metric} ${opText(c.op)} ${fmtValue(c.target)}`),
        el('span', 'val', metrics ? fmtValue(c.value) : ''),
      );
      return li;
    }),
  );
  const all = lab.checks.length > 0 && lab.checks.every((c) => c.passed === true);
  ul.dataset.allPassed = String(all);
  noteLab({ exercise: ex.id, checks: lab.checks, allPassed: all });
}

function onRunUpdate(e) {
  const ex = lab.current;
  if (!ex || !e.detail?.metrics) return;
  const sc = run.current?.scenario;
  // a run of another scenario (e.g. left over from before the exercise) is not this exercise's
  if (sc && lockedDiffs(ex, sc).length) return;
  renderChecks(e.detail.metrics);
}

function showResult(kind, nodes) {
  const box = $('[data-ex-result]');
  box.className = `ex-result ${kind}`;
  box.replaceChildren(...nodes);
  box.hidden = false;
}

async function submit() {
  const ex = lab.current;
  if (!ex) return;
  const input = $('[name="student"]');
  const checked = checkName(input.value);
  if (checked.error) {
    showResult('bad', [el('b', null, 'Name: '), document.createTextNode(checked.error)]);
    input.focus();
    return;
  }
  lab.student.name = checked.name;
  saveStudentName(window.localStorage, checked.name);
  const btn = $('[data-action="submit"]');
  btn.disabled = true;
  showResult('pending', [document.createTextNode('Handing in: the server re-runs and checks your design…')]);
  try {
    const body = { exercise: ex.id, student: checked.name, scenario: scenario() };
    if (lab.student.key) body.student_key = lab.student.key;
    const res = await api('/api/v1/submissions', { method: 'POST', body });
    lab.lastResult = res;
    if (res.student_key && res.student_key !== lab.student.key) {
      lab.student.key = res.student_key;
      saveStudentKey(window.localStorage, res.student_key);
    }
    const list = el('ul', 'ex-server-checks');
    for (const c of res.checks ?? []) list.append(el('li', c.passed ? 'pass' : 'fail', `${c.passed ? '✓' : '✗'} ${c.metric} = ${fmtValue(c.value)}`));
    showResult(res.passed ? 'good' : 'bad', [
      el('b', null, res.passed ? `Handed in (#${res.id}): passed ✓` : `Handed in (#${res.id}): not passed yet ✗`),
      list,
    ]);
    $('[data-ex-result]').dataset.submissionId = String(res.id);
    $('[data-ex-result]').dataset.passed = String(res.passed);
    noteLab({ submitted: res });
    loadMine();
  } catch (e) {
    const field = e.field ? ` (${e.field})` : '';
    showResult('bad', [el('b', null, `Not handed in${field}: `), document.createTextNode(e.message)]);
    if (e.status === 409) {
      ex.closed = true;
      $('[data-ex-closed]').hidden = false;
    }
  } finally {
    btn.disabled = !!ex.closed;
  }
}

async function loadMine() {
  const ul = $('[data-ex-mine]');
  if (!lab.student.key || !lab.current) {
    ul.replaceChildren(el('li', 'muted', 'none yet'));
    return;
  }
  try {
    const res = await fetch(`/api/v1/submissions/mine?exercise=${encodeURIComponent(lab.current.id)}`, {
      headers: { 'X-Student-Key': lab.student.key },
    });
    const rows = res.ok ? await res.json() : [];
    ul.replaceChildren(
      ...(rows.length ? rows.slice(-20).reverse().map((r) => el('li', r.passed ? 'pass' : 'fail',
        `#${r.id} ${new Date(r.created_at).toLocaleTimeString()} · a = ${fmtNum(getPath(r.scenario, 'controller.outer_pole'))}, p = ${fmtNum(getPath(r.scenario, 'controller.inner_pole'))} · ${r.passed ? '✓ passed' : '✗'}`))
        : [el('li', 'muted', 'none yet')]),
    );
  } catch {
    /* offline: the list stays as it was */
  }
}

/** Boot: build the panel, fetch the exercises, pick the one in the URL (?exercise=id). */
export async function initExercises() {
  const panel = buildPanel();
  const sidebar = $('.sidebar');
  sidebar.prepend(panel);
  ctx.syncHooks.push(applyLocks);
  lab.student = loadStudent(window.localStorage);
  const name = $('[name="student"]');
  name.value = lab.student.name;
  name.addEventListener('change', () => {
    const c = checkName(name.value);
    if (!c.error) saveStudentName(window.localStorage, c.name);
  });
  $('[data-action="submit"]').addEventListener('click', submit);
  window.addEventListener('flexarm:update', onRunUpdate);
  try {
    lab.exercises = await api('/api/v1/exercises');
  } catch {
    lab.exercises = [];
  }
  const sel = $('[name="exercise"]');
  for (const ex of lab.exercises) sel.append(new Option(ex.title, ex.id));
  sel.addEventListener('change', () => selectExercise(sel.value || null));
  const wanted = new URLSearchParams(location.search).get('exercise');
  const ex = lab.exercises.find((e) => e.id === wanted);
  if (ex) {
    // the values written in the link (a shared design, the instructor's "open"), not the preset's
    selectExercise(wanted, { keepValues: decodeState(location.search, ex.base, ALL_PATHS).values, run: false });
  } else if (wanted) {
    toast(`No exercise “${wanted}” on this server`);
  }
  renderExercise();
}

/** Apply a whole scenario (a saved design, an imported run): inside an exercise only its free fields. */
export function applyScenario(sc, { exercise = null } = {}) {
  const values = valuesFromScenario(sc, ALL_PATHS);
  if (exercise && exercise !== state.exercise && lab.exercises.some((e) => e.id === exercise)) {
    selectExercise(exercise, { keepValues: values });
    return;
  }
  if (lab.current) {
    selectExercise(lab.current.id, { keepValues: values });
    return;
  }
  state.preset = '';
  state.base = clone(sc);
  state.values = values;
  state.lockMass = false;
  syncControls();
  scheduleUrlUpdate();
  scheduleRun();
}
