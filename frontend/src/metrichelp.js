// Metric definitions from the core (GET /api/v1/metrics), shown as tooltips and help lines.

import { api } from './api.js';

let cache = null;

/** The bound of `model_valid` on |θm − θt| [rad], from the API (null until loaded). */
export const modelLimit = { rad: null };

/** name -> {name, unit, definition}; fetched once (empty when the API has none). */
export async function loadMetricInfo() {
  if (!cache) {
    cache = api('/api/v1/metrics')
      .then((r) => {
        modelLimit.rad = r?.model_deflection_limit ?? null;
        return Object.fromEntries((r?.metrics ?? []).map((m) => [m.name, m]));
      })
      .catch(() => ({}));
  }
  return cache;
}

/** What the "Ideal" column is, in one line. */
export const IDEAL_HELP =
  'Ideal: the same controller and true plant with no Coulomb friction and perfect sensors (no encoder quantisation, no gauge noise): what the paper simulates. Saturation stays.';

/**
 * Put each metric's definition on its table row (title) of the metrics card: rows carry
 * [data-metric="name"]; the header of the ideal column gets IDEAL_HELP.
 */
export async function decorateMetricRows(root = document) {
  const info = await loadMetricInfo();
  for (const el of /** @type {NodeListOf<HTMLElement>} */ (root.querySelectorAll('[data-metric]'))) {
    const m = info[el.dataset.metric];
    const row = /** @type {HTMLElement | null} */ (el.closest('tr'));
    if (m && row) {
      row.title = m.definition;
      const th = /** @type {HTMLElement | null} */ (row.querySelector('th'));
      if (th) th.title = m.definition;
    }
  }
  const idealTh = /** @type {HTMLElement | null} */ (root.querySelector('th.ideal-col'));
  if (idealTh) idealTh.title = IDEAL_HELP;
  const table = root.querySelector('.metric-table');
  if (table && !root.querySelector('[data-ideal-help]')) {
    const p = document.createElement('p');
    p.className = 'help-line';
    p.dataset.idealHelp = '';
    p.textContent = `${IDEAL_HELP} Hover a metric for its definition.`;
    table.after(p);
  }
  return info;
}
