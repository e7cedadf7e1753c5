// "Export controller": download the current scenario's controller as C or Python source (a zip
// from POST /api/v1/export), ready to wire into the rig's timer loop.

import './export.css';
import { ApiError, errorDetail } from './api.js';

export const EXPORT_LANGS = ['c', 'python'];

/** The file name of a Content-Disposition header (`attachment; filename="x.zip"`), or `fallback`. */
export function filenameFrom(disposition, fallback = 'flexarm_controller.zip') {
  const m = /filename\*?=(?:UTF-8'')?"?([^";]+)"?/i.exec(disposition ?? '');
  const name = m ? decodeURIComponent(m[1].trim()) : '';
  // a bare file name only: never a path the browser would have to sanitise
  return /^[\w.-]+$/.test(name) ? name : fallback;
}

/** POST the scenario to the export endpoint; resolves to {blob, filename}, or throws an ApiError
 * naming the offending field. */
export async function fetchExport(scenario, lang, fetchImpl = fetch) {
  if (!EXPORT_LANGS.includes(lang)) throw new ApiError(400, `lang: must be one of ${EXPORT_LANGS.join(', ')}`, 'lang');
  const res = await fetchImpl(`/api/v1/export?lang=${encodeURIComponent(lang)}`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(scenario),
  });
  if (!res.ok) {
    let body = null;
    try {
      body = await res.json();
    } catch {
      body = null;
    }
    const { detail, field } = errorDetail(body, res.status);
    throw new ApiError(res.status, detail, field);
  }
  return { blob: await res.blob(), filename: filenameFrom(res.headers.get('content-disposition')) };
}

function saveBlob(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

function notify(root, text) {
  const el = root.querySelector('[data-toast]');
  if (!el) return;
  el.textContent = text;
  el.hidden = false;
  clearTimeout(notify.timer);
  notify.timer = setTimeout(() => (el.hidden = true), 6000);
}

/** Wire the button `[data-action="export-controller"]` (and its language select
 * `[name="export_lang"]`) to download the scenario `getScenario()` returns. */
export function installExport(root, getScenario) {
  const btn = root.querySelector('[data-action="export-controller"]');
  const sel = root.querySelector('[name="export_lang"]');
  if (!btn) return;
  btn.addEventListener('click', async () => {
    const sc = getScenario();
    if (!sc) return;
    btn.disabled = true;
    try {
      const { blob, filename } = await fetchExport(sc, sel?.value ?? 'c');
      saveBlob(blob, filename);
      btn.dataset.exported = filename;
    } catch (e) {
      notify(root, `Export failed: ${e.message}`);
    } finally {
      btn.disabled = false;
    }
  });
}

// Until main.js offers a hook, take the scenario of the controls (as the JSON button does) from
// the dashboard's page handle, which main.js sets as window.__flexarm.
if (typeof window !== 'undefined' && typeof document !== 'undefined') {
  installExport(document, () => {
    const fx = window.__flexarm;
    return typeof fx?.scenario === 'function' ? fx.scenario() : (fx?.run?.current?.scenario ?? null);
  });
}
