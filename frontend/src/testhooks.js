// Every hook the browser tests and benchmarks read (tests/dashboard, benchmarks/bench_dashboard.py),
// in one place: window.__lastSent / __lastStarted / __lastUpdate / __lastReplay record the latest
// run's milestones, window.__tabId this tab's id, window.__flexarm the live state, and the
// `flexarm:update` event fires on every finished (or rejected) run.

export function noteSent(id, t) {
  window.__lastSent = { id, t };
}

export function noteStarted(id, t, n) {
  window.__lastStarted = { id, t, n };
}

export function noteReplay(id, t) {
  window.__lastReplay = { id, t };
}

/** A run finished (`metrics`, `n`) or was rejected (`error`). */
export function noteUpdate(update) {
  window.__lastUpdate = update;
  window.dispatchEvent(new CustomEvent('flexarm:update', { detail: update }));
}

/** window.__lab: the exercise, its live checks, the last hand-in's answer (exercise.js). */
export function noteLab(update) {
  window.__lab = { ...(window.__lab ?? { exercise: null, checks: [] }), ...update };
}

/** window.__adaptive: what the adaptive view shows (estimate, marker, compare; adaptiveview.js). */
export function noteAdaptive(update) {
  window.__adaptive = { ...(window.__adaptive ?? {}), ...update };
}

export function noteTabId(id) {
  window.__tabId = id;
}

/** window.__flexarm: the state, the latest run, and the live objects, for tests to read. */
export function exposeState(live) {
  window.__flexarm = live;
}

/** window.__marks: how the plots are marked now (runcontrol.refreshMarks). */
export function noteMarks(m) {
  window.__marks = m;
}
