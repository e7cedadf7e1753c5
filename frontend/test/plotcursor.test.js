import { describe, it, expect } from 'vitest';
import { cursorStep, cursorTime } from '../src/plotcursor.js';

describe('keyboard time cursor', () => {
  it('steps 1 % of the run per arrow, one sample with Shift, 10 % per page', () => {
    const n = 1501;
    expect(cursorStep('ArrowRight', null, n)).toBe(0); // the first key puts the cursor on
    expect(cursorStep('ArrowRight', 0, n)).toBe(15);
    expect(cursorStep('ArrowLeft', 600, n)).toBe(585);
    expect(cursorStep('ArrowRight', 600, n, { shift: true })).toBe(601);
    expect(cursorStep('PageUp', 600, n)).toBe(750);
    expect(cursorStep('PageDown', 600, n)).toBe(450);
    expect(cursorStep('Home', 600, n)).toBe(0);
    expect(cursorStep('End', 0, n)).toBe(1500);
  });

  it('clamps to the run and ignores other keys', () => {
    expect(cursorStep('ArrowRight', 1499, 1501)).toBe(1500);
    expect(cursorStep('ArrowLeft', 3, 1501)).toBe(0);
    expect(cursorStep('PageDown', 10, 1501)).toBe(0);
    expect(cursorStep('a', 10, 1501)).toBe(null);
    expect(cursorStep('ArrowRight', 0, 0)).toBe(null);
    expect(cursorStep('ArrowRight', 0, 50)).toBe(1); // a short run: at least one sample
  });

  it("reads the time under uPlot's cursor", () => {
    const t = Float64Array.from([0, 0.002, 0.004]);
    expect(cursorTime({ cursor: { idx: 2 }, data: [t] })).toBe(0.004);
    expect(cursorTime({ cursor: { idx: null }, data: [t] })).toBe(null);
    expect(cursorTime({ cursor: { idx: 5 }, data: [t] })).toBe(null);
    expect(cursorTime({ cursor: { idx: 0 }, data: [] })).toBe(null);
  });
});
