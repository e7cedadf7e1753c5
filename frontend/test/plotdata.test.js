import { describe, it, expect } from 'vitest';
import { TIME_PLOTS, plotData, baselineOnGrid, idealOnGrid, limitLines } from '../src/plotdata.js';
import { RunBuffer, SIGNALS, snapshot } from '../src/runbuffer.js';
import { linspace, sweepColumns } from '../src/sweep.js';

function run(n, dt, f = (s, i) => i) {
  const b = new RunBuffer(n, dt);
  const c = { offset: 0 };
  for (const s of SIGNALS) c[s] = Array.from({ length: n }, (_, i) => (s === 't' ? i * dt : f(s, i)));
  b.append(c);
  return b;
}

describe('time plots', () => {
  it('show the paper figures 5-8', () => {
    expect(TIME_PLOTS.map((p) => p.key)).toEqual(['tip', 'error', 'voltage', 'motor', 'torque']);
    const motor = TIME_PLOTS.find((p) => p.key === 'motor').series.map((s) => s.signal);
    expect(motor).toEqual(expect.arrayContaining(['theta_m', 'theta_m_ref', 'theta_mr']));
  });

  it('x spans the whole run while the live series fill', () => {
    const cur = new RunBuffer(6, 0.1);
    cur.append({ offset: 0, t: [0, 0.1], theta_t: [1, 2], theta_t_ref: [1, 1], u: [0, 0], error: [0, 0], gamma: [0, 0], theta_m: [0, 0], theta_m_ref: [0, 0], theta_mr: [0, 0] });
    const spec = TIME_PLOTS[0];
    const d = plotData(spec, { current: cur, ideal: null, base: null, limit: null });
    expect(d).toHaveLength(1 + spec.series.length);
    expect(d[0].length).toBe(6);
    const live = spec.series.findIndex((s) => s.src === 'live' && s.signal === 'theta_t');
    expect(Array.from(d[live + 1])).toEqual([1, 2]);
    const base = spec.series.findIndex((s) => s.src === 'base');
    expect(d[base + 1].length).toBe(0);
    expect(plotData(spec, { current: null })[0].length).toBe(0);
  });

  it('overlays the ideal run only on the same grid', () => {
    const cur = run(5, 0.1);
    expect(idealOnGrid(run(5, 0.1), cur).theta_t.length).toBe(5);
    expect(idealOnGrid(run(6, 0.1), cur)).toBeNull();
    expect(idealOnGrid(null, cur)).toBeNull();
  });

  it('resamples a baseline from another grid', () => {
    const base = snapshot(run(3, 1, (s, i) => 10 * i)); // t = 0, 1, 2
    const cur = run(5, 0.5); // t = 0 .. 2
    const on = baselineOnGrid(base, cur);
    expect(Array.from(on.theta_t)).toEqual([0, 5, 10, 15, 20]);
    const longer = run(7, 0.5); // t up to 3: beyond the baseline -> gaps
    expect(baselineOnGrid(base, longer).theta_t.slice(5)).toEqual([null, null]);
    expect(baselineOnGrid(null, cur)).toBeNull();
  });

  it('draws the voltage limits', () => {
    const l = limitLines(3, 10);
    expect(Array.from(l.pos)).toEqual([10, 10, 10]);
    expect(Array.from(l.neg)).toEqual([-10, -10, -10]);
  });
});

describe('sweep', () => {
  it('spaces values and sorts results into stable / unstable columns', () => {
    expect(linspace(0.01, 0.05, 5)).toEqual([0.01, 0.02, 0.03, 0.04, 0.05]);
    expect(linspace(1, 2, 1)).toEqual([1]);
    const res = [
      { params: { 'plant.tip_mass': 0.05 }, metrics: { max_abs_error: 3, stable: false } },
      { params: { 'plant.tip_mass': 0.01 }, metrics: { max_abs_error: 1, stable: true } },
      { params: { 'plant.tip_mass': 0.03 }, metrics: { max_abs_error: null, stable: true } },
    ];
    const c = sweepColumns(res, 'plant.tip_mass', 'max_abs_error');
    expect(c.x).toEqual([0.01, 0.03, 0.05]);
    expect(c.stable).toEqual([1, null, null]);
    expect(c.unstable).toEqual([null, null, 3]);
    expect(c.nStable).toBe(2);
  });
});
