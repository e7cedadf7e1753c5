import { describe, it, expect } from 'vitest';
import { runFileStem } from '../src/csv.js';

// the CSV's content: test/craftdata.test.js
describe('buildCsv', () => {
  it('names files after the design', () => {
    expect(runFileStem({ controller: { outer_pole: 12, inner_pole: 110 }, plant: { tip_mass: 0.03 } })).toBe('flexarm_a12_p110_m0.03');
    expect(runFileStem(null)).toBe('flexarm');
  });
});
