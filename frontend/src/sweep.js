// Robustness sweep helpers (pure).

/** Evenly spaced sweep values, rounded to 6 significant digits. */
export function linspace(a, b, n) {
  n = Math.max(1, Math.floor(n));
  if (n === 1) return [a];
  return Array.from({ length: n }, (_, i) => Number((a + ((b - a) * i) / (n - 1)).toPrecision(6)));
}

/** Sweep results sorted by the swept value, as uPlot columns: x, metric (stable), metric (unstable). */
export function sweepColumns(results, path, metric) {
  const rows = (results ?? []).map((r) => ({ x: r.params?.[path], m: r.metrics ?? {} })).filter((r) => Number.isFinite(r.x));
  rows.sort((a, b) => a.x - b.x);
  const xs = rows.map((r) => r.x);
  const val = (r) => {
    const v = r.m[metric];
    return typeof v === 'number' && Number.isFinite(v) ? v : null;
  };
  return {
    x: xs,
    stable: rows.map((r) => (r.m.stable !== false ? val(r) : null)),
    unstable: rows.map((r) => (r.m.stable === false ? val(r) : null)),
    line: rows.map(val),
    nStable: rows.filter((r) => r.m.stable !== false).length,
    rows,
  };
}

/** HTTP statuses that mean "the server is busy, ask again shortly". */
const BUSY = new Set([429, 502, 503, 504]);

/**
 * Start a sweep job, retrying while the server is busy, with a visible state.
 *
 * A class opening the Analysis view together can meet a full job queue (429) or a restarting
 * server (503, or no answer); the page then says so and asks again after a growing, jittered
 * delay (so thirty tabs do not retry in lockstep) instead of failing. Other errors (a 4xx
 * naming a field) are thrown at once.
 *
 * @param {(body: any) => Promise<{id: string, total: number}>} post  the POST /api/v1/batch call
 * @param {any} body
 * @param {{onState?: (s: {state: 'submitting' | 'retrying' | 'queued', attempt: number, waitMs?: number, detail?: string}) => void,
 *          sleep?: (ms: number) => Promise<void>, random?: () => number, isCancelled?: () => boolean,
 *          maxAttempts?: number, baseMs?: number, capMs?: number}} [opts]
 * @returns {Promise<{id: string, total: number} | null>} the job, or null if cancelled meanwhile
 */
export async function submitSweep(post, body, opts = {}) {
  const {
    onState = () => {},
    sleep = (ms) => new Promise((res) => setTimeout(res, ms)),
    random = Math.random,
    isCancelled = () => false,
    maxAttempts = 30,
    baseMs = 500,
    capMs = 8000,
  } = opts;
  for (let attempt = 1; ; attempt++) {
    if (isCancelled()) return null;
    onState({ state: 'submitting', attempt });
    try {
      const job = await post(body);
      onState({ state: 'queued', attempt });
      return job;
    } catch (e) {
      const status = e && typeof e === 'object' && 'status' in e ? e.status : 0;
      const busy = BUSY.has(status) || e instanceof TypeError; // TypeError: fetch got no answer
      if (!busy || attempt >= maxAttempts) throw e;
      const waitMs = Math.round(Math.min(capMs, baseMs * 2 ** (attempt - 1)) * (0.5 + random()));
      onState({ state: 'retrying', attempt, waitMs, detail: e && e.message ? String(e.message) : `HTTP ${status}` });
      await sleep(waitMs);
    }
  }
}

/** The sweep's status line for a submit state or a polled job status. */
export function sweepStateText(s) {
  if (s.state === 'submitting') return s.attempt > 1 ? `asking again (try ${s.attempt})…` : 'starting…';
  if (s.state === 'retrying') return `server busy, retrying in ${(s.waitMs / 1000).toFixed(1)} s (try ${s.attempt})`;
  if (s.state === 'queued') return 'queued…';
  return '';
}

/**
 * The current sweep and a kept one on one x axis (uPlot needs one): the union of their swept
 * values, each sweep's columns null where it has no run.
 * @param {{x: number[], line: (number|null)[], stable: (number|null)[], unstable: (number|null)[]}} cur
 * @param {{x: number[], line: (number|null)[]} | null} kept
 */
export function mergeSweeps(cur, kept) {
  if (!kept || !kept.x.length) return { x: cur.x, line: cur.line, stable: cur.stable, unstable: cur.unstable, kept: cur.x.map(() => null) };
  const xs = Array.from(new Set([...cur.x, ...kept.x])).sort((a, b) => a - b);
  const at = (c, col) => {
    const m = new Map(c.x.map((x, i) => [x, col[i]]));
    return xs.map((x) => (m.has(x) ? m.get(x) : null));
  };
  return { x: xs, line: at(cur, cur.line), stable: at(cur, cur.stable), unstable: at(cur, cur.unstable), kept: at(kept, kept.line) };
}
