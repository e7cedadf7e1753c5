// The live marks on screen (DOM): a text banner on every time plot and a note on the metrics
// when what they show is not the controls' run (offline, stale), greyed through a class.
// What the marks say is decided in livestate.js (pure).

/**
 * @param {import('./plots.js').TimePlots} plots
 * @param {{mark: 'offline' | 'stale' | null, text: string}} m
 */
export function markPlots(plots, m) {
  for (const p of plots.plots) {
    let el = /** @type {HTMLElement | null} */ (p.card.querySelector('[data-plot-mark]'));
    if (!el) {
      el = document.createElement('p');
      el.className = 'plot-mark';
      el.dataset.plotMark = '';
      p.card.querySelector('.plot-body')?.prepend(el);
      p.card.dataset.label = p.card.getAttribute('aria-label') ?? '';
    }
    el.hidden = !m.mark;
    el.textContent = m.text;
    el.dataset.mark = m.mark ?? '';
    p.card.classList.toggle('marked-offline', m.mark === 'offline');
    p.card.classList.toggle('marked-stale', m.mark === 'stale');
    // the card is an image to assistive technology: its name carries the mark too
    const base = p.card.dataset.label ?? '';
    p.card.setAttribute('aria-label', m.mark ? `${base} (${m.text})` : base);
  }
}

/** The metrics card's note (text) and greyed numbers for a mark. */
export function markMetrics(root, note, mark) {
  if (!root) return;
  let el = /** @type {HTMLElement | null} */ (root.querySelector('[data-metrics-note]'));
  if (!el) {
    el = document.createElement('p');
    el.className = 'metrics-note';
    el.dataset.metricsNote = '';
    root.querySelector('header')?.after(el);
  }
  el.hidden = !note;
  el.textContent = note;
  root.classList.toggle('marked-offline', mark === 'offline');
  root.classList.toggle('marked-stale', mark === 'stale');
}
