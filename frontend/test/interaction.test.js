import { describe, it, expect } from 'vitest';
import { FrameHold } from '../src/interaction.js';

/** A window whose frames and timers run when the test says (time in ms, by hand). */
function fakeWindow(clock) {
  const frames = new Map();
  const timers = new Map();
  let next = 1;
  const win = {
    requestAnimationFrame: (cb) => {
      frames.set(next, cb);
      return next++;
    },
    cancelAnimationFrame: (id) => frames.delete(id),
    setTimeout: (cb, ms) => {
      timers.set(next, { cb, at: clock.t + ms });
      return next++;
    },
    clearTimeout: (id) => timers.delete(id),
    frame() {
      const due = [...frames.values()];
      frames.clear();
      due.forEach((cb) => cb(clock.t));
    },
    advance(ms) {
      clock.t += ms;
      for (const [id, t] of [...timers]) {
        if (t.at <= clock.t) {
          timers.delete(id);
          t.cb();
        }
      }
    },
  };
  return win;
}

describe('FrameHold', () => {
  it('defers the frame while held and runs it once the hold ends, exactly once', () => {
    const clock = { t: 0 };
    const hold = new FrameHold({ now: () => clock.t });
    const win = fakeWindow(clock);
    expect(hold.install(win)).toBe(true);
    expect(hold.install(win)).toBe(false); // once per window
    const ran = [];
    win.requestAnimationFrame(() => ran.push(clock.t));
    win.frame();
    expect(ran).toEqual([0]); // not held: at once
    hold.hold(500);
    win.requestAnimationFrame(() => ran.push(clock.t));
    win.frame();
    win.advance(200);
    win.frame();
    expect(ran).toEqual([0]);
    expect(hold.deferred).toBe(1);
    hold.hold(500); // a new input at 200 ms: held until 700
    win.advance(350); // 550: the timer of the first hold fires, re-arms a frame, still held
    win.frame();
    expect(ran).toEqual([0]);
    win.advance(200); // 750
    win.frame();
    expect(ran).toEqual([0, 750]);
    win.advance(1000);
    win.frame();
    expect(ran).toEqual([0, 750]);
  });

  it('a cancelled callback never runs, held or not', () => {
    const clock = { t: 0 };
    const hold = new FrameHold({ now: () => clock.t });
    const win = fakeWindow(clock);
    hold.install(win);
    const ran = [];
    const a = win.requestAnimationFrame(() => ran.push('a'));
    win.cancelAnimationFrame(a);
    win.frame();
    hold.hold(100);
    const b = win.requestAnimationFrame(() => ran.push('b'));
    win.frame(); // deferred to a timer
    win.cancelAnimationFrame(b);
    win.advance(200);
    win.frame();
    expect(ran).toEqual([]);
  });
});
