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
