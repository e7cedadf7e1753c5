// The 3D view (viser client in a same-origin iframe) and its frame-rate cap.
//
// A same-origin iframe shares the page's main thread. On a machine without a GPU (software
// WebGL: SwiftShader, llvmpipe) the viser render loop then costs 100+ ms per frame and the plots
// starve. The page can cap the frame's requestAnimationFrame: the 3D arm still follows the server
// (its state arrives over viser's websocket), it is only drawn less often.

/** Frame interval [ms] for a mode: 0 = uncapped. `busy` = a run is being computed / streamed. */
export function frameInterval(mode, { software = false, busy = false } = {}) {
  switch (mode) {
    case 'full':
      return 0;
    case 'capped':
      return busy ? 250 : 1000 / 15;
    case 'paused':
      return 1000;
    case 'auto':
    default:
      // software WebGL blocks the main thread ~90 ms a frame here: 5 fps, none while a run
      // is being computed and streamed (the plots come first)
      if (!software) return 0;
      return busy ? 1000 : 200;
  }
}

/** Whether a WebGL renderer string names a software rasteriser. */
export function isSoftwareRenderer(renderer) {
  return /swiftshader|llvmpipe|softpipe|software|microsoft basic render/i.test(String(renderer ?? ''));
}

/** The page's WebGL renderer (one throwaway context), or null without WebGL. */
export function detectRenderer(doc = document) {
  try {
    const c = doc.createElement('canvas');
    const gl = c.getContext('webgl2') || c.getContext('webgl');
    if (!gl) return null;
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const r = ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return String(r);
  } catch {
    return null;
  }
}

/**
 * Wraps the frame window's requestAnimationFrame so that callbacks run at most every
 * `interval` ms (0: untouched). Works on whatever the frame asks after installation.
 */
export class FrameCap {
  constructor() {
    this.interval = 0;
    this.win = null;
    this.frames = 0; // callbacks run, and their total time [ms] (diagnostics)
    this.frameMs = 0;
  }

  install(win) {
    let orig, origCancel;
    try {
      if (!win || win.__flexarmFrameCap) return;
      orig = win.requestAnimationFrame.bind(win);
      origCancel = win.cancelAnimationFrame.bind(win);
    } catch {
      return; // not same-origin
    }
    this.win = win;
    const cap = this;
    let last = 0;
    let nextId = 1e9; // far from the browser's own ids
    const handles = new Map(); // our id -> {raf} | {timer}
    win.requestAnimationFrame = (cb) => {
      const id = nextId++;
      const run = (ts) => {
        handles.delete(id);
        const t0 = win.performance.now();
        last = t0;
        try {
          cb(ts);
        } finally {
          const dt = win.performance.now() - t0;
          cap.frames++;
          cap.frameMs += dt;
        }
      };
      const wait = cap.interval > 0 ? cap.interval - (win.performance.now() - last) : 0;
      if (wait <= 1) {
        handles.set(id, { raf: orig(run) });
      } else {
        handles.set(id, {
          timer: win.setTimeout(() => {
            handles.set(id, { raf: orig(run) });
          }, wait),
        });
      }
      return id;
    };
    win.cancelAnimationFrame = (id) => {
      const h = handles.get(id);
      if (!h) return origCancel(id);
      if (h.raf) origCancel(h.raf);
      if (h.timer) win.clearTimeout(h.timer);
      handles.delete(id);
    };
    win.__flexarmFrameCap = this;
  }

  set(interval) {
    this.interval = interval;
  }
}

/**
 * Hides viser's own chrome in the embedded view: its control sheet (in a narrow frame viser
 * switches to a mobile layout whose sheet covers the arm) and its notices (e.g. the software
 * WebGL warning). The scene and its mouse camera controls stay. Same-origin frames only.
 */
export function hideViserChrome(win) {
  try {
    const doc = win?.document;
    if (!doc || doc.getElementById('flexarm-embed-style')) return false;
    const style = doc.createElement('style');
    style.id = 'flexarm-embed-style';
    style.textContent = VISER_CHROME_CSS;
    (doc.head || doc.documentElement).appendChild(style);
    return true;
  } catch {
    return false; // not same-origin
  }
}

export const VISER_CHROME_CSS =
  '#root .mantine-Paper-root, .mantine-Notifications-root, .mantine-Notification-root' +
  ' { display: none !important; }';

// ---- the arm follows the plots' cursor; deflection scale; camera presets ----

/** The deflection exaggerations offered (1: true). The server accepts 1 to 50. */
export const SCALES = [1, 2, 5, 10, 20, 50];

/** The on-screen words for a deflection scale. */
export function scaleText(scale) {
  return scale > 1 ? `bend drawn ×${scale}: exaggerated` : 'bend drawn ×1: true';
}

/**
 * Latest wins, at most one send per frame: values pushed between two frames replace each
 * other, and the one left is sent at the next frame if it differs from the last one sent. A
 * busy channel (`ready()` false) keeps the value for a later frame: nothing ever queues, however
 * fast the cursor moves.
 * @template T
 */
export class LatestWins {
  /**
   * @param {(v: T) => boolean} send  sends; false if it could not (kept, tried next frame)
   * @param {{schedule?: (cb: () => void) => any, ready?: () => boolean}} [opts]
   */
  constructor(send, { schedule = (cb) => requestAnimationFrame(cb), ready = () => true } = {}) {
    this.sendFn = send;
    this.schedule = schedule;
    this.ready = ready;
    /** @type {T | undefined} */
    this.pending = undefined;
    /** @type {T | undefined} */
    this.last = undefined;
    this.scheduled = false;
    this.sent = 0; // sends done (diagnostics, tests)
    this.pushed = 0; // values pushed
  }

  /** @param {T} v */
  push(v) {
    this.pushed++;
    this.pending = v;
    if (!this.scheduled) {
      this.scheduled = true;
      this.schedule(() => this.flush());
    }
  }

  flush() {
    this.scheduled = false;
    const v = this.pending;
    if (v === undefined) return;
    if (v === this.last) {
      this.pending = undefined;
      return;
    }
    if (!this.ready() || !this.sendFn(v)) {
      this.scheduled = true; // keep the one value, try again next frame
      this.schedule(() => this.flush());
      return;
    }
    this.sent++;
    this.last = v;
    this.pending = undefined;
  }

  /** Forget the last value sent (e.g. a new server: send the next one even if equal). */
  reset() {
    this.last = undefined;
  }
}

/**
 * viser's client retries its websocket only while its document has focus; embedded in the
 * dashboard it never has, so after a server restart the 3D view would stay dead. Make the
 * embedded client believe it has focus (it then retries every second on its own), and nudge it
 * with a focus event (e.g. when the dashboard's own stream is back). Same-origin frames only.
 */
export function keepViserRetrying(win, nudge = false) {
  try {
    const doc = win?.document;
    if (!doc) return false;
    if (!win.__flexarmRetry) {
      doc.hasFocus = () => true;
      win.__flexarmRetry = true;
    }
    if (nudge) win.dispatchEvent(new win.Event('focus'));
    return true;
  } catch {
    return false; // not same-origin
  }
}
