import { describe, it, expect } from 'vitest';
import { DEFAULT_SCENARIO, buildScenario, getPath, setPath, idealScenario, sampleCount, valuesFromScenario, clone } from '../src/scenario.js';
import { ALL_PATHS, NUMERIC_PATHS, CONTROLS, withinBounds, stepDecimals } from '../src/controls.js';

describe('paths', () => {
  it('reads and writes dotted paths, including array indices', () => {
    const sc = clone(DEFAULT_SCENARIO);
    expect(getPath(sc, 'plant.tip_mass')).toBe(0.03);
    expect(getPath(sc, 'reference.moves.0.to')).toBe(1);
    expect(getPath(sc, 'nope.deeper')).toBeUndefined();
    setPath(sc, 'reference.moves.0.duration', 0.3);
    expect(sc.reference.moves[0].duration).toBe(0.3);
    const empty = {};
    setPath(empty, 'reference.moves.0.to', 2);
    expect(Array.isArray(empty.reference.moves)).toBe(true);
    expect(empty.reference.moves[0].to).toBe(2);
  });
});

describe('buildScenario', () => {
  it('writes every control over the base without touching it', () => {
    const base = clone(DEFAULT_SCENARIO);
    const sc = buildScenario(base, { 'plant.tip_mass': 0.06, 'controller.outer_pole': 20, 'reference.moves.0.to': -0.5, duration: 4 });
    expect(sc.plant.tip_mass).toBe(0.06);
    expect(sc.controller.outer_pole).toBe(20);
    expect(sc.reference.moves[0]).toEqual({ to: -0.5, start: 0.5, duration: 1 });
    expect(sc.duration).toBe(4);
    expect(base.plant.tip_mass).toBe(0.03);
    // fields the page has no control for stay as in the base
    expect(sc.plant.stiffness).toBe(1.585);
    expect(sc.sensors.seed).toBe(0);
  });

  it('locks the design mass to the true one', () => {
    const sc = buildScenario(DEFAULT_SCENARIO, { 'plant.tip_mass': 0.09, 'controller.design_tip_mass': 0.03 }, { lockMass: true });
    expect(sc.controller.design_tip_mass).toBe(0.09);
  });

  it('skips non-finite values and keeps a reference', () => {
    const sc = buildScenario({ ...clone(DEFAULT_SCENARIO), reference: undefined }, { 'plant.tip_mass': NaN, 'controller.inner_pole': null });
    expect(sc.plant.tip_mass).toBe(0.03);
    expect(sc.controller.inner_pole).toBe(110);
    expect(sc.reference.moves.length).toBe(1);
  });

  it('keeps no move at all (SPEC 8: the arm held while loads act)', () => {
    const sc = buildScenario({ ...clone(DEFAULT_SCENARIO), reference: { moves: [] } }, { 'reference.moves.0.to': 1, 'plant.tip_mass': 0.05 });
    expect(sc.reference.moves).toEqual([]);
    expect(sc.plant.tip_mass).toBe(0.05);
  });

  it('keeps extra moves of a preset and edits only the first', () => {
    const base = clone(DEFAULT_SCENARIO);
    base.reference.moves.push({ to: 0, start: 2, duration: 1 });
    const sc = buildScenario(base, { 'reference.moves.0.to': 2 });
    expect(sc.reference.moves).toHaveLength(2);
    expect(sc.reference.moves[0].to).toBe(2);
    expect(sc.reference.moves[1].to).toBe(0);
  });

  it('round-trips through valuesFromScenario', () => {
    const vals = valuesFromScenario(DEFAULT_SCENARIO, ALL_PATHS);
    expect(vals['controller.discretization']).toBe('tustin');
    expect(vals['controller.anti_windup']).toBe(false);
    expect(buildScenario(DEFAULT_SCENARIO, vals)).toEqual(JSON.parse(JSON.stringify(DEFAULT_SCENARIO)));
  });
});

describe('idealScenario', () => {
  it('removes friction and sensor imperfections only', () => {
    const sc = buildScenario(DEFAULT_SCENARIO, { 'sensors.torque_noise': 0.01, 'plant.coulomb_friction': 0.08, 'plant.tip_mass': 0.05 });
    const id = idealScenario(sc);
    expect(id.plant.coulomb_friction).toBe(0);
    expect(id.sensors.encoder_resolution).toBe(0);
    expect(id.sensors.torque_noise).toBe(0);
    expect(id.plant.tip_mass).toBe(0.05);
    expect(sc.plant.coulomb_friction).toBe(0.08);
  });
});

describe('controls', () => {
  it('covers the fields the brief asks for, each once', () => {
    const want = ['controller.outer_pole', 'controller.inner_pole', 'controller.design_tip_mass', 'plant.tip_mass', 'plant.coulomb_friction',
      'sensors.torque_noise', 'sensors.encoder_resolution', 'reference.moves.0.to', 'reference.moves.0.duration', 'duration', 'sample_time', 'plant.voltage_limit',
      'plant.beam_mass', 'plant.modes', 'plant.damping_ratio'];
    expect([...NUMERIC_PATHS].sort()).toEqual([...want].sort());
    for (const c of CONTROLS) {
      expect(c.min).toBeLessThan(c.max);
      const d = getPath(DEFAULT_SCENARIO, c.path);
      expect(d).toBeGreaterThanOrEqual(c.min);
      expect(d).toBeLessThanOrEqual(c.max);
    }
  });

  it('checks API bounds', () => {
    expect(withinBounds(0.03, { gt: 0, le: 100 })).toBe(true);
    expect(withinBounds(0, { gt: 0 })).toBe(false);
    expect(withinBounds(0, { ge: 0 })).toBe(true);
    expect(withinBounds(101, { le: 100 })).toBe(false);
    expect(withinBounds(5, { lt: 5 })).toBe(false);
    expect(withinBounds(NaN, {})).toBe(false);
    expect(stepDecimals(0.0001)).toBe(4);
    expect(stepDecimals(1e-5)).toBe(5);
    expect(stepDecimals(1)).toBe(0);
  });

  it('counts samples like the core', () => {
    expect(sampleCount(DEFAULT_SCENARIO)).toBe(1501);
    expect(sampleCount({ duration: 1, sample_time: 0.001 })).toBe(1001);
    expect(sampleCount({ duration: 0.3, sample_time: 0.1 })).toBe(4);
  });
});
