// The run stream (WS /api/v1/stream?tab=...): reconnects, sends the latest run when (re)opened,
// and lets the page ignore frames of runs it no longer wants (latest wins). Runs are asked with
// "format": "binary": chunks arrive as binary frames (src/binframe.js), ~45 % fewer bytes than
// JSON and no number parsing; started/done/error stay JSON text.

import { decodeChunk } from './binframe.js';

const RUN_FRAMES = new Set(['started', 'chunk', 'done', 'error']);

/** Whether a server frame belongs to the latest run we asked for. */
export function isCurrentFrame(msg, latestId) {
  if (!msg || typeof msg !== 'object') return false;
  if (!RUN_FRAMES.has(msg.type)) return true; // replay and other frames are not per-run
  if (msg.type === 'error' && (msg.id === null || msg.id === undefined)) return true; // frame-level error
  return msg.id === latestId;
}

export function streamUrl(loc, tabId) {
  const proto = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  return `${proto}//${loc.host}/api/v1/stream?tab=${encodeURIComponent(tabId)}`;
}

/** Samples per chunk frame the page asks for at fast pace: a default run (1,501 samples) in one
 * frame, so the server sends three frames per run instead of eighteen (the server's limit is
 * 16384; realtime pace keeps the server's small chunks, which fill the plots as time passes). */
export const FAST_CHUNK = 4096;

/** A run message as the page sends it: the stream's chunk format, and at fast pace one chunk. */
export function runMessage(msg, format) {
  if (!msg) return msg;
  const out = { ...msg };
  if (out.format === undefined && format) out.format = format;
  if (out.chunk === undefined && out.pace !== 'realtime') out.chunk = FAST_CHUNK;
  return out;
}

export class Stream {
  /**
   * @param {string} url
   * @param {{onMessage?: (msg: any) => void, onStatus?: (state: 'connecting' | 'open' | 'closed') => void, format?: 'binary' | 'json'}} [handlers]
   *   format: how run chunks are asked ("binary" frames by default; "json" as scripts get them)
   */
  constructor(url, { onMessage, onStatus, format = 'binary' } = {}) {
    this.url = url;
    this.format = format;
    this.onMessage = onMessage ?? (() => {});
    this.onStatus = onStatus ?? (() => {});
    this.ws = null;
    this.pendingRun = null; // the latest run asked while disconnected
    this.lastRun = null;
    this._delay = 250;
    this._closed = false;
    this.connect();
  }

  get open() {
    return this.ws && this.ws.readyState === WebSocket.OPEN;
  }

  connect() {
    if (this._closed) return;
    this.onStatus('connecting');
    const ws = new WebSocket(this.url);
    this.ws = ws;
    ws.binaryType = 'arraybuffer';
    ws.onopen = () => {
      this._delay = 250;
      this.onStatus('open');
      if (this.pendingRun) {
        const m = this.pendingRun;
        this.pendingRun = null;
        ws.send(JSON.stringify(m));
      }
    };
    ws.onmessage = (ev) => {
      let msg;
      try {
        msg = typeof ev.data === 'string' ? JSON.parse(ev.data) : decodeChunk(ev.data);
      } catch {
        return;
      }
      this.onMessage(msg);
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.onStatus('closed');
      // a run in flight is lost with the socket: ask for it again once reconnected
      if (this.lastRun && !this.pendingRun) this.pendingRun = this.lastRun;
      if (!this._closed) {
        setTimeout(() => this.connect(), this._delay);
        this._delay = Math.min(this._delay * 2, 4000);
      }
    };
    ws.onerror = () => {};
  }

  /** Ask for a run (latest wins: a run asked while offline replaces the pending one). */
  run(msg) {
    msg = runMessage(msg, this.format);
    this.lastRun = msg;
    if (this.open) this.ws.send(JSON.stringify(msg));
    else this.pendingRun = msg;
  }

  /** The run completed: nothing to re-ask after a reconnect. */
  settled(id) {
    if (this.lastRun && this.lastRun.id === id) this.lastRun = null;
  }

  send(msg) {
    if (this.open) {
      this.ws.send(JSON.stringify(msg));
      return true;
    }
    return false;
  }

  close() {
    this._closed = true;
    if (this.ws) this.ws.close();
  }
}

/** The tab-id pattern: the same as the server's app.tabs.TAB_PATTERN (a test checks they agree). */
export const TAB_ID_RE = /^[A-Za-z0-9_-]{1,64}$/;

/** A random id for this browser tab, kept in sessionStorage (reloads keep it). */
export function getTabId(storage, random = Math.random) {
  const KEY = 'flexarm.tabId';
  let id;
  try {
    id = storage?.getItem(KEY);
  } catch {
    id = null;
  }
  if (!id || !TAB_ID_RE.test(id)) {
    id = newTabId(random);
    try {
      storage?.setItem(KEY, id);
    } catch {
      /* storage may be unavailable */
    }
  }
  return id;
}

export function newTabId(random = Math.random) {
  if (typeof crypto !== 'undefined' && crypto.getRandomValues && random === Math.random) {
    const b = new Uint8Array(8);
    crypto.getRandomValues(b);
    return Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
  }
  let s = '';
  for (let i = 0; i < 16; i++) s += Math.floor(random() * 16).toString(16);
  return s;
}
