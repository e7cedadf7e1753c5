import { describe, it, expect } from 'vitest';
import { RunBuffer, SIGNALS, bufferFromResponse, snapshot, resample, sameGrid } from '../src/runbuffer.js';

function chunk(offset, len, f = (s, i) => i + (s === 't' ? 0 : 0.5)) {
  const c = { type: 'chunk', id: 'r', offset };
  for (const s of SIGNALS) c[s] = Array.from({ length: len }, (_, k) => f(s, offset + k));
  return c;
}

describe('RunBuffer', () => {
  it('preallocates one Float64Array per signal and the time grid', () => {
    const b = new RunBuffer(5, 0.002);
    for (const s of SIGNALS) {
      expect(b.data[s]).toBeInstanceOf(Float64Array);
      expect(b.data[s].length).toBe(5);
    }
    expect(Array.from(b.data.t)).toEqual([0, 0.002, 0.004, 0.006, 0.008]);
    expect(b.filled).toBe(0);
    expect(b.view('theta_t').length).toBe(0);
  });

  it('assembles chunks at their offsets, in any order', () => {
    const b = new RunBuffer(10, 1);
    b.append(chunk(4, 4));
    expect(b.filled).toBe(0);
    expect(b.received).toBe(4);
    b.append(chunk(0, 4));
    expect(b.filled).toBe(8);
    b.append(chunk(8, 4)); // longer than what is left: clipped
    expect(b.filled).toBe(10);
    expect(b.complete).toBe(true);
    expect(Array.from(b.data.u)).toEqual([0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5, 9.5]);
    expect(b.view('u')).toBeInstanceOf(Float64Array);
    expect(b.view('u').length).toBe(10);
    // a repeated chunk does not count twice
    b.append(chunk(0, 2));
    expect(b.received).toBe(10);
  });

  it('ignores chunks outside the run', () => {
    const b = new RunBuffer(3, 1);
    b.append(chunk(7, 2));
    b.append(chunk(-1, 2));
    expect(b.received).toBe(0);
  });

  it('turns nulls (non-finite values) into gaps', () => {
    const b = new RunBuffer(3, 1);
    b.append({ offset: 0, t: [0, 1, 2], theta_t: [0.1, null, 0.3], u: [1, 2, 3] });
    expect(b.hasGaps).toBe(true);
    expect(Number.isNaN(b.data.theta_t[1])).toBe(true);
    expect(b.view('theta_t')).toEqual([0.1, null, 0.3]);
  });

  it('validates the sample count', () => {
    expect(() => new RunBuffer(-1, 1)).toThrow();
    expect(() => new RunBuffer(1.5, 1)).toThrow();
  });

  it('builds from a /simulate response and snapshots', () => {
    const resp = { metrics: { max_abs_error: 1 } };
    for (const s of SIGNALS) resp[s] = [0, 0.002, 0.004].map((v, i) => (s === 't' ? v : i * 10));
    const b = bufferFromResponse(resp);
    expect(b.n).toBe(3);
    expect(b.dt).toBeCloseTo(0.002);
    expect(b.done).toBe(true);
    expect(b.metrics.max_abs_error).toBe(1);
    const s = snapshot(b);
    b.data.theta_t[0] = 99;
    expect(s.data.theta_t[0]).toBe(0);
    expect(s.filled).toBe(3);
    expect(sameGrid(s, b)).toBe(true);
    expect(sameGrid(s, new RunBuffer(3, 0.001))).toBe(false);
  });
});

describe('resample', () => {
  it('interpolates linearly, NaN outside the data', () => {
    const out = resample([0, 1, 2], [0, 10, 20], new Float64Array([0, 0.5, 1.5, 2, 3]));
    expect(out[0]).toBe(0);
    expect(out[1]).toBeCloseTo(5);
    expect(out[2]).toBeCloseTo(15);
    expect(out[3]).toBeCloseTo(20);
    expect(Number.isNaN(out[4])).toBe(true);
    expect(Array.from(resample([], [], [1])).every(Number.isNaN)).toBe(true);
  });
});
