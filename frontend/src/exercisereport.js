// The printed report of the current run (print stylesheet, print.css): one A4 page with the
// plots, the metrics, the scenario and, in an exercise, its checks. Filled before printing.

import './print.css';

import { $ } from './dom.js';
import { lab } from './exercise.js';
import { opText } from './exercisecheck.js';
import { fmtNum } from './format.js';
import { getPath } from './scenario.js';
import { run, scenario } from './state.js';

const SCENARIO_ROWS = [
  ['controller.outer_pole', 'outer pole a', 'rad/s'],
  ['controller.inner_pole', 'inner pole p', 'rad/s'],
  ['controller.design_tip_mass', 'design tip mass', 'kg'],
  ['controller.discretization', 'discretization', ''],
  ['controller.anti_windup', 'anti-windup', ''],
  ['plant.tip_mass', 'true tip mass', 'kg'],
  ['plant.coulomb_friction', 'Coulomb friction', 'N m'],
  ['plant.voltage_limit', 'voltage limit', 'V'],
  ['sensors.encoder_resolution', 'encoder resolution', 'rad'],
  ['sensors.torque_noise', 'torque noise σ', 'N m'],
  ['reference.moves.0.to', 'target', 'rad'],
  ['reference.moves.0.duration', 'move duration', 's'],
  ['duration', 'simulated time', 's'],
  ['sample_time', 'sample time', 's'],
];

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function val(v) {
  if (typeof v === 'boolean') return v ? 'on' : 'off';
  if (typeof v === 'number') return fmtNum(v);
  return v ?? '—';
}

export function fillReport() {
  const root = $('[data-print-report]');
  const sc = run.current?.scenario ?? scenario();
  const head = el('header', 'pr-head');
  head.append(el('h2', null, lab.current ? `flexarm report · ${lab.current.title}` : 'flexarm report · GPI control of a flexible arm'),
    el('p', 'pr-meta', `${lab.student.name ? `${lab.student.name} · ` : ''}${new Date().toLocaleString()}`));
  const table = el('table', 'pr-scenario');
  const tb = el('tbody');
  for (let i = 0; i < SCENARIO_ROWS.length; i += 2) {
    const tr = el('tr');
    for (const [path, label, unit] of SCENARIO_ROWS.slice(i, i + 2)) {
      tr.append(el('th', null, label), el('td', null, `${val(getPath(sc, path))}${unit ? ` ${unit}` : ''}`));
    }
    tb.append(tr);
  }
  table.append(tb);
  const parts = [head, el('h3', null, 'Scenario'), table];
  if (lab.current) {
    const ul = el('ul', 'pr-checks');
    for (const c of lab.checks) {
      ul.append(el('li', c.passed ? 'pass' : 'fail', `${c.passed ? '✓' : c.passed === false ? '✗' : '…'} ${c.metric} ${opText(c.op)} ${val(c.target)}: ${val(c.value)}`));
    }
    parts.push(el('h3', null, 'Exercise checks'), el('p', 'pr-goal', lab.current.goal), ul);
  }
  root.replaceChildren(...parts);
}

export function initReport() {
  const root = el('section', 'print-report');
  root.dataset.printReport = '';
  root.setAttribute('aria-hidden', 'true');
  $('main').prepend(root);
  fillReport();
  window.addEventListener('beforeprint', fillReport);
  window.addEventListener('flexarm:update', fillReport);
  const btn = el('button', null, 'Print report');
  btn.type = 'button';
  btn.dataset.action = 'print';
  btn.title = 'One-page report of this run (plots, metrics, scenario, exercise checks)';
  btn.addEventListener('click', () => {
    fillReport();
    window.print();
  });
  return btn;
}
