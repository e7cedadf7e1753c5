import { describe, it, expect } from 'vitest';
import { RunScheduler } from '../src/scheduler.js';

function harness(opts = {}) {
  let t = 0;
  const frames = [];
  const timers = [];
  const starts = [];
  const s = new RunScheduler({
    start: () => starts.push(t),
    raf: (cb) => frames.push(cb),
    now: () => t,
    setTimer: (cb, ms) => {
      const h = { cb, at: t + ms };
      timers.push(h);
      return h;
    },
    clearTimer: (h) => {
      const i = timers.indexOf(h);
      if (i >= 0) timers.splice(i, 1);
    },
    holdMs: 250,
    ...opts,
  });
  return {
    s,
    starts,
    frame() {
      t += 16;
      const cbs = frames.splice(0);
      cbs.forEach((cb) => cb());
    },
    advance(ms) {
      t += ms;
      for (const h of timers.splice(0).filter((x) => x.at <= t)) h.cb();
    },
    get pendingTimers() {
      return timers.length;
    },
  };
}

describe('RunScheduler', () => {
  it('starts the first run at once', () => {
    const h = harness();
    h.s.request();
    expect(h.starts).toEqual([0]);
  });

  it('collapses a burst of changes into one more run, never a queue', () => {
    const h = harness();
    for (let i = 0; i < 40; i++) h.s.request();
    expect(h.starts.length).toBe(1);
    h.s.settled();
    expect(h.starts.length).toBe(1); // same frame: waits for the next one
    h.frame();
    expect(h.starts.length).toBe(2);
    h.s.settled();
    h.frame();
    h.frame();
    expect(h.starts.length).toBe(2); // nothing left
  });

  it('holds the newest state while a fresh run streams, then sends it when done', () => {
    const h = harness();
    h.s.request(); // run 1 in flight
    h.frame();
    h.s.request(); // held: run 1 is 16 ms old
    h.frame();
    expect(h.starts.length).toBe(1);
    h.s.settled(); // run 1 done -> run 2 at once
    expect(h.starts.length).toBe(2);
  });

  it('cancels a run that takes too long (latest wins)', () => {
    const h = harness();
    h.s.request();
    h.frame();
    h.s.request();
    expect(h.pendingTimers).toBe(1);
    h.advance(300); // run 1 never finished
    expect(h.starts.length).toBe(2);
  });

  it('does not hold when told not to (real-time pace)', () => {
    const h = harness({ canHold: () => false });
    h.s.request();
    h.frame();
    h.s.request();
    expect(h.starts.length).toBe(2);
  });
});
