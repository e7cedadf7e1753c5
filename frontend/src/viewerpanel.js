// The embedded 3D view: its frame-rate cap (busy / software renderer), the iframe, and what the
// dashboard asks of the arm over the run stream: the plots' cursor time (seek, latest wins),
// the deflection scale and the camera preset (app/viewer/commands.py).

import {
  detectRenderer,
  FrameCap,
  frameInterval,
  hideViserChrome,
  isSoftwareRenderer,
  keepViserRetrying,
  LatestWins,
  SCALES,
  scaleText,
} from './viewer3d.js';
import { $ } from './dom.js';
import { ctx } from './state.js';

/** Bytes waiting in the stream's socket above which a cursor move waits for the next frame. */
const SEEK_BACKLOG = 16384;

export const viewer = {
  cap: new FrameCap(),
  software: false,
  renderer: null,
  mode: 'auto',
  busy: false,
  scale: 1, // deflection drawn = scale x the run's
  camera: 'perspective', // 'perspective' | 'top'
  frame: /** @type {HTMLIFrameElement | null} */ (null),
  cursor: /** @type {{t: number, idx: number} | null} */ (null), // the plots' cursor, last seen
  seeker: new LatestWins((t) => ctx.stream?.send({ type: 'seek', t }) ?? false, {
    ready: () => !!ctx.stream?.open && (ctx.stream.ws?.bufferedAmount ?? 0) < SEEK_BACKLOG,
  }),
};

/** The arm shows the run at time t [s] (the plots' cursor): latest wins, one send per frame. */
export function seekArm(t) {
  if (Number.isFinite(t)) viewer.seeker.push(t);
}

/** Send the scale and camera preset (after a change, and to a server that came back). */
export function sendView() {
  return ctx.stream?.send({ type: 'view', scale: viewer.scale, camera: viewer.camera }) ?? false;
}

/** The dashboard's stream is open again (maybe a restarted server): the 3D view follows. */
export function viewerReconnected() {
  viewer.seeker.reset();
  sendView();
  if (viewer.frame) keepViserRetrying(viewer.frame.contentWindow, true);
}

/** Say on the 3D view that it is frozen while the server is away (it reconnects by itself). */
export function markViewerOffline(offline) {
  const el = document.querySelector('[data-viewer-offline]');
  if (el instanceof HTMLElement) el.hidden = !offline;
}

/** The scale menu, the top-view toggle and the exaggeration badge. */
function installViewControls() {
  const sel = /** @type {HTMLSelectElement | null} */ (document.querySelector('[name="viewer_scale"]'));
  const badge = $('[data-viewer-scale-badge]');
  const top = $('[data-action="viewer-top"]');
  if (sel) {
    sel.innerHTML = SCALES.map((s) => `<option value="${s}">bend ×${s}${s === 1 ? ' (true)' : ''}</option>`).join('');
    sel.addEventListener('change', () => {
      viewer.scale = Number(sel.value);
      if (badge) {
        badge.textContent = scaleText(viewer.scale);
        badge.hidden = viewer.scale <= 1;
      }
      sendView();
    });
  }
  top?.addEventListener('click', () => {
    viewer.camera = viewer.camera === 'top' ? 'perspective' : 'top';
    top.setAttribute('aria-pressed', String(viewer.camera === 'top'));
    sendView();
  });
}

export function setBusy(b) {
  viewer.busy = b;
  updateCap();
}

export function updateCap() {
  viewer.cap.set(frameInterval(viewer.mode, { software: viewer.software, busy: viewer.busy }));
}

/** Point the 3D iframe at this tab's viser scene, with the frame-rate cap and the rate menu. */
export function mountViewer(frame, tabId) {
  viewer.frame = frame;
  installViewControls();
  viewer.renderer = detectRenderer();
  viewer.software = isSoftwareRenderer(viewer.renderer);
  frame.addEventListener('load', () => {
    viewer.cap.install(frame.contentWindow);
    hideViserChrome(frame.contentWindow);
    keepViserRetrying(frame.contentWindow);
  });
  $('[name="viewer_rate"]').addEventListener('change', (e) => {
    viewer.mode = /** @type {HTMLInputElement} */ (e.target).value;
    updateCap();
  });
  if (viewer.software) $('[name="viewer_rate"] option[value="auto"]').textContent = '3D: auto (capped)';
  updateCap();
  frame.src = `/viser/?tab=${encodeURIComponent(tabId)}`;
  // viser starts drawing before `load`: cap it as soon as its document exists
  const early = setInterval(() => {
    try {
      const w = frame.contentWindow;
      if (w && w.location.pathname.startsWith('/viser')) {
        viewer.cap.install(w);
        hideViserChrome(w);
        keepViserRetrying(w);
        clearInterval(early);
      }
    } catch {
      clearInterval(early);
    }
  }, 20);
  setTimeout(() => clearInterval(early), 10000);
}
