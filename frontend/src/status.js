// Status line, error banner and toasts.

import { $ } from './dom.js';
import { ctx, run } from './state.js';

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

export function setStatus(kind, text) {
  const el = $('[data-status]');
  el.dataset.status = kind;
  $('[data-status-text]').textContent = text;
}

export function onConn(s) {
  ctx.connState = s;
  if (s === 'open') setStatus('ok', run.current ? $('[data-status-text]').textContent.replace('offline — ', '') : 'connected');
  else if (s === 'closed') setStatus('offline', 'offline — reconnecting…');
}

export function showError(text) {
  const b = $('[data-error]');
  b.textContent = text;
  b.hidden = false;
}

export function clearError() {
  $('[data-error]').hidden = true;
}
