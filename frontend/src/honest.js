// Warnings that keep the numbers honest: a response that never settles, a beam bent past the
// model's small-deflection range (the 3D view then draws it clamped).

import { fmtNum } from './format.js';
import { modelLimit } from './metrichelp.js';

/**
 * The extra warnings of a run's metrics: [{key, kind, text}] (kind 'warn' or 'bad'), empty
 * when the run settles and stays within the model.
 * @param {Record<string, any>} m
 */
export function honestWarnings(m, limit = modelLimit.rad) {
  const out = [];
  const range = limit == null ? 'the small-deflection range' : `the ${fmtNum(limit, 3)} rad small-deflection range`;
  const clamp = limit == null ? 'at the edge of that range' : `clamped at ${fmtNum(limit, 3)} rad`;
  if (!m || m.diverged) return out; // the diverged warning says it all
  if (m.model_valid === false && m.max_deflection != null) {
    out.push({
      key: 'model',
      kind: 'bad',
      text: `Outside the beam model: the beam bends by up to ${fmtNum(m.max_deflection, 3)} rad (|θm − θt|), past ${range} the one-mode model holds in. The numbers describe the linear model, not a real arm; the 3D view draws the beam ${clamp}.`,
    });
  }
  if (m.settle_after_move === null && m.final_error != null) {
    out.push({
      key: 'unsettled',
      kind: 'warn',
      text: `Does not settle: after the last move ends the tip never stays within 1 % of the move (residual vibration up to ${fmtNum(m.residual_vibration, 3)} rad).`,
    });
  }
  return out;
}

/** Show them in the warnings stack (elements [data-warning="model"|"unsettled"], made once). */
export function renderHonestWarnings(m, root = document) {
  const box = root.querySelector('.warnings');
  if (!box) return;
  const list = honestWarnings(m);
  for (const key of ['model', 'unsettled']) {
    let el = /** @type {HTMLElement | null} */ (box.querySelector(`[data-warning="${key}"]`));
    const w = list.find((x) => x.key === key);
    if (!el) {
      el = document.createElement('div');
      el.dataset.warning = key;
      el.hidden = true;
      box.appendChild(el);
    }
    el.className = `warning ${w ? w.kind : 'warn'}`;
    el.hidden = !w;
    el.textContent = w ? w.text : '';
  }
}
