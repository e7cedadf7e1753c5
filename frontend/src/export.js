// "Export controller": download the current scenario's controller as C or Python source (a zip
// from POST /api/v1/export), ready to wire into the rig's timer loop.

import './export.css';
import { ApiError, errorDetail } from './api.js';
import { scenario } from './state.js';

/** The file name of a Content-Disposition header (`attachment; filename="x.zip"`), or `fallback`. */
export function filenameFrom(disposition, fallback = 'flexarm_controller.zip') {
  const m = /filename\*?=(?:UTF-8'')?"?([^";]+)"?/i.exec(disposition ?? '');
  let name;
  try {
    name = m ? decodeURIComponent(m[1].trim()) : '';
  } catch {
    name = ''; // a malformed %-escape
  }
  // a bare file name only: never a path the browser would have to sanitise
  return /^[\w.-]+$/.test(name) ? name : fallback;
}

/** POST the scenario to the export endpoint; resolves to {blob, filename}, or throws an ApiError
 * naming the offending field (the server validates the scenario and the language). */
export async function fetchExport(sc, lang, fetchImpl = fetch) {
  const res = await fetchImpl(`/api/v1/export?lang=${encodeURIComponent(lang)}`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(sc),
  });
  if (!res.ok) {
    const body = await res.json().catch(() => null);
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

/** @type {ReturnType<typeof setTimeout> | undefined} */
let notifyTimer;

/** Say why an export failed, in the dashboard's toast. */
function notify(root, text) {
  const el = root.querySelector('[data-toast]');
  if (!el) return;
  el.textContent = text;
  el.hidden = false;
  clearTimeout(notifyTimer);
  notifyTimer = setTimeout(() => (el.hidden = true), 6000);
}

/** Keep the server's reason beside the export (`[data-export-why]`) until the next try: a toast
 * fades before a student reads why (e.g. an adaptive controller, which the export does not cover). */
function explain(root, e) {
  const el = root.querySelector('[data-export-why]');
  if (!el) return;
  el.textContent = e ? `The controller cannot be exported: ${e.message}${e.field ? ` (field ${e.field})` : ''}` : '';
  el.hidden = !e;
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
      explain(root, null);
    } catch (e) {
      notify(root, `Export failed: ${e.message}`);
      explain(root, e);
    } finally {
      btn.disabled = false;
    }
  });
}

// main.js imports this module once: the button then exports what the controls say, as the JSON
// button does (a run that is still on its way does not change which scenario that is)
if (typeof document !== 'undefined') installExport(document, scenario);
