import { describe, it, expect } from 'vitest';
import { isCurrentFrame, getTabId, streamUrl, newTabId, runMessage, FAST_CHUNK } from '../src/stream.js';

function memStorage() {
  const m = new Map();
  return { getItem: (k) => (m.has(k) ? m.get(k) : null), setItem: (k, v) => m.set(k, String(v)), m };
}

describe('latest wins', () => {
  it('keeps only frames of the latest run', () => {
    expect(isCurrentFrame({ type: 'chunk', id: 'a-2' }, 'a-2')).toBe(true);
    expect(isCurrentFrame({ type: 'chunk', id: 'a-1' }, 'a-2')).toBe(false);
    expect(isCurrentFrame({ type: 'started', id: 'a-1' }, 'a-2')).toBe(false);
    expect(isCurrentFrame({ type: 'done', id: 'a-1' }, 'a-2')).toBe(false);
    expect(isCurrentFrame({ type: 'error', id: 'a-1' }, 'a-2')).toBe(false);
    expect(isCurrentFrame({ type: 'error', id: null }, 'a-2')).toBe(true);
    expect(isCurrentFrame({ type: 'replay', id: 'a-1' }, 'a-2')).toBe(true);
    expect(isCurrentFrame(null, 'a')).toBe(false);
  });
});

describe('tab id', () => {
  it('is random, kept in the storage and valid for the server', () => {
    const st = memStorage();
    const a = getTabId(st);
    expect(a).toMatch(/^[A-Za-z0-9_-]{4,64}$/);
    expect(getTabId(st)).toBe(a);
    expect(getTabId(memStorage())).not.toBe(a);
    st.setItem('flexarm.tabId', 'bad id!');
    expect(getTabId(st)).not.toBe('bad id!');
    expect(newTabId()).not.toBe(newTabId());
  });

  it('works without storage', () => {
    expect(getTabId(null)).toMatch(/^[0-9a-f]{16}$/);
    const throwing = { getItem: () => { throw new Error('denied'); }, setItem: () => { throw new Error('denied'); } };
    expect(getTabId(throwing)).toMatch(/^[0-9a-f]{16}$/);
  });

  it('builds the websocket URL from the page location', () => {
    expect(streamUrl({ protocol: 'http:', host: '127.0.0.1:8000' }, 'ab12')).toBe('ws://127.0.0.1:8000/api/v1/stream?tab=ab12');
    expect(streamUrl({ protocol: 'https:', host: 'lab.example' }, 'x_y')).toBe('wss://lab.example/api/v1/stream?tab=x_y');
  });
});

describe('run message', () => {
  it('asks binary chunks, one frame per run at fast pace, the server default at realtime', () => {
    const fast = runMessage({ type: 'run', id: 'a', pace: 'fast' }, 'binary');
    expect(fast).toEqual({ type: 'run', id: 'a', pace: 'fast', format: 'binary', chunk: FAST_CHUNK });
    expect(FAST_CHUNK).toBeGreaterThanOrEqual(1501);
    expect(FAST_CHUNK).toBeLessThanOrEqual(16384);
    const rt = runMessage({ type: 'run', id: 'b', pace: 'realtime' }, 'binary');
    expect(rt.chunk).toBeUndefined();
    expect(runMessage({ type: 'run', id: 'c', format: 'json', chunk: 100 }, 'binary'))
      .toEqual({ type: 'run', id: 'c', format: 'json', chunk: 100 });
  });
});
