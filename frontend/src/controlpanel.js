// The control panel: sliders and number fields, their API bounds, presets.

import { ALL_PATHS, CONTROL_GROUPS, CONTROLS, DISCRETIZATIONS, stepDecimals, withinBounds } from './controls.js';
import { $ } from './dom.js';
import { scheduleRun } from './runcontrol.js';
import { ctx, state } from './state.js';
import { DEFAULT_SCENARIO, clone, valuesFromScenario } from './scenario.js';
import { renderDisturbances } from './disturbances.js';

/** @type {Record<string, {row: HTMLElement, range: HTMLInputElement, num: HTMLInputElement, def: import('./controls.js').ControlDef}>} */
export const ctlEls = {};

export function buildControls() {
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
      const range = /** @type {HTMLInputElement} */ (row.querySelector('input[type=range]'));
      const num = /** @type {HTMLInputElement} */ (row.querySelector('input[type=number]'));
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
  $('[name="controller.discretization"]').addEventListener('change', (e) => onControl('controller.discretization', /** @type {HTMLInputElement} */ (e.target).value));
  $('[name="controller.anti_windup"]').addEventListener('change', (e) => onControl('controller.anti_windup', /** @type {HTMLInputElement} */ (e.target).checked));
  $('[name="lock_mass"]').addEventListener('change', (e) => {
    state.lockMass = /** @type {HTMLInputElement} */ (e.target).checked;
    if (state.lockMass) state.values['controller.design_tip_mass'] = state.values['plant.tip_mass'];
    syncControls();
    scheduleRun();
  });
  $('[name="realtime"]').addEventListener('change', (e) => {
    state.realtime = /** @type {HTMLInputElement} */ (e.target).checked;
    scheduleRun();
  });
}

/** Bound the sliders by the API's validation bounds (GET /api/v1/fields). */

export function applyFieldBounds(fields) {
  ctx.fieldBounds = {};
  for (const f of fields ?? []) ctx.fieldBounds[f.path] = f;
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

export function boundsOf(path) {
  if (ctx.fieldBounds[path]) return ctx.fieldBounds[path];
  if (path === 'reference.moves.0.to') return ctx.fieldBounds['reference.moves.to'] ?? null;
  if (path === 'reference.moves.0.duration') return ctx.fieldBounds['reference.moves.duration'] ?? { gt: 0 };
  return null;
}

export function boundsText(b) {
  const parts = [];
  if (b.gt != null) parts.push(`> ${b.gt}`);
  if (b.ge != null) parts.push(`≥ ${b.ge}`);
  if (b.lt != null) parts.push(`< ${b.lt}`);
  if (b.le != null) parts.push(`≤ ${b.le}`);
  return parts.join(' and ');
}

export function onNumber(path) {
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

export function onControl(path, value, from) {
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

export function formatValue(path, v) {
  const def = ctlEls[path]?.def;
  if (typeof v !== 'number' || !def) return String(v ?? '');
  const d = Math.max(stepDecimals(def.step), 0);
  // show what the value needs, at least the slider's precision, without float noise
  const s = Number(v.toPrecision(10));
  const fixed = s.toFixed(d);
  return Number(fixed) === s ? fixed : String(s);
}

/** Write the state into every control (skipping the element the user is editing). */

export function syncControls(skipRange = null, skipNum = null) {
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
  if (sel.value !== state.preset && ctx.presets.some((p) => p.name === state.preset)) sel.value = state.preset;
  const p = ctx.presets.find((x) => x.name === state.preset);
  $('[data-preset-desc]').textContent = p ? p.description : '';
  for (const hook of ctx.syncHooks) hook();
}

export function fillPresets() {
  const sel = $('[name="preset"]');
  sel.innerHTML = '';
  for (const p of ctx.presets) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.title || p.name;
    o.title = p.description || '';
    sel.appendChild(o);
  }
  if (!ctx.presets.some((p) => p.name === 'paper')) {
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

export function presetScenario(name) {
  const p = ctx.presets.find((x) => x.name === name);
  return p ? clone(p.scenario) : name === 'paper' ? clone(DEFAULT_SCENARIO) : null;
}

export function applyPreset(name) {
  const sc = presetScenario(name);
  if (!sc) return false;
  state.preset = name;
  state.base = sc;
  state.values = valuesFromScenario(sc, ALL_PATHS);
  const m = state.values['plant.tip_mass'];
  const md = state.values['controller.design_tip_mass'];
  if (Math.abs(m - md) > 1e-12) state.lockMass = false;
  syncControls();
  renderDisturbances();
  return true;
}
