// What the browser keeps for a lab (localStorage): the student's name and key, and the named
// designs saved for later. Every value is bounded; a full or disabled storage loses nothing
// else (the page keeps working, the save reports failure).

const NAME_KEY = 'flexarm.student';
const SKEY_KEY = 'flexarm.studentKey';
const DESIGNS_KEY = 'flexarm.designs';
export const MAX_NAME = 80;
export const MAX_DESIGNS = 50;
export const MAX_DESIGN_NAME = 60;

function read(storage, key) {
  try {
    return storage?.getItem(key) ?? null;
  } catch {
    return null;
  }
}
function write(storage, key, value) {
  try {
    storage?.setItem(key, value);
    return true;
  } catch {
    return false;
  }
}

export function loadStudent(storage) {
  return { name: read(storage, NAME_KEY) ?? '', key: read(storage, SKEY_KEY) ?? null };
}

/** Trim and check a name as the server does; returns {name} or {error}. */
export function checkName(raw) {
  const name = String(raw ?? '').normalize('NFC').trim();
  if (!name) return { error: 'enter your name first' };
  if (name.length > MAX_NAME) return { error: `at most ${MAX_NAME} characters` };
  // eslint-disable-next-line no-control-regex
  if (/[\u0000-\u001f\u007f-\u009f\u2028\u2029]/.test(name)) return { error: 'no control characters' };
  return { name };
}

export function saveStudentName(storage, name) {
  return write(storage, NAME_KEY, name);
}
export function saveStudentKey(storage, key) {
  return typeof key === 'string' && /^[A-Za-z0-9_-]{16,128}$/.test(key) ? write(storage, SKEY_KEY, key) : false;
}

/** Saved designs, newest first: [{name, savedAt, exercise, scenario}]. */
export function listDesigns(storage) {
  const raw = read(storage, DESIGNS_KEY);
  if (!raw) return [];
  try {
    const list = JSON.parse(raw);
    return Array.isArray(list) ? list.filter((d) => d && typeof d.name === 'string' && d.scenario && typeof d.scenario === 'object') : [];
  } catch {
    return [];
  }
}

/** Save (or replace, by name) a design; returns {ok, designs} or {ok: false, error}. */
export function saveDesign(storage, name, scenario, { exercise = null, now = Date.now() } = {}) {
  const n = String(name ?? '').trim().slice(0, MAX_DESIGN_NAME);
  if (!n) return { ok: false, error: 'give the design a name' };
  const rest = listDesigns(storage).filter((d) => d.name !== n);
  const designs = [{ name: n, savedAt: new Date(now).toISOString(), exercise, scenario }, ...rest].slice(0, MAX_DESIGNS);
  return write(storage, DESIGNS_KEY, JSON.stringify(designs)) ? { ok: true, designs } : { ok: false, error: 'the browser refused to store it (storage full or disabled)' };
}

export function deleteDesign(storage, name) {
  const designs = listDesigns(storage).filter((d) => d.name !== name);
  write(storage, DESIGNS_KEY, JSON.stringify(designs));
  return designs;
}

/**
 * A scenario out of an imported JSON file: a bare scenario (what the JSON button downloads) or an
 * exported run/design ({scenario: {...}, ...}). Returns {scenario, exercise} or {error}.
 */
export function scenarioFromImport(text) {
  let data;
  try {
    data = JSON.parse(text);
  } catch (e) {
    return { error: `not JSON (${e.message})` };
  }
  if (!data || typeof data !== 'object' || Array.isArray(data)) return { error: 'expected a JSON object (a scenario)' };
  const sc = data.scenario && typeof data.scenario === 'object' ? data.scenario : data;
  const known = ['controller', 'plant', 'sensors', 'reference', 'duration', 'sample_time'];
  if (!Object.keys(sc).some((k) => known.includes(k))) return { error: `no scenario fields (${known.join(', ')})` };
  const unknown = Object.keys(sc).filter((k) => !known.includes(k));
  if (unknown.length) return { error: `unknown field ${unknown[0]}` };
  return { scenario: sc, exercise: typeof data.exercise === 'string' ? data.exercise : null };
}
