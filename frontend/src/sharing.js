// Sharing and export: the state in the URL, the share link, CSV/JSON downloads.

import { applyPreset, syncControls } from './controlpanel.js';
import { ALL_PATHS } from './controls.js';
import { buildCsv, runFileStem } from './csv.js';
import { $ } from './dom.js';
import { run, scenario, state } from './state.js';
import { toast } from './status.js';
import { decodeState, encodeState, presetFromQuery } from './urlstate.js';

let urlTimer = null;

export function shareQuery() {
  const q = encodeState({ preset: state.preset, values: state.values, lockMass: state.lockMass }, state.base);
  return state.exercise ? `exercise=${encodeURIComponent(state.exercise)}${q ? `&${q}` : ''}` : q;
}

export function shareUrl() {
  const q = shareQuery();
  return `${location.origin}${location.pathname}${q ? `?${q}` : ''}`;
}

export function scheduleUrlUpdate() {
  // history.replaceState is rate-limited by browsers: write at most ~3 times a second
  if (urlTimer) return;
  urlTimer = setTimeout(() => {
    urlTimer = null;
    writeUrl();
  }, 300);
}

export function writeUrl() {
  const q = shareQuery();
  const url = `${location.pathname}${q ? `?${q}` : ''}`;
  if (url !== `${location.pathname}${location.search}`) history.replaceState(null, '', url);
}

export function restoreFromUrl() {
  const name = presetFromQuery(location.search);
  if (!(name && applyPreset(name))) applyPreset('paper');
  const dec = decodeState(location.search, state.base, ALL_PATHS);
  Object.assign(state.values, dec.values);
  state.lockMass = dec.lockMass;
  if (state.lockMass) state.values['controller.design_tip_mass'] = state.values['plant.tip_mass'];
  syncControls();
}

export function download(name, text, type) {
  const blob = new Blob([text], { type });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export function exportCsv() {
  const cur = run.current;
  if (!cur || cur.filled === 0) return;
  download(`${runFileStem(cur.scenario)}.csv`, buildCsv(cur), 'text/csv');
}

export function exportJson() {
  download(`${runFileStem(scenario())}.json`, `${JSON.stringify(scenario(), null, 2)}\n`, 'application/json');
}

export async function share() {
  writeUrl();
  const url = shareUrl();
  const btn = $('[data-action="share"]');
  btn.dataset.shareUrl = url;
  let copied = false;
  try {
    if (navigator.clipboard && window.isSecureContext) {
      await navigator.clipboard.writeText(url);
      copied = true;
    }
  } catch {
    copied = false;
  }
  toast(copied ? 'Link copied to the clipboard' : 'Copy this link:', copied ? null : url);
}
