// The plots' time cursor drives the 3D arm: hovering a plot, or arrow keys on a focused plot,
// move uPlot's (synced) cursor; every cursor time goes to `onTime` (the arm's seek, latest wins).

/**
 * The sample index a key moves the cursor to (null: not a cursor key).
 * Arrows step 1 % of the samples (Shift: one sample), PageUp/PageDown 10 %, Home/End the ends.
 * @param {string} key
 * @param {number | null} idx current index (null: no cursor yet, start from the first sample)
 * @param {number} n samples
 * @param {{shift?: boolean}} [mods]
 */
export function cursorStep(key, idx, n, { shift = false } = {}) {
  if (n <= 0) return null;
  const step = shift ? 1 : Math.max(1, Math.round(n / 100));
  const big = Math.max(1, Math.round(n / 10));
  const cur = idx == null ? -1 : idx;
  let next;
  switch (key) {
    case 'ArrowRight':
    case 'ArrowUp':
      next = idx == null ? 0 : cur + step;
      break;
    case 'ArrowLeft':
    case 'ArrowDown':
      next = idx == null ? 0 : cur - step;
      break;
    case 'PageUp':
      next = cur + big;
      break;
    case 'PageDown':
      next = cur - big;
      break;
    case 'Home':
      next = 0;
      break;
    case 'End':
      next = n - 1;
      break;
    default:
      return null;
  }
  return Math.min(n - 1, Math.max(0, next));
}

/** The time [s] under a uPlot cursor (null when it is off the plot or there is no data). */
export function cursorTime(u) {
  const idx = u.cursor?.idx;
  const t = u.data?.[0];
  if (idx == null || !t || idx < 0 || idx >= t.length) return null;
  const v = t[idx];
  return Number.isFinite(v) ? v : null;
}

/**
 * Wire every plot of a TimePlots: cursor moves (mouse or keys) call onTime(t, idx); each plot
 * card is one tab stop whose arrow keys move the cursor, with the values announced politely.
 * @param {import('./plots.js').TimePlots} plots
 * @param {{onTime: (t: number, idx: number) => void, describe?: (t: number, idx: number) => string}} opts
 */
export function installPlotCursor(plots, { onTime, describe }) {
  const state = { t: /** @type {number | null} */ (null), idx: /** @type {number | null} */ (null) };
  const live = document.createElement('p');
  live.className = 'sr-only';
  live.setAttribute('aria-live', 'polite');
  live.dataset.cursorLive = '';
  plots.root.appendChild(live);
  for (const p of plots.plots) {
    const u = p.u;
    u.hooks.setCursor = [
      ...(u.hooks.setCursor ?? []),
      () => {
        const t = cursorTime(u);
        if (t == null || t === state.t) return; // the synced plots report the same time
        state.t = t;
        state.idx = u.cursor.idx ?? null;
        onTime(t, state.idx ?? 0);
      },
    ];
    p.card.tabIndex = 0;
    p.card.setAttribute('aria-roledescription', 'plot');
    p.card.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight Home End PageUp PageDown');
    p.card.title = 'Arrow keys move the time cursor (and the 3D arm); Shift+arrow one sample';
    p.card.addEventListener('keydown', (ev) => {
      const t = u.data?.[0];
      if (!t || !t.length) return;
      const next = cursorStep(ev.key, state.idx, t.length, { shift: ev.shiftKey });
      if (next == null) return;
      ev.preventDefault();
      setCursorIndex(u, next);
      if (describe) live.textContent = describe(t[next], next);
    });
  }
  return state;
}

/** Put the cursor of a uPlot (and, through cursor.sync, of the others) on sample idx. */
export function setCursorIndex(u, idx) {
  const t = u.data[0][idx];
  const left = u.valToPos(t, 'x');
  const top = Math.max(0, (u.over.clientHeight || u.bbox.height / devicePixelRatio) / 2);
  u.setCursor({ left, top }, true, true); // fire the hooks and publish to the synced plots
}
