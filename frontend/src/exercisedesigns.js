// Named designs kept in this browser (save / list / load / delete) and JSON import of an
// exported run or scenario (what the JSON button downloads).

import { $ } from './dom.js';
import { applyScenario, lab } from './exercise.js';
import { deleteDesign, listDesigns, saveDesign, scenarioFromImport } from './exercisestore.js';
import { run, scenario, state } from './state.js';
import { toast } from './status.js';
import { fmtNum } from './format.js';

const MAX_IMPORT_BYTES = 1 << 20;

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function renderList() {
  const ul = $('[data-designs]');
  const designs = listDesigns(window.localStorage);
  ul.replaceChildren(
    ...(designs.length
      ? designs.map((d) => {
          const li = el('li', 'design');
          li.dataset.design = d.name;
          const c = d.scenario?.controller ?? {};
          const label = el('span', 'design-name', d.name);
          label.title = `${d.exercise ? `exercise ${d.exercise} · ` : ''}saved ${new Date(d.savedAt).toLocaleString()}`;
          const info = el('span', 'muted', ` a = ${fmtNum(c.outer_pole)}, p = ${fmtNum(c.inner_pole)}`);
          const load = el('button', 'small', 'Load');
          load.type = 'button';
          load.dataset.action = 'load-design';
          load.addEventListener('click', () => {
            applyScenario(d.scenario, { exercise: d.exercise });
            toast(`Loaded “${d.name}”`);
          });
          const del = el('button', 'small', 'Delete');
          del.type = 'button';
          del.dataset.action = 'delete-design';
          del.addEventListener('click', () => {
            deleteDesign(window.localStorage, d.name);
            renderList();
          });
          li.append(label, info, load, del);
          return li;
        })
      : [el('li', 'muted', 'no saved designs')]),
  );
}

function save() {
  const input = $('[name="design_name"]');
  const res = saveDesign(window.localStorage, input.value, scenario(), { exercise: state.exercise ?? null });
  if (!res.ok) {
    toast(res.error);
    return;
  }
  input.value = '';
  renderList();
  toast('Design saved in this browser');
}

async function importFile(file) {
  if (!file) return;
  if (file.size > MAX_IMPORT_BYTES) {
    toast(`Import: the file is larger than ${MAX_IMPORT_BYTES >> 10} KiB`);
    return;
  }
  const res = scenarioFromImport(await file.text());
  if (res.error) {
    toast(`Import: ${res.error}`);
    return;
  }
  applyScenario(res.scenario, { exercise: res.exercise });
  toast(lab.current ? `Imported ${file.name} (only the exercise's free fields)` : `Imported ${file.name}`);
}

/** The "My designs" section of the sidebar (after the exercise panel). */
export function initDesigns() {
  const sec = el('section', 'group designs-panel');
  sec.innerHTML = `
    <h2>My designs</h2>
    <div class="designs-row">
      <input type="text" name="design_name" maxlength="60" placeholder="name this design" aria-label="Design name" />
      <button type="button" data-action="save-design">Save</button>
      <label class="button-like" title="Load a scenario or an exported run (JSON)">Import JSON<input type="file" name="import_json" accept="application/json,.json" hidden /></label>
    </div>
    <ul class="designs" data-designs></ul>`;
  const panel = $('[data-exercise-panel]');
  if (panel) panel.after(sec);
  else $('.sidebar').prepend(sec);
  $('[data-action="save-design"]').addEventListener('click', save);
  $('[name="design_name"]').addEventListener('keydown', (e) => {
    if (e.key === 'Enter') save();
  });
  const file = /** @type {HTMLInputElement} */ ($('[name="import_json"]'));
  file.addEventListener('change', () => {
    importFile(file.files?.[0]);
    file.value = '';
  });
  renderList();
  return { run };
}
