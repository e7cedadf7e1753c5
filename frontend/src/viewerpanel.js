// The embedded 3D view: its frame-rate cap (busy / software renderer) and the iframe.

import { detectRenderer, FrameCap, frameInterval, hideViserChrome, isSoftwareRenderer } from './viewer3d.js';
import { $ } from './dom.js';

export const viewer = { cap: new FrameCap(), software: false, renderer: null, mode: 'auto', busy: false };

export function setBusy(b) {
  viewer.busy = b;
  updateCap();
}

export function updateCap() {
  viewer.cap.set(frameInterval(viewer.mode, { software: viewer.software, busy: viewer.busy }));
}

/** Point the 3D iframe at this tab's viser scene, with the frame-rate cap and the rate menu. */
export function mountViewer(frame, tabId) {
  viewer.renderer = detectRenderer();
  viewer.software = isSoftwareRenderer(viewer.renderer);
  frame.addEventListener('load', () => {
    viewer.cap.install(frame.contentWindow);
    hideViserChrome(frame.contentWindow);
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
        clearInterval(early);
      }
    } catch {
      clearInterval(early);
    }
  }, 20);
  setTimeout(() => clearInterval(early), 10000);
}
