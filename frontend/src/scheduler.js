// When to start a run (pure, timers injected for the tests).
//
// The first change starts a run at once; changes within the same animation frame collapse into
// one run at the next frame. While a fresh run is still streaming, the newest state waits in a
// single slot until that run is done (or `holdMs` passed), so a drag shows whole runs rather than
// runs cancelled half-way; after `holdMs` a new run cancels the old one (the server's latest
// wins). Nothing ever queues: the slot only remembers that the controls changed.

export class RunScheduler {
  constructor({
    start,
    raf = (cb) => requestAnimationFrame(cb),
    now = () => performance.now(),
    setTimer = (cb, ms) => setTimeout(cb, ms),
    clearTimer = (h) => clearTimeout(h),
    holdMs = 250,
    canHold = () => true,
  }) {
    this.start = start;
    this.raf = raf;
    this.now = now;
    this.setTimer = setTimer;
    this.clearTimer = clearTimer;
    this.holdMs = holdMs;
    this.canHold = canHold;
    this.dirty = false;
    this.frameLocked = false;
    this.inFlight = false;
    this.sentAt = -Infinity;
    this.timer = null;
  }

  /** The controls changed. */
  request() {
    this.dirty = true;
    this.pump();
  }

  /** The run in flight is done (or failed). */
  settled() {
    this.inFlight = false;
    this.pump();
  }

  pump() {
    if (!this.dirty || this.frameLocked) return;
    if (this.inFlight && this.canHold()) {
      const age = this.now() - this.sentAt;
      if (age < this.holdMs) {
        if (this.timer != null) this.clearTimer(this.timer);
        this.timer = this.setTimer(() => {
          this.timer = null;
          this.pump();
        }, this.holdMs - age + 1);
        return;
      }
    }
    if (this.timer != null) {
      this.clearTimer(this.timer);
      this.timer = null;
    }
    this.dirty = false;
    this.inFlight = true;
    this.sentAt = this.now();
    this.frameLocked = true;
    this.raf(() => {
      this.frameLocked = false;
      this.pump();
    });
    this.start();
  }
}
