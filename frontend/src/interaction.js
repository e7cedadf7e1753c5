// While a student moves the controls, the 3D frame waits. The viser frame is same-origin: it
// shares this page's main thread, and without a GPU (software WebGL) each of its frames is a
// 40-190 ms task measured here, so a frame drawn during a drag delays the run's redraw behind it
// and breaks the drag into long tasks. The frame's requestAnimationFrame callbacks are deferred
// until `HOLD_MS` after the last `input` of a control; then the arm is drawn again (its state
// kept arriving over viser's websocket meanwhile, so it shows the latest run at once).
// It composes with viewer3d.FrameCap (either may wrap the other).

/** How long after a control's last input the 3D frame stays held [ms]. */
export const HOLD_MS = 500;

export class FrameHold {
  /** @param {{now?: () => number}} [opts] */
  constructor({ now = () => performance.now() } = {}) {
    this.now = now;
    this.until = 0;
    this.deferred = 0; // frames deferred (diagnostics: bench_dashboard.py reports it)
    this.wins = new WeakSet();
  }

  /** Hold the frame for `ms` from now (extends a running hold, never shortens it). */
  hold(ms = HOLD_MS) {
    this.until = Math.max(this.until, this.now() + ms);
  }

  get held() {
    return this.until > this.now();
  }

  /**
   * Wrap `win`'s requestAnimationFrame / cancelAnimationFrame (same-origin frames only; a
   * second call on the same window does nothing). A callback due while held is re-armed for
   * the end of the hold; cancelling works on it in every state.
   */
  install(win) {
    let raf, cancel;
    try {
      if (!win || this.wins.has(win) || win.__flexarmHold) return false;
      raf = win.requestAnimationFrame.bind(win);
      cancel = win.cancelAnimationFrame.bind(win);
    } catch {
      return false; // not same-origin
    }
    this.wins.add(win);
    win.__flexarmHold = this;
    const hold = this;
    const live = new Map(); // our id -> {raf} | {timer}
    let nextId = 2e9;
    win.requestAnimationFrame = (cb) => {
      const id = nextId++;
      const run = (ts) => {
        if (!live.has(id)) return;
        const wait = hold.until - hold.now();
        if (wait > 0) {
          hold.deferred++;
          live.set(id, { timer: win.setTimeout(() => live.set(id, { raf: raf(run) }), wait + 1) });
          return;
        }
        live.delete(id);
        cb(ts);
      };
      live.set(id, { raf: raf(run) });
      return id;
    };
    win.cancelAnimationFrame = (id) => {
      const h = live.get(id);
      if (!h) return cancel(id);
      if (h.raf) cancel(h.raf);
      if (h.timer) win.clearTimeout(h.timer);
      live.delete(id);
    };
    return true;
  }
}

export const frameHold = new FrameHold();

/**
 * Hold the 3D frame while the controls in `controls` are moved, and wrap the frame's window as
 * soon as it exists (again after each load: a reload is a new window).
 * @param {HTMLIFrameElement} frame
 * @param {HTMLElement} controls
 */
export function installFrameHold(frame, controls, hold = frameHold) {
  controls.addEventListener('input', () => hold.hold(), { capture: true, passive: true });
  const attach = () => {
    try {
      const w = frame.contentWindow;
      if (w && w.location.pathname.startsWith('/viser')) return hold.install(w) || hold.wins.has(w);
    } catch {
      return true; // cross-origin: nothing to hold
    }
    return false;
  };
  frame.addEventListener('load', attach);
  const early = setInterval(() => attach() && clearInterval(early), 20);
  setTimeout(() => clearInterval(early), 15000);
}
