// Live states that never lie (pure): what the status line says, and how the plots, the metrics
// and a sweep are marked, from what is true (the connection, the runs asked and received).

/**
 * Connection as the status line shows it. The stream reports 'connecting' (each attempt),
 * 'open' and 'closed'; a first failure is "reconnecting", several in a row are "offline".
 * @param {'connecting' | 'open' | 'closed'} conn
 * @param {number} failures closes since the stream was last open (0 while open)
 * @returns {'connecting' | 'connected' | 'reconnecting' | 'offline'}
 */
export function connState(conn, failures, { everOpen = true } = {}) {
  if (conn === 'open') return 'connected';
  if (!everOpen && failures === 0) return 'connecting';
  return failures >= OFFLINE_AFTER ? 'offline' : 'reconnecting';
}

/** Failed attempts in a row after which the server counts as offline (not a blip). */
export const OFFLINE_AFTER = 3;

/**
 * The status line: its kind (the dot's colour, always with the text beside it) and its text.
 * The run's note shows only while connected: offline, nothing is "running" or "done".
 * @param {'connecting' | 'connected' | 'reconnecting' | 'offline'} conn
 * @param {{kind: 'idle' | 'running' | 'ok' | 'error', text: string} | null} runNote
 * @returns {{kind: string, text: string}}
 */
export function statusView(conn, runNote) {
  switch (conn) {
    case 'connecting':
      return { kind: 'connecting', text: 'connecting…' };
    case 'reconnecting':
      return { kind: 'reconnecting', text: 'reconnecting…' };
    case 'offline':
      return { kind: 'offline', text: 'offline, retrying…' };
    default:
      if (!runNote || runNote.kind === 'idle') return { kind: 'ok', text: 'connected' };
      if (runNote.kind === 'running') return { kind: 'running', text: `running · ${runNote.text}` };
      if (runNote.kind === 'error') return { kind: 'error', text: `connected · ${runNote.text}` };
      return { kind: 'ok', text: `connected · ${runNote.text}` };
  }
}

/** A scenario's key for "is this the same run?" (key order as built: buildScenario is stable). */
export function scenarioKey(sc) {
  return sc == null ? '' : JSON.stringify(sc);
}

/**
 * How the plots and metrics are marked.
 * @param {{online: boolean, shownKey: string, controlsKey: string, failed: string | null,
 *   inFlight: boolean, hasRun: boolean}} s
 *   shownKey: the scenario of the run on the plots; controlsKey: the controls' scenario;
 *   failed: the reason the latest run was rejected (null if not); inFlight: a run asked, its
 *   frames not yet started
 * @returns {{mark: 'offline' | 'stale' | null, text: string}}
 */
export function plotMark(s) {
  if (!s.hasRun) return { mark: s.online ? null : 'offline', text: s.online ? '' : 'Offline: no run received yet' };
  if (!s.online) {
    const same = s.shownKey === s.controlsKey;
    return {
      mark: 'offline',
      text: same ? 'Offline: the last run received, the server is not reachable' : 'Offline: the last run received, before your latest changes',
    };
  }
  if (s.shownKey !== s.controlsKey) {
    if (s.failed) return { mark: 'stale', text: `Stale: the controls' run was rejected (${s.failed}); showing the previous run` };
    return { mark: 'stale', text: s.inFlight ? "Stale: the controls' run is on its way; showing the previous run" : "Stale: not the controls' run" };
  }
  return { mark: null, text: '' };
}

/** What the metrics card says beside a mark (the numbers are of the run on the plots). */
export function metricsNote(mark) {
  if (mark.mark === 'offline') return 'Offline: these numbers are of the last run received.';
  if (mark.mark === 'stale') return "Stale: these numbers are of the previous run, not the controls'.";
  return '';
}

/**
 * A sweep's key: its base scenario without the swept field (the sweep sets it per run), so
 * changing only the swept value leaves the sweep current.
 */
export function sweepKey(base, sweptPath = 'plant.tip_mass') {
  if (!base) return '';
  const c = JSON.parse(JSON.stringify(base));
  const parts = sweptPath.split('.');
  let o = c;
  for (let i = 0; i < parts.length - 1 && o; i++) o = o[parts[i]];
  if (o && typeof o === 'object') delete o[parts[parts.length - 1]];
  return JSON.stringify(c);
}

/**
 * The fields (dotted paths) whose values differ between two scenarios, for "what changed".
 * @returns {string[]}
 */
export function changedPaths(a, b, prefix = '') {
  const out = [];
  const keys = new Set([...Object.keys(a ?? {}), ...Object.keys(b ?? {})]);
  for (const k of keys) {
    const va = a?.[k];
    const vb = b?.[k];
    const path = prefix ? `${prefix}.${k}` : k;
    const objA = va !== null && typeof va === 'object' && !Array.isArray(va);
    const objB = vb !== null && typeof vb === 'object' && !Array.isArray(vb);
    if (objA && objB) out.push(...changedPaths(va, vb, path));
    else if (JSON.stringify(va) !== JSON.stringify(vb)) out.push(path);
  }
  return out;
}
