// Metric definitions from the core (GET /api/v1/metrics), shown as tooltips and help lines.

import { api } from './api.js';

let cache = null;

/** name -> {name, unit, definition}; fetched once (null entries when the API has none). */
export async function loadMetricInfo() {
  if (!cache) {
    cache = api('/api/v1/metrics')
      .then((r) => Object.fromEntries((r?.metrics ?? []).map((m) => [m.name, m])))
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
  for (const el of root.querySelectorAll('[data-metric]')) {
    const m = info[el.dataset.metric];
    const row = el.closest('tr');
    if (m && row) {
      row.title = m.definition;
      const th = row.querySelector('th');
      if (th) th.title = m.definition;
    }
  }
  const idealTh = root.querySelector('th.ideal-col');
  if (idealTh) idealTh.title = IDEAL_HELP;
  return info;
}
