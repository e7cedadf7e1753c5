// Status line, error banner and toasts. The status line says what is true (livestate.js):
// connected / running / reconnecting / offline, always in words beside the dot.

import { $ } from './dom.js';
import { ctx } from './state.js';
import { connState, statusView } from './livestate.js';

let toastTimer = null;

export function toast(text, url = null) {
  const el = $('[data-toast]');
  el.innerHTML = '';
  el.append(text);
  if (url) {
    const inp = document.createElement('input');
    inp.value = url;
    inp.readOnly = true;
    inp.className = 'toast-url';
    el.append(inp);
    setTimeout(() => inp.select(), 0);
  }
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => (el.hidden = true), url ? 8000 : 2200);
}

/** What the latest run says (shown while connected) and the connection as the line shows it. */
export const status = {
  /** @type {{kind: 'idle' | 'running' | 'ok' | 'error', text: string} | null} */
  runNote: null,
  /** @type {'connecting' | 'connected' | 'reconnecting' | 'offline'} */
  conn: 'connecting',
  failures: 0, // closes since the stream was last open
  everOpen: false,
};

function renderStatus() {
  const v = statusView(status.conn, status.runNote);
  const el = $('[data-status]');
  el.dataset.status = v.kind;
  el.dataset.conn = status.conn;
  $('[data-status-text]').textContent = v.text;
}

/** The latest run's note: kind 'running' | 'ok' | 'error' (the line shows it while connected). */
export function setStatus(kind, text) {
  status.runNote = { kind, text };
  renderStatus();
}

/**
 * The stream's state changed; true when it just opened again after being closed.
 * @param {'connecting' | 'open' | 'closed'} s
 */
export function onConn(s) {
  ctx.connState = s;
  const wasDown = status.failures > 0;
  if (s === 'open') {
    status.failures = 0;
    status.everOpen = true;
  } else if (s === 'closed') {
    status.failures++;
  }
  status.conn = connState(s, status.failures, { everOpen: status.everOpen });
  renderStatus();
  return s === 'open' && wasDown;
}

export function showError(text) {
  const b = $('[data-error]');
  b.textContent = text;
  b.hidden = false;
}

export function clearError() {
  $('[data-error]').hidden = true;
}
