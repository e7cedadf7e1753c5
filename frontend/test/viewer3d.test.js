import { describe, it, expect } from 'vitest';
import { FrameCap, VISER_CHROME_CSS, frameInterval, hideViserChrome, isSoftwareRenderer } from '../src/viewer3d.js';

describe('3D frame-rate cap', () => {
  it('caps only software WebGL in auto mode', () => {
    expect(frameInterval('auto', { software: false })).toBe(0);
    expect(frameInterval('auto', { software: true })).toBeGreaterThan(100);
    expect(frameInterval('auto', { software: true, busy: true })).toBeGreaterThan(frameInterval('auto', { software: true }));
    expect(frameInterval('full', { software: true, busy: true })).toBe(0);
    expect(frameInterval('paused')).toBe(1000);
  });

  it('recognises software renderers', () => {
    expect(isSoftwareRenderer('ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero)), SwiftShader driver)')).toBe(true);
    expect(isSoftwareRenderer('llvmpipe (LLVM 15.0.6, 256 bits)')).toBe(true);
    expect(isSoftwareRenderer('ANGLE (NVIDIA, NVIDIA GeForce RTX 3060 Direct3D11)')).toBe(false);
    expect(isSoftwareRenderer(null)).toBe(false);
  });

  it("wraps a window's requestAnimationFrame", () => {
    let t = 0;
    const rafs = [];
    const timers = [];
    const win = {
      performance: { now: () => t },
      requestAnimationFrame: (cb) => rafs.push(cb),
      cancelAnimationFrame: () => {},
      setTimeout: (cb, ms) => timers.push({ cb, ms }),
      clearTimeout: () => {},
    };
    const cap = new FrameCap();
    cap.install(win);
    cap.install(win); // idempotent
    let calls = 0;
    win.requestAnimationFrame(() => calls++);
    expect(rafs.length).toBe(1); // uncapped: straight through
    rafs.shift()(0);
    expect(calls).toBe(1);
    cap.set(200);
    t = 50;
    win.requestAnimationFrame(() => calls++);
    expect(rafs.length).toBe(0);
    expect(timers[0].ms).toBe(150); // waits for the rest of the interval
    timers.shift().cb();
    rafs.shift()(0);
    expect(calls).toBe(2);
    expect(cap.frames).toBe(2);
  });

  it('ignores windows it cannot touch', () => {
    const cap = new FrameCap();
    const hostile = new Proxy({}, { get() { throw new Error('SecurityError'); } });
    expect(() => cap.install(hostile)).not.toThrow();
    expect(() => cap.install(null)).not.toThrow();
  });
});

describe('hideViserChrome', () => {
  function fakeWindow() {
    const children = [];
    const byId = {};
    const doc = {
      head: { appendChild: (el) => { children.push(el); byId[el.id] = el; } },
      createElement: () => ({ id: '', textContent: '' }),
      getElementById: (id) => byId[id] ?? null,
    };
    return { win: { document: doc }, children };
  }

  it('injects one style that hides the panel and notices', () => {
    const { win, children } = fakeWindow();
    expect(hideViserChrome(win)).toBe(true);
    expect(hideViserChrome(win)).toBe(false); // once per document
    expect(children).toHaveLength(1);
    expect(children[0].textContent).toBe(VISER_CHROME_CSS);
    expect(VISER_CHROME_CSS).toMatch(/mantine-Paper-root/);
  });

  it('leaves a cross-origin frame alone', () => {
    const win = {};
    Object.defineProperty(win, 'document', { get() { throw new Error('SecurityError'); } });
    expect(hideViserChrome(win)).toBe(false);
  });
});

describe('the arm follows the cursor: latest wins', () => {
  function fakeFrames() {
    const q = [];
    return { schedule: (cb) => q.push(cb), frame: () => q.splice(0).forEach((cb) => cb()), get waiting() { return q.length; } };
  }

  it('sends at most one value per frame, the latest, and only when it changed', async () => {
    const { LatestWins } = await import('../src/viewer3d.js');
    const f = fakeFrames();
    const sent = [];
    const s = new LatestWins((v) => (sent.push(v), true), { schedule: f.schedule });
    for (let i = 0; i < 500; i++) s.push(i * 0.002);
    expect(sent).toEqual([]);
    expect(f.waiting).toBe(1); // one frame asked, however many moves
    f.frame();
    expect(sent).toEqual([499 * 0.002]);
    s.push(499 * 0.002); // the same time again: nothing to send
    f.frame();
    expect(sent.length).toBe(1);
    expect(s.pushed).toBe(501);
    expect(s.sent).toBe(1);
    s.reset(); // a new server: the same time is sent again
    s.push(499 * 0.002);
    f.frame();
    expect(sent.length).toBe(2);
  });

  it('keeps the one value while the channel is busy or closed, never a queue', async () => {
    const { LatestWins } = await import('../src/viewer3d.js');
    const f = fakeFrames();
    let ready = false;
    const sent = [];
    const s = new LatestWins((v) => (sent.push(v), true), { schedule: f.schedule, ready: () => ready });
    s.push(1);
    f.frame();
    s.push(2);
    s.push(3);
    f.frame();
    expect(sent).toEqual([]);
    expect(f.waiting).toBe(1);
    ready = true;
    f.frame();
    expect(sent).toEqual([3]);
    expect(f.waiting).toBe(0);
    // a send that fails (socket closed under it) is retried next frame, still one value
    let ok = false;
    const s2 = new LatestWins(() => ok, { schedule: f.schedule });
    s2.push(7);
    f.frame();
    expect(s2.sent).toBe(0);
    ok = true;
    f.frame();
    expect(s2.sent).toBe(1);
  });

  it('labels an exaggerated bend in words', async () => {
    const { scaleText, SCALES } = await import('../src/viewer3d.js');
    expect(scaleText(1)).toMatch(/×1: true/);
    expect(scaleText(10)).toMatch(/×10: exaggerated/);
    expect(SCALES[0]).toBe(1);
    expect(Math.max(...SCALES)).toBe(50);
  });

  it('keeps the embedded viser client retrying without focus', async () => {
    const { keepViserRetrying } = await import('../src/viewer3d.js');
    const events = [];
    const win = { document: { hasFocus: () => false }, Event: class { constructor(t) { this.type = t; } }, dispatchEvent: (e) => events.push(e.type) };
    expect(keepViserRetrying(win)).toBe(true);
    expect(win.document.hasFocus()).toBe(true);
    keepViserRetrying(win, true);
    expect(events).toEqual(['focus']);
    expect(keepViserRetrying(null)).toBe(false);
  });
});
