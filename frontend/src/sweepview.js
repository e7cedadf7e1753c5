// The robustness sweep's live states (on the AnalysisView's sweep plot): a sweep made stale by a
// change of the controls is greyed, labelled "stale" and offers a re-run; a finished sweep can be
// kept for comparison and is then drawn beside the new one (dashed), with a legend in words.

import { changedPaths, sweepKey } from './livestate.js';
import { COLORS } from './plotdata.js';
import { fmtNum } from './format.js';
import { mergeSweeps, sweepColumns } from './sweep.js';

const PATH = 'plant.tip_mass';
export const KEPT_STROKE = COLORS.base;

/** The kept sweep's uPlot series (appended after the sweep plot's own four). */
export function keptSeries() {
  return [
    { label: 'kept sweep', stroke: KEPT_STROKE, width: 1.75, dash: [6, 4], spanGaps: true, points: { show: true, size: 6, stroke: KEPT_STROKE, fill: '#fff' }, value: (u, v) => (v == null ? '—' : fmtNum(v, 4)) },
  ];
}

/** The buttons and labels beside the sweep (built once). */
export function installSweepExtras(view) {
  const r = view.root;
  const controls = r.querySelector('#sweep-progress')?.parentElement;
  if (!controls) return;
  const keep = document.createElement('button');
  keep.type = 'button';
  keep.dataset.action = 'sweep-keep';
  keep.textContent = 'Keep for comparison';
  keep.title = 'Keep this sweep on the plot and draw the next one beside it';
  keep.disabled = true;
  keep.addEventListener('click', () => keepSweep(view));
  const drop = document.createElement('button');
  drop.type = 'button';
  drop.dataset.action = 'sweep-drop';
  drop.textContent = 'Clear kept';
  drop.hidden = true;
  drop.addEventListener('click', () => {
    view.sweepKept = null;
    renderSweep(view);
  });
  controls.append(keep, drop);
  const stale = document.createElement('p');
  stale.className = 'sweep-stale';
  stale.dataset.sweepStale = '';
  stale.hidden = true;
  const text = document.createElement('span');
  text.dataset.sweepStaleText = '';
  const rerun = document.createElement('button');
  rerun.type = 'button';
  rerun.dataset.action = 'sweep-rerun';
  rerun.className = 'primary';
  rerun.textContent = 'Re-run sweep';
  rerun.addEventListener('click', () => view.runSweep());
  stale.append(text, ' ', rerun);
  const legend = document.createElement('p');
  legend.className = 'legend-line';
  legend.dataset.sweepLegend = '';
  const plot = r.querySelector('#sweep-plot');
  plot.before(stale);
  plot.after(legend);
}

/** Keep the finished sweep (its metric column follows the metric menu, like the current one). */
export function keepSweep(view) {
  if (!view.sweep) return;
  view.sweepKept = { results: view.sweep.results, base: view.sweep.base, n: (view.sweepKept?.n ?? 0) + 1, source: view.sweep };
  renderSweep(view);
}

/** Grey the sweep and say so when the controls no longer match its scenario (or clear that). */
export function markSweep(view, sc) {
  const r = view.root;
  const box = r.querySelector('[data-sweep-stale]');
  const plot = r.querySelector('#sweep-plot');
  if (!box || !plot) return false;
  const stale = !!view.sweep && !view.sweepJob && sweepKey(view.sweep.base, PATH) !== sweepKey(sc, PATH);
  box.hidden = !stale;
  // the status line must not keep saying "done" over a curve of other controls
  const st = /** @type {HTMLElement | null} */ (r.querySelector('[data-sweep-status]'));
  if (st) {
    if (view.sweepJob) delete st.dataset.saved;
    else if (stale && st.dataset.saved === undefined) {
      st.dataset.saved = st.textContent ?? '';
      st.textContent = 'stale: this sweep was run for other controls';
    } else if (!stale && st.dataset.saved !== undefined) {
      st.textContent = st.dataset.saved;
      delete st.dataset.saved;
    }
  }
  plot.classList.toggle('stale', stale);
  plot.dataset.stale = String(stale);
  if (stale) {
    const what = changedPaths(withoutSwept(view.sweep.base), withoutSwept(sc));
    const list = what.slice(0, 3).join(', ') + (what.length > 3 ? `, +${what.length - 3} more` : '');
    box.querySelector('[data-sweep-stale-text]').textContent = `Stale: the controls changed since this sweep (${list}); the curve is of the old controls.`;
  }
  return stale;
}

function withoutSwept(sc) {
  return JSON.parse(sweepKey(sc, PATH) || '{}');
}

/** Draw the current sweep (and the kept one beside it), and the legend in words. */
export function renderSweep(view) {
  if (!view.sweep && !view.sweepKept) return;
  const r = view.root;
  const metric = r.querySelector('[name="sweep_metric"]').value;
  const empty = { x: [], line: [], stable: [], unstable: [] };
  const c = view.sweep ? sweepColumns(view.sweep.results, PATH, metric) : empty;
  const k = view.sweepKept ? sweepColumns(view.sweepKept.results, PATH, metric) : null;
  const m = mergeSweeps(c, k);
  view.sweepPlot.setData([m.x, m.line, m.stable, m.unstable, m.kept]);
  r.querySelector('[data-sweep-hint]').hidden = m.x.length > 0;
  const keep = r.querySelector('[data-action="sweep-keep"]');
  if (keep) keep.disabled = !view.sweep || view.sweep === view.sweepKept?.source;
  const drop = r.querySelector('[data-action="sweep-drop"]');
  if (drop) drop.hidden = !view.sweepKept;
  const legend = r.querySelector('[data-sweep-legend]');
  if (legend) {
    const parts = [];
    if (view.sweep) parts.push('━ grey line with dots: this sweep (green dot stable, hollow red unstable)');
    if (view.sweepKept) {
      const diff = view.sweep ? changedPaths(withoutSwept(view.sweepKept.base), withoutSwept(view.sweep.base)) : [];
      parts.push(`╍ purple dashed: kept sweep ${view.sweepKept.n}${diff.length ? ` (differs in ${diff.slice(0, 3).join(', ')})` : ' (same controls)'}`);
    }
    legend.textContent = parts.join(' · ');
  }
  markSweep(view, view.getScenario());
}
