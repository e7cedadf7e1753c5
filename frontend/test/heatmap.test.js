import { describe, expect, it } from 'vitest';
import { axisExtent, boundarySegments, cellIndex, colorAt, colorScale, scalePos } from '../src/heatmap.js';
import { groupPoles } from '../src/polemap.js';
import { honestWarnings } from '../src/honest.js';
import { nyquistWindow } from '../src/nyquist.js';

describe('heatmap helpers', () => {
  it('maps values to cells of evenly spaced centres', () => {
    const xs = [2, 4, 6, 8];
    expect(axisExtent(xs)).toEqual({ lo: 1, hi: 9, step: 2 });
    expect(cellIndex(xs, 1)).toBe(0);
    expect(cellIndex(xs, 4.9)).toBe(1);
    expect(cellIndex(xs, 5.1)).toBe(2);
    expect(cellIndex(xs, 9)).toBe(3);
    expect(cellIndex(xs, 9.01)).toBe(-1);
    expect(cellIndex(xs, 0.5)).toBe(-1);
  });

  it('uses a log scale only for positive values spanning decades', () => {
    expect(colorScale([[1e-5, 1e-2], [null, 3e-1]])).toEqual({ min: 1e-5, max: 3e-1, log: true });
    expect(colorScale([[0, 5], [10, NaN]])).toEqual({ min: 0, max: 10, log: false });
    const s = colorScale([[1, 100, 10000]]);
    expect(scalePos(s, 100)).toBeCloseTo(0.5, 12);
    expect(scalePos(s, null)).toBeNull();
    expect(colorAt(0)).toEqual([68, 1, 84]);
    expect(colorAt(1)).toEqual([253, 231, 37]);
  });

  it('draws the stability boundary on the edges between stable and unstable cells', () => {
    // rows are y (bottom to top); the top row is unstable, plus one cell on the right
    const stable = [
      [true, true, false],
      [false, false, false],
    ];
    const segs = boundarySegments(stable).map((s) => s.join(','));
    expect(segs.sort()).toEqual(['0,1,1,1', '1,1,2,1', '2,0,2,1'].sort());
    expect(boundarySegments([[true, true], [true, true]])).toEqual([]);
  });
});

describe('poles and warnings', () => {
  it('groups repeated poles', () => {
    const g = groupPoles([[-12, 0], [-12, 0], [-12, 0], [-110, 0], [-5, 3], [-5, -3]]);
    expect(g.map((x) => x.count)).toEqual([3, 1, 1, 1]);
  });

  it('warns when the run does not settle or leaves the beam model', () => {
    const ok = { model_valid: true, max_deflection: 0.02, settle_after_move: 0.3, final_error: 1e-4 };
    expect(honestWarnings(ok, 0.1)).toEqual([]);
    const w = honestWarnings({ model_valid: false, max_deflection: 1.6, settle_after_move: null, final_error: 0.2, residual_vibration: 0.4 }, 0.1);
    expect(w.map((x) => x.key)).toEqual(['model', 'unsettled']);
    expect(w[0].text).toContain('0.1 rad');
    expect(honestWarnings({ diverged: true, model_valid: false, max_deflection: 9 }, 0.1)).toEqual([]);
  });

  it('frames the Nyquist view around −1', () => {
    const win = nyquistWindow([-0.8, -1.5, 40], [-0.6, -1.0, -3]);
    expect(win.cx).toBe(-0.5);
    expect(win.r).toBeGreaterThan(1.6);
    expect(win.r).toBeLessThanOrEqual(2.5);
  });
});
