import { describe, it, expect } from 'vitest';
import { buildCsv, runFileStem } from '../src/csv.js';
import { RunBuffer, SIGNALS } from '../src/runbuffer.js';

describe('buildCsv', () => {
  it('has a SPEC-ordered header and one row per received sample', () => {
    const b = new RunBuffer(4, 0.5);
    const c = { offset: 0 };
    for (const [j, s] of SIGNALS.entries()) c[s] = [0, 1, 2].map((i) => (s === 't' ? i * 0.5 : i + j / 10));
    b.append(c);
    const lines = buildCsv(b).trimEnd().split('\n');
    expect(lines[0]).toBe('t,theta_t_ref,theta_t,theta_m_ref,theta_mr,theta_m,error,u,gamma');
    expect(lines).toHaveLength(1 + 3); // only what arrived
    expect(lines[2].split(',').map(Number)).toEqual([0.5, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8]);
  });

  it('keeps full precision and leaves non-finite cells empty', () => {
    const b = new RunBuffer(1, 1);
    b.append({ offset: 0, t: [0], theta_t: [0.1 + 0.2], u: [null] });
    const row = buildCsv(b).trimEnd().split('\n')[1].split(',');
    expect(Number(row[2])).toBe(0.1 + 0.2);
    expect(row[7]).toBe('');
  });

  it('names files after the design', () => {
    expect(runFileStem({ controller: { outer_pole: 12, inner_pole: 110 }, plant: { tip_mass: 0.03 } })).toBe('flexarm_a12_p110_m0.03');
    expect(runFileStem(null)).toBe('flexarm');
  });
});
