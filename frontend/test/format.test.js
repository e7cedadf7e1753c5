import { describe, it, expect } from 'vitest';
import { fmtCoef, fmtPoly, fmtTf, fmtNum, fmtMetric, metricDelta, METRIC_DEFS, fmtPole, gmDb, tickLabel } from '../src/format.js';

const M = '\u2212';
const def = (k) => METRIC_DEFS.find((d) => d.key === k);

describe('controllers as the paper writes them', () => {
  // /api/v1/design at the paper's defaults (a = 12, p = 110)
  const outer = { num: [1.0441640378548893, -27.823343848580443], den: [1.0, 36.0] };
  const inner = { num: [1082.2271678103557, 87085.42857142858, 2394849.285714286], den: [1.0, 424.8471615720524, 0.0] };

  it('(29) outer loop', () => {
    expect(fmtTf(outer)).toBe(`(1.044 s ${M} 27.82)/(s + 36)`);
  });

  it('(31) inner loop', () => {
    expect(fmtTf(inner)).toBe('(1.08e3 s² + 8.71e4 s + 2.39e6)/(s (s + 424.85))');
  });

  it('coefficients', () => {
    expect(fmtCoef(0.00473186)).toBe(`4.73e${M}3`);
    expect(fmtCoef(0.01635714)).toBe('0.01636');
    expect(fmtCoef(0.2478571)).toBe('0.2479');
    expect(fmtCoef(-27.8233)).toBe(`${M}27.82`);
    expect(fmtCoef(0)).toBe('0');
  });

  it('polynomials', () => {
    expect(fmtPoly([1, 0])).toBe('s');
    expect(fmtPoly([2, 0, 0])).toBe('2 s²');
    expect(fmtPoly([1, 0, 4])).toBe('s² + 4');
    expect(fmtPoly([-1, 3])).toBe(`${M}s + 3`);
    expect(fmtPoly([5])).toBe('5');
    expect(fmtPoly([0, 0, 1, 2])).toBe('s + 2');
    expect(fmtTf({ num: [5], den: [1, 0] })).toBe('5/s');
    expect(fmtTf(null)).toBe('—');
  });
});

describe('numbers and metrics', () => {
  it('fmtNum', () => {
    expect(fmtNum(0.000242904)).toBe(`2.43e${M}4`);
    expect(fmtNum(0.70540392)).toBe('0.7054');
    expect(fmtNum(10)).toBe('10');
    expect(fmtNum(-1.5)).toBe(`${M}1.5`);
    expect(fmtNum(null)).toBe('—');
    expect(fmtNum(Infinity)).toBe('∞');
    expect(fmtNum(true)).toBe('yes');
  });

  it('fmtMetric', () => {
    expect(fmtMetric(def('settling_time'), null)).toBe('never');
    expect(fmtMetric(def('stable'), false)).toBe('no');
    expect(fmtMetric(def('saturated_fraction'), 0.1892)).toBe('18.9');
    expect(fmtMetric(def('spectral_radius'), 0.97916)).toBe('0.9792');
  });

  it('metricDelta: lower is better', () => {
    const d = metricDelta(def('max_abs_error'), 0.2, 0.1);
    expect(d.cls).toBe('worse');
    expect(d.text).toBe('+0.1 (+100 %)');
    const e = metricDelta(def('max_abs_error'), 0.05, 0.1);
    expect(e.cls).toBe('better');
    expect(e.text).toBe(`${M}0.05 (${M}50 %)`);
    expect(metricDelta(def('rms_error'), 0.1, 0.1).text).toBe('=');
    expect(metricDelta(def('saturated_fraction'), 0.2, 0.1).text).toBe('+10 (+100 %)');
  });

  it('metricDelta: flags and missing values', () => {
    expect(metricDelta(def('stable'), false, true)).toEqual({ text: 'was yes', cls: 'worse' });
    expect(metricDelta(def('stable'), true, false).cls).toBe('better');
    expect(metricDelta(def('diverged'), false, true).cls).toBe('better');
    expect(metricDelta(def('stable'), true, true).text).toBe('=');
    expect(metricDelta(def('settling_time'), 0.8, null).text).toBe('was never');
    expect(metricDelta(def('settling_time'), null, null).text).toBe('=');
  });

  it('poles, margins, ticks', () => {
    expect(fmtPole([-12, 0])).toBe(`${M}12`);
    expect(fmtPole([-63.2, -30.1])).toBe(`${M}63.2 ${M} 30.1j`);
    expect(gmDb(10)).toBeCloseTo(20);
    expect(gmDb(null)).toBeNull();
    expect(tickLabel(0.0002)).toBe(`2e${M}4`);
    expect(tickLabel(0.25)).toBe('0.25');
    expect(tickLabel(-10)).toBe(`${M}10`);
    expect(tickLabel(0)).toBe('0');
  });
});
