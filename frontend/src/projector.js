// Projector mode: large type and thick lines for the back of the room. One click (the
// Projector button) or ?projector=1; remembered by this browser. The look is CSS
// (projector.css, under html.projector); the plots' line widths are canvas state, scaled here.

import './projector.css';

const KEY = 'flexarm.projector';
export const LINE_SCALE = 2.2;

export function projectorWanted(search, storage) {
  const q = new URLSearchParams(search);
  if (q.has('projector')) return q.get('projector') !== '0';
  try {
    return storage?.getItem(KEY) === '1';
  } catch {
    return false;
  }
}

/**
 * Wire a toggle button; `onChange(on)` redraws what the CSS cannot reach (canvas plots).
 * @param {HTMLElement | null} button
 * @param {{onChange?: (on: boolean) => void, storage?: Storage}} [opts]
 * @returns {{set: (on: boolean) => void, get: () => boolean}}
 */
export function installProjector(button, { onChange = (_on) => {}, storage = window.localStorage } = {}) {
  let on = false;
  const set = (v) => {
    on = !!v;
    document.documentElement.classList.toggle('projector', on);
    if (button) {
      button.setAttribute('aria-pressed', String(on));
      button.title = on ? 'Back to normal type' : 'Large type and lines for a projector';
    }
    try {
      storage?.setItem(KEY, on ? '1' : '0');
    } catch {
      /* private mode: the URL still works */
    }
    onChange(on);
  };
  button?.addEventListener('click', () => set(!on));
  set(projectorWanted(window.location.search, storage));
  return { set, get: () => on };
}

/** Scale the line widths of uPlot instances (their series keep the base width once). */
export function scalePlotLines(uplots, on) {
  for (const u of uplots) {
    for (const s of u.series.slice(1)) {
      if (s._baseWidth === undefined) s._baseWidth = s.width ?? 1;
      s.width = on ? s._baseWidth * LINE_SCALE : s._baseWidth;
    }
    u.redraw(true, false);
  }
}
