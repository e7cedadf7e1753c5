// Result panels: metrics table, warnings, controller design, the pinned baseline, view tabs.

import { $, $$ } from './dom.js';
import { fmtCoef, fmtMetric, fmtNum, fmtTf, METRIC_DEFS, metricDelta } from './format.js';
import { getPath } from './scenario.js';
import { ctx, run, scenario } from './state.js';
import { baselineOnGrid } from './plotdata.js';
import { idealKey } from './runcontrol.js';
import { snapshot } from './runbuffer.js';
import { toast } from './status.js';
import { renderHonestWarnings } from './honest.js';
import { catalogPath, diffLeaves, fmtChange } from './scenariodiff.js';
import { scheduleUrlUpdate } from './sharing.js';

export function buildMetricRows() {
  $('#metric-rows').innerHTML = METRIC_DEFS.map(
    (d) => `<tr>
      <th scope="row">${d.label}</th>
      <td class="num"><span data-metric="${d.key}"><b class="v">—</b>${d.unit ? ` <span class="unit">${d.unit}</span>` : ''}</span></td>
      <td class="num ideal-col"><span data-ideal="${d.key}">—</span></td>
      <td class="num delta-col"><span data-delta="${d.key}"></span></td>
    </tr>`,
  ).join('');
}

export function renderMetrics() {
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
      // the word as well as the colour: nothing is said by colour alone
      de.textContent = cls === 'better' || cls === 'worse' ? `${text} ${cls}` : text;
      de.className = `delta ${cls}`;
    } else {
      de.textContent = '';
      de.className = 'delta';
    }
  }
  document.body.classList.toggle('has-baseline', !!base);
  renderBaselineChip();
}

/** The unit of a scenario field (from GET /api/v1/fields), by leaf path. */
export function unitOf(path) {
  const f = ctx.fieldBounds;
  // the catalogue names list items by their first one (reference.moves.0.to)
  return (f[path] ?? f[path.replace(/\.\d+(?=\.|$)/g, '.0')] ?? f[catalogPath(path)])?.unit ?? null;
}

/** The baseline chip: every field where this run's scenario differs from the baseline's. */
export function renderBaselineChip() {
  const chip = $('[data-baseline-chip]');
  const b = run.baseline;
  if (!b) {
    chip.hidden = true;
    chip.replaceChildren();
    return;
  }
  const cur = run.shown?.scenario ?? run.current?.scenario ?? scenario();
  const changes = diffLeaves(b.scenario, cur);
  chip.hidden = false;
  const head = document.createElement('span');
  head.className = 'chip-head';
  head.textContent = changes.length
    ? `vs baseline (dashed), ${changes.length} field${changes.length > 1 ? 's' : ''} changed:`
    : 'baseline (dashed): same scenario as this run';
  const list = document.createElement('ul');
  list.className = 'chip-changes';
  for (const c of changes) {
    const li = document.createElement('li');
    li.dataset.path = c.path;
    li.textContent = fmtChange(c, unitOf);
    list.append(li);
  }
  chip.replaceChildren(head, list);
}

export function renderWarnings() {
  const m = run.current?.metrics ?? {};
  const sc = run.current?.scenario ?? scenario();
  const un = $('[data-warning="unstable"]');
  const unstable = m.stable === false;
  un.hidden = !unstable;
  un.textContent = unstable
    ? `Linearised loop unstable: the sampled closed loop (true tip mass, discrete controller, no friction or saturation) has a pole outside the unit circle — spectral radius ${fmtNum(m.spectral_radius, 5)}.`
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
  renderHonestWarnings(m);
}

export function renderDesign(d) {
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

export function pin() {
  const cur = run.current;
  if (!cur || !cur.done) {
    toast('Wait for the run to finish, then pin it.');
    return;
  }
  pinBuffer(snapshot(cur));
}

/** Make a finished run (a snapshot, or one rebuilt from a share link) the baseline. */
export function pinBuffer(buf) {
  run.baseline = buf;
  if (run.current) ctx.plots.setContext({ base: baselineOnGrid(run.baseline, run.current) });
  ctx.plots.showSource('base', true);
  ctx.plots.redraw();
  renderMetrics();
  $('[data-action="clear-baseline"]').disabled = false;
  scheduleUrlUpdate();
}

export function clearBaseline() {
  run.baseline = null;
  ctx.plots.setContext({ base: null });
  ctx.plots.showSource('base', false);
  ctx.plots.redraw();
  renderMetrics();
  $('[data-action="clear-baseline"]').disabled = true;
  scheduleUrlUpdate();
}

/** The view shown now ('response' or 'analysis'). */
export function currentView() {
  return $('[role=tab][aria-selected="true"]')?.dataset.view ?? 'response';
}

export function showView(name) {
  $$('[data-view]').forEach((b) => {
    b.setAttribute('aria-selected', String(b.dataset.view === name));
    b.tabIndex = b.dataset.view === name ? 0 : -1; // roving tabindex (ARIA tab pattern)
  });
  $$('[data-panel]').forEach((p) => (p.hidden = p.dataset.panel !== name));
  ctx.analysis.setVisible(name === 'analysis');
  ctx.plots.setHidden(name !== 'response');
  if (name === 'response') ctx.plots.resize();
  scheduleUrlUpdate();
}

/** ARIA tab pattern on the view tabs: arrows move and select (wrapping), Home/End jump. */
export function installTabKeys(tablist) {
  tablist.addEventListener('keydown', (ev) => {
    const tabs = /** @type {HTMLElement[]} */ ([...tablist.querySelectorAll('[role=tab]')]);
    const i = tabs.indexOf(/** @type {HTMLElement} */ (document.activeElement));
    if (i < 0) return;
    const k = ev.key;
    let j = -1;
    if (k === 'ArrowRight' || k === 'ArrowDown') j = (i + 1) % tabs.length;
    else if (k === 'ArrowLeft' || k === 'ArrowUp') j = (i - 1 + tabs.length) % tabs.length;
    else if (k === 'Home') j = 0;
    else if (k === 'End') j = tabs.length - 1;
    if (j < 0) return;
    ev.preventDefault();
    showView(tabs[j].dataset.view);
    tabs[j].focus();
  });
}
