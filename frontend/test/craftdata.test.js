import { describe, it, expect } from 'vitest';
import { buildCsv, fmtCell, headerRow, SIGNAL_UNITS } from '../src/csv.js';
import { RunBuffer, SIGNALS } from '../src/runbuffer.js';
import { applyChanges, diffLeaves, fmtChange } from '../src/scenariodiff.js';
import { metricsDiffer, parseRunFile, runDocument, RunFileError } from '../src/importrun.js';
import { envelope, movingMean, windowSamples } from '../src/compare.js';
import { decodeExtras, encodeExtras } from '../src/urlstate.js';
import { DEFAULT_SCENARIO, clone } from '../src/scenario.js';

function runOf(n, dt, f) {
  const b = new RunBuffer(n, dt, { scenario: clone(DEFAULT_SCENARIO) });
  const c = { offset: 0 };
  for (const [j, s] of SIGNALS.entries()) c[s] = Array.from({ length: n }, (_, i) => (s === 't' ? i * dt : f(i, j)));
  b.append(c);
  b.metrics = { rms_error: 0.0123456789012, stable: true, settling_time: null };
  return b;
}

/** The CSV as a reader sees it: metadata, header, rows of numbers (NaN for empty cells). */
function parseCsv(text) {
  const lines = text.trimEnd().split('\n');
  const meta = lines.filter((l) => l.startsWith('#'));
  const rest = lines.filter((l) => !l.startsWith('#'));
  return { meta, header: rest[0].split(','), rows: rest.slice(1).map((r) => r.split(',').map((v) => (v === '' ? NaN : Number(v)))) };
}

describe('CSV: units, metadata, 9 significant digits', () => {
  it('formats numbers at 9 significant digits, shortest form', () => {
    expect(fmtCell(0.1 + 0.2)).toBe('0.3');
    expect(fmtCell(1 / 3)).toBe('0.333333333');
    expect(fmtCell(-2 / 3)).toBe('-0.666666667');
    expect(fmtCell(123456789.6)).toBe('123456790');
    expect(fmtCell(1.23456789123e-7)).toBe('1.23456789e-7');
    expect(fmtCell(0.004)).toBe('0.004');
    expect(fmtCell(-0)).toBe('0');
    expect(fmtCell(NaN)).toBe('');
    expect(fmtCell(Infinity)).toBe('');
  });

  it('every cell equals the run to 9 significant digits and no more digits are written', () => {
    const b = runOf(200, 0.002, (i, j) => Math.sin(i * 0.37 + j) * 10 ** (j - 4) + (j === 3 ? 1e-9 * i : 0));
    const { rows } = parseCsv(buildCsv(b, { version: '0.1.0', date: '2026-12-15T12:00:00.000Z' }));
    expect(rows).toHaveLength(200);
    for (let i = 0; i < 200; i++) {
      SIGNALS.forEach((s, c) => {
        const want = b.data[s][i];
        const got = rows[i][c];
        expect(Math.abs(got - want)).toBeLessThanOrEqual(5e-9 * Math.abs(want) + 1e-300);
        const digits = String(got).replace(/e.*$/, '').replace(/[-.]/g, '').replace(/^0+/, '');
        expect(digits.length).toBeLessThanOrEqual(9);
      });
    }
    // the time column is exact on its grid
    expect(rows[199][0]).toBe(0.398);
  });

  it('has the metadata header and a unit on every column', () => {
    const b = runOf(3, 0.5, (i) => i);
    const text = buildCsv(b, { version: '0.1.0', date: '2026-12-15T12:00:00.000Z' });
    const { meta, header } = parseCsv(text);
    expect(meta[0]).toBe('# flexarm version 0.1.0');
    expect(JSON.parse(meta[1].replace(/^# scenario /, ''))).toEqual(DEFAULT_SCENARIO);
    expect(meta[2]).toBe('# date 2026-12-15T12:00:00.000Z');
    expect(JSON.parse(meta[3].replace(/^# metrics /, ''))).toEqual(b.metrics);
    expect(header).toEqual(SIGNALS.map((s) => `${s} [${SIGNAL_UNITS[s]}]`));
    expect(headerRow()).toContain('u [V],gamma [N m]');
    expect(text.split('\n').every((l) => l.startsWith('#') || !l.includes('\r'))).toBe(true);
  });

  it('leaves non-finite cells empty', () => {
    const b = new RunBuffer(1, 1);
    b.append({ offset: 0, t: [0], theta_t: [0.1 + 0.2], u: [null] });
    const row = parseCsv(buildCsv(b)).rows[0];
    expect(row[2]).toBe(0.3);
    expect(Number.isNaN(row[7])).toBe(true);
  });
});

describe('scenario diff (the baseline chip)', () => {
  it('lists every changed leaf with old and new values', () => {
    const a = clone(DEFAULT_SCENARIO);
    const b = clone(DEFAULT_SCENARIO);
    b.controller.outer_pole = 15;
    b.plant.tip_mass = 0.061;
    b.controller.discretization = 'zoh';
    b.reference.moves[0].to = 0.5;
    b.sensors.torque_noise = 0.003;
    const d = diffLeaves(a, b);
    expect(d).toEqual([
      { path: 'controller.outer_pole', old: 12, new: 15 },
      { path: 'controller.discretization', old: 'tustin', new: 'zoh' },
      { path: 'plant.tip_mass', old: 0.03, new: 0.061 },
      { path: 'sensors.torque_noise', old: 0, new: 0.003 },
      { path: 'reference.moves.0.to', old: 1, new: 0.5 },
    ]);
    const units = { 'controller.outer_pole': 'rad/s', 'plant.tip_mass': 'kg', 'reference.moves.to': 'rad' };
    const unitOf = (p) => units[p.replace(/\.\d+\./, '.')];
    expect(d.map((c) => fmtChange(c, unitOf))).toEqual([
      'controller.outer_pole: 12 → 15 rad/s',
      'controller.discretization: tustin → zoh',
      'plant.tip_mass: 0.03 → 0.061 kg',
      'sensors.torque_noise: 0 → 0.003',
      'reference.moves.0.to: 1 → 0.5 rad',
    ]);
    expect(diffLeaves(a, clone(a))).toEqual([]);
    // float noise below 1e-12 relative is no change
    b.plant.tip_mass = 0.03 * (1 + 1e-14);
    expect(diffLeaves(a.plant, { ...a.plant, tip_mass: b.plant.tip_mass })).toEqual([]);
  });

  it('treats a list of another length as one leaf, and fields on one side only', () => {
    const a = clone(DEFAULT_SCENARIO);
    const b = clone(DEFAULT_SCENARIO);
    b.disturbances = [{ kind: 'tip_torque', start: 1, stop: null, value: 0.01 }];
    b.controller.computation_delay = 1;
    const d = diffLeaves(a, b);
    expect(d).toEqual([
      { path: 'controller.computation_delay', old: undefined, new: 1 },
      { path: 'disturbances', old: [], new: b.disturbances },
    ]);
    expect(fmtChange(d[0])).toBe('controller.computation_delay: (none) → 1');
    // applying the changes rebuilds b from a
    expect(applyChanges(a, d)).toEqual(b);
    expect(applyChanges(b, diffLeaves(b, a))).toEqual(a);
  });
});

describe('run files: export and import', () => {
  const b = runOf(5, 0.002, (i, j) => i + j / 10);
  const doc = runDocument(b, { version: '0.1.0', date: 'x', preset: 'paper' });

  it('an exported run parses back to its scenario, metrics and signals', () => {
    const p = parseRunFile(JSON.stringify(doc), 'run.json');
    expect(p.kind).toBe('run');
    expect(p.scenario).toEqual(DEFAULT_SCENARIO);
    expect(p.metrics).toEqual(b.metrics);
    expect(p.preset).toBe('paper');
    expect(p.signals.u).toEqual([0.7, 1.7, 2.7, 3.7, 4.7]);
  });

  it('accepts a bare scenario', () => {
    const p = parseRunFile(JSON.stringify({ plant: { tip_mass: 0.05 } }), 's.json');
    expect(p.kind).toBe('scenario');
    expect(p.scenario.plant.tip_mass).toBe(0.05);
  });

  it('names the problem of a bad file', () => {
    const bad = (text) => {
      try {
        parseRunFile(text, 'bad.json');
      } catch (e) {
        expect(e).toBeInstanceOf(RunFileError);
        return e.message;
      }
      throw new Error('accepted');
    };
    expect(bad('')).toBe('bad.json is empty');
    expect(bad('{"format": "flexarm-run",')).toMatch(/^bad\.json is not JSON: /);
    expect(bad('[1, 2]')).toBe('bad.json: expected a JSON object (a flexarm run or scenario), got an array');
    expect(bad('{"hello": 1}')).toMatch(/neither a flexarm run .* unknown field "hello"/);
    expect(bad(JSON.stringify({ ...doc, format: 'other' }))).toBe('bad.json: format is "other", expected "flexarm-run"');
    expect(bad(JSON.stringify({ ...doc, format_version: 9 }))).toMatch(/format_version 9 is not one this page reads/);
    expect(bad(JSON.stringify({ ...doc, scenario: 3 }))).toBe('bad.json: scenario must be an object, got a number');
    expect(bad(JSON.stringify({ ...doc, scenario: { plant: {}, colour: 'red' } }))).toBe('bad.json: scenario.colour: unknown field');
    expect(bad(JSON.stringify({ ...doc, metrics: [1] }))).toBe('bad.json: metrics must be an object, got an array');
    expect(bad(JSON.stringify({ ...doc, signals: { ...doc.signals, u: [1, 2] } }))).toBe('bad.json: signals.u has 2 samples, signals.t 5');
    expect(bad(JSON.stringify({ ...doc, signals: { ...doc.signals, u: [1, 2, 'x', 4, 5] } }))).toBe('bad.json: signals.u[2] is a string, expected a number or null');
  });

  it('compares metrics to 1e-9 relative', () => {
    expect(metricsDiffer({ a: 1, b: true, c: null }, { a: 1 + 1e-12, b: true, c: null })).toEqual([]);
    expect(metricsDiffer({ a: 1, b: true, c: null, d: 0 }, { a: 1.001, b: false, c: 0.2, d: 0 })).toEqual(['a', 'b', 'c']);
  });
});

describe('envelope decimation', () => {
  function bruteForce(xs, ys, x0, x1, cols) {
    const lo = new Array(cols).fill(NaN);
    const hi = new Array(cols).fill(NaN);
    for (let c = 0; c < cols; c++) {
      const a = x0 + ((x1 - x0) * c) / cols;
      const b = x0 + ((x1 - x0) * (c + 1)) / cols;
      for (let i = 0; i < xs.length; i++) {
        const v = ys[i];
        if (v == null || !Number.isFinite(v)) continue;
        const col = xs[i] === x1 ? cols - 1 : Math.floor(((xs[i] - x0) / (x1 - x0)) * cols);
        if (col !== c || xs[i] < x0 || xs[i] > x1) continue;
        expect(xs[i]).toBeGreaterThanOrEqual(a - 1e-9);
        expect(xs[i]).toBeLessThanOrEqual(b + 1e-9);
        lo[c] = Number.isNaN(lo[c]) ? v : Math.min(lo[c], v);
        hi[c] = Number.isNaN(hi[c]) ? v : Math.max(hi[c], v);
      }
    }
    return { lo, hi };
  }

  it('equals the brute-force min/max per column (noise, gaps, zoomed, more columns than samples)', () => {
    let seed = 7;
    const rnd = () => ((seed = (seed * 16807) % 2147483647) / 2147483647) - 0.5;
    const n = 1501;
    const xs = Float64Array.from({ length: n }, (_, i) => i * 0.002);
    const ys = Array.from({ length: n }, (_, i) => (i % 97 === 5 ? null : Math.sin(i / 50) + rnd()));
    for (const [x0, x1, cols] of [[0, 3, 600], [0, 3, 37], [0.7, 1.3, 411], [1.0, 1.01, 20], [-1, 4, 100], [2.999, 3, 3]]) {
      const got = envelope(xs, ys, x0, x1, cols);
      const want = bruteForce(xs, ys, x0, x1, cols);
      expect(Array.from(got.lo)).toEqual(want.lo);
      expect(Array.from(got.hi)).toEqual(want.hi);
    }
    expect(Array.from(envelope(xs, ys, 1, 1, 4).lo).every(Number.isNaN)).toBe(true);
  });

  it('two noisy traces with different means stay two bands: their mean lines separate them', () => {
    let seed = 3;
    const rnd = () => ((seed = (seed * 16807) % 2147483647) / 2147483647) - 0.5;
    const n = 1500;
    const a = Array.from({ length: n }, () => 0.3 + 2 * rnd());
    const b = Array.from({ length: n }, () => -0.3 + 2 * rnd());
    const w = windowSamples(0.002);
    expect(w).toBe(11);
    const ma = movingMean(a, w);
    const mb = movingMean(b, w);
    // raw: the bands overlap almost entirely (±1 around ±0.3) ...
    // ... the means do not: every smoothed sample of a sits above the overall mean of b
    let above = 0;
    for (let i = 0; i < n; i++) if (ma[i] > mb[i]) above++;
    expect(above / n).toBeGreaterThan(0.85);
  });

  it('moving mean equals the brute-force window mean and keeps gaps', () => {
    const y = [1, 2, null, 4, 5, 6, NaN, 8];
    const m = movingMean(y, 3);
    expect(m).toEqual([1.5, 1.5, null, 4.5, 5, 5.5, null, 8]);
    const z = Float64Array.from({ length: 50 }, (_, i) => Math.cos(i));
    const mz = movingMean(z, 7);
    for (let i = 0; i < 50; i++) {
      let s = 0;
      let c = 0;
      for (let k = Math.max(0, i - 3); k <= Math.min(49, i + 3); k++) {
        s += z[k];
        c++;
      }
      expect(mz[i]).toBeCloseTo(s / c, 12);
    }
  });
});

describe('share link extras', () => {
  it('round-trips view, trace mode, sweep settings, baseline changes and extra fields', () => {
    const q = encodeExtras('preset=paper&plant.tip_mass=0.03', {
      view: 'analysis',
      traces: 'envelope',
      sweep: { sweep_n: '11', sweep_metric: 'overshoot', bogus: 'x' },
      baseline: [{ path: 'controller.outer_pole', new: 15 }, { path: 'controller.discretization', new: 'zoh' }],
      extra: [{ path: 'plant.stiffness', new: 2 }, { path: 'disturbances', new: [{ kind: 'tip_torque', start: 1, stop: null, value: 0.01 }] }],
    });
    const p = new URLSearchParams(q);
    expect(p.get('preset')).toBe('paper');
    expect(p.has('bogus')).toBe(false);
    const d = decodeExtras(`?${q}`);
    expect(d.view).toBe('analysis');
    expect(d.traces).toBe('envelope');
    expect(d.sweep).toEqual({ sweep_n: '11', sweep_metric: 'overshoot' });
    expect(d.baseline).toEqual([{ path: 'controller.outer_pole', new: 15 }, { path: 'controller.discretization', new: 'zoh' }]);
    expect(d.extra[1].new).toEqual([{ kind: 'tip_torque', start: 1, stop: null, value: 0.01 }]);
  });

  it('a pinned baseline equal to the run is still a baseline; none is null; junk is dropped', () => {
    expect(decodeExtras(`?${encodeExtras('', { baseline: [] })}`).baseline).toEqual([]);
    expect(decodeExtras('?preset=paper').baseline).toBeNull();
    const d = decodeExtras('?view=nope&traces=wild&b.__proto__..x=1&baseline=1&b.a.b=notjson');
    expect(d.view).toBeNull();
    expect(d.traces).toBeNull();
    expect(d.baseline).toEqual([{ path: 'a.b', new: 'notjson' }]);
  });
});
