// The first-visit guide: three lines over the plots, shown until dismissed (remembered in
// localStorage, per browser). A labelled region with one button; Escape inside it dismisses
// too. It never takes the focus: a keyboard user meets it in reading order.

export const GUIDE_KEY = 'flexarm.guide.dismissed';

export const GUIDE_LINES = [
  'Move a slider on the left: the arm runs again and the plots, the metrics and the 3D view follow.',
  'Pin as baseline to compare two designs (the chip lists what changed); Traces: envelope keeps noisy runs apart.',
  'Share link keeps the controls, the view, the baseline and the sweep; CSV and JSON save the run, Import loads one back.',
];

/** Whether the guide was dismissed in this browser (storage may be unavailable: then not). */
export function guideDismissed(storage) {
  try {
    return storage?.getItem(GUIDE_KEY) === '1';
  } catch {
    return false;
  }
}

/**
 * Show the guide in `host` (first child) unless it was dismissed.
 * @param {HTMLElement} host
 * @param {Storage | null} [storage]
 * @returns {HTMLElement | null} the guide, or null when not shown
 */
export function mountGuide(host, storage = window.localStorage) {
  if (!host || guideDismissed(storage)) return null;
  const box = document.createElement('section');
  box.className = 'guide';
  box.dataset.guide = '';
  box.setAttribute('role', 'region');
  box.setAttribute('aria-label', 'First-visit guide');
  const list = document.createElement('ol');
  for (const line of GUIDE_LINES) {
    const li = document.createElement('li');
    li.textContent = line;
    list.append(li);
  }
  const btn = document.createElement('button');
  btn.type = 'button';
  btn.dataset.action = 'dismiss-guide';
  btn.textContent = 'Got it';
  btn.title = 'Hide this guide (it stays hidden in this browser)';
  const dismiss = () => {
    try {
      storage?.setItem(GUIDE_KEY, '1');
    } catch {
      /* private mode: hidden for this visit only */
    }
    const hadFocus = box.contains(document.activeElement);
    box.remove();
    // keep the keyboard user where they were: on the next thing in reading order
    if (hadFocus) /** @type {HTMLElement | null} */ (host.querySelector('button, [tabindex="0"], input, select'))?.focus();
  };
  btn.addEventListener('click', dismiss);
  box.addEventListener('keydown', (ev) => {
    if (ev.key === 'Escape') {
      ev.preventDefault();
      dismiss();
    }
  });
  box.append(list, btn);
  host.prepend(box);
  return box;
}
