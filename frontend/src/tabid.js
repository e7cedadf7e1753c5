// This browser tab's id (kept across reloads, unique among open tabs).

import { getTabId, newTabId } from './stream.js';

export async function uniqueTabId() {
  // sessionStorage survives reloads (same viser scene) but a duplicated tab copies it: ask the
  // other tabs whether the id is taken, and take a fresh one if so.
  let id = getTabId(window.sessionStorage);
  if (typeof BroadcastChannel === 'undefined') return { id, channel: null };
  const channel = new BroadcastChannel('flexarm-tab-ids');
  const nonce = newTabId();
  const taken = await new Promise((resolve) => {
    const timer = setTimeout(() => resolve(false), 60);
    channel.onmessage = (ev) => {
      if (ev.data?.type === 'taken' && ev.data.nonce === nonce) {
        clearTimeout(timer);
        resolve(true);
      }
    };
    channel.postMessage({ type: 'who', id, nonce });
  });
  if (taken) {
    id = newTabId();
    try {
      window.sessionStorage.setItem('flexarm.tabId', id);
    } catch {
      /* ignore */
    }
  }
  channel.onmessage = (ev) => {
    if (ev.data?.type === 'who' && ev.data.id === id && ev.data.nonce !== nonce) {
      channel.postMessage({ type: 'taken', id, nonce: ev.data.nonce });
    }
  };
  return { id, channel };
}
