// The Disturbances section (SPEC 8): loads at the tip or on the hub, one row each, kept in the
// scenario's `disturbances` list; and the bands that mark them on the plots' time axis.

import { $ } from './dom.js';
import { scheduleRun } from './runcontrol.js';
import { state } from './state.js';

export const DISTURBANCE_KINDS = ['tip_torque', 'hub_torque', 'tip_impulse'];
export const MAX_DISTURBANCES = 16;
const UNITS = { tip_torque: 'N m', hub_torque: 'N m', tip_impulse: 'N m s' };

/** The loads of the scenario being edited (the preset's base scenario holds them). */
export function disturbances() {
  if (!state.base) return [];
  if (!Array.isArray(state.base.disturbances)) state.base.disturbances = [];
  return state.base.disturbances;
}

/** Build the section's rows from the scenario; called on start and after a preset. */
export function renderDisturbances() {
  const box = $('[data-dist-rows]');
  const list = disturbances();
  box.innerHTML = '';
  list.forEach((d, i) => {
    const row = document.createElement('div');
    row.className = 'dist-row';
    row.dataset.dist = String(i);
    const stop = d.kind === 'tip_impulse' ? '' : `<label>stop <input type="number" step="any" name="dist-stop" value="${d.stop ?? ''}" placeholder="end" aria-label="stop [s] (empty: to the end)" /></label>`;
    row.innerHTML = `
      <select name="dist-kind" aria-label="kind">${DISTURBANCE_KINDS.map((k) => `<option value="${k}"${k === d.kind ? ' selected' : ''}>${k.replace('_', ' ')}</option>`).join('')}</select>
      <label>start <input type="number" step="any" name="dist-start" value="${d.start ?? 1}" aria-label="start [s]" /></label>
      ${stop}
      <label>value <input type="number" step="any" name="dist-value" value="${d.value ?? 0.01}" aria-label="value [${UNITS[d.kind]}]" /><span class="unit">${UNITS[d.kind]}</span></label>
      <button type="button" data-action="remove-disturbance" aria-label="remove this load">×</button>`;
    box.appendChild(row);
  });
  const add = /** @type {HTMLButtonElement} */ (/** @type {unknown} */ ($('[data-action="add-disturbance"]')));
  add.disabled = list.length >= MAX_DISTURBANCES;
}

function readRow(row) {
  const i = Number(row.dataset.dist);
  const list = disturbances();
  const kind = /** @type {HTMLSelectElement} */ (row.querySelector('[name="dist-kind"]')).value;
  const num = (name) => {
    const el = /** @type {HTMLInputElement | null} */ (row.querySelector(`[name="${name}"]`));
    return el && el.value !== '' ? Number(el.value) : null;
  };
  const d = { kind, start: num('dist-start') ?? 0, value: num('dist-value') ?? 0 };
  if (kind !== 'tip_impulse') d.stop = num('dist-stop');
  const kindChanged = list[i]?.kind !== kind;
  list[i] = d;
  return kindChanged;
}

export function buildDisturbances() {
  const sec = $('[data-card="disturbances"]');
  sec.addEventListener('change', (e) => {
    const row = /** @type {HTMLElement} */ (e.target).closest('.dist-row');
    if (!row) return;
    if (readRow(row)) renderDisturbances(); // a kind change: its fields and unit change
    scheduleRun();
  });
  sec.addEventListener('click', (e) => {
    const btn = /** @type {HTMLElement} */ (e.target).closest('button');
    if (!btn) return;
    const list = disturbances();
    if (btn.dataset.action === 'add-disturbance' && list.length < MAX_DISTURBANCES) {
      list.push({ kind: 'tip_torque', start: 1.0, stop: null, value: 0.01 });
    } else if (btn.dataset.action === 'remove-disturbance') {
      const row = /** @type {HTMLElement | null} */ (btn.closest('.dist-row'));
      list.splice(Number(row?.dataset.dist), 1);
    } else {
      return;
    }
    renderDisturbances();
    scheduleRun();
  });
  renderDisturbances();
}

/**
 * uPlot draw hook: each load as a shaded band over [start, stop) (to the end when open), an
 * impulse as a line, on every time plot.
 * @param {any} u uPlot instance
 * @param {{kind: string, start: number, stop?: number | null}[] | undefined} list
 */
export function drawDisturbanceBands(u, list) {
  if (!list || !list.length) return;
  const { ctx: g, bbox } = u;
  g.save();
  for (const d of list) {
    const x0 = u.valToPos(d.start, 'x', true);
    const xMax = u.valToPos(u.scales.x.max, 'x', true);
    if (d.kind === 'tip_impulse') {
      g.fillStyle = 'rgba(207, 34, 46, 0.55)';
      g.fillRect(x0 - 1, bbox.top, 2, bbox.height);
      continue;
    }
    const x1 = d.stop == null ? xMax : u.valToPos(d.stop, 'x', true);
    const a = Math.max(bbox.left, Math.min(x0, x1));
    const b = Math.min(bbox.left + bbox.width, Math.max(x0, x1));
    if (b <= a) continue;
    g.fillStyle = d.kind === 'hub_torque' ? 'rgba(130, 80, 223, 0.10)' : 'rgba(191, 135, 0, 0.13)';
    g.fillRect(a, bbox.top, b - a, bbox.height);
  }
  g.restore();
}
