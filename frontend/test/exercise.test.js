import { describe, expect, it } from 'vitest';
import { evaluate, holds, lockedControls, lockedDiffs, leafPaths } from '../src/exercisecheck.js';
import { checkName, deleteDesign, listDesigns, saveDesign, scenarioFromImport } from '../src/exercisestore.js';
import { DEFAULT_SCENARIO, clone } from '../src/scenario.js';

class MemStorage {
  constructor() { this.m = new Map(); }
  getItem(k) { return this.m.has(k) ? this.m.get(k) : null; }
  setItem(k, v) { this.m.set(k, String(v)); }
}

describe('criteria', () => {
  it('follows the server rules', () => {
    expect(holds({ op: '<=', value: 5 }, 5)).toBe(true);
    expect(holds({ op: '<=', value: 5 }, 5.0001)).toBe(false);
    expect(holds({ op: '>=', value: 1 }, 1)).toBe(true);
    expect(holds({ op: '<=', value: 2 }, null)).toBe(false);
    expect(holds({ op: '==', value: true }, true)).toBe(true);
    expect(holds({ op: '==', value: 0 }, false)).toBe(false);
  });
  it('evaluates every criterion, pending without metrics', () => {
    const crit = [{ metric: 'overshoot', op: '<=', value: 5 }, { metric: 'stable', op: '==', value: true }];
    expect(evaluate(crit, null).map((c) => c.passed)).toEqual([null, null]);
    expect(evaluate(crit, { overshoot: 19.4, stable: true }).map((c) => c.passed)).toEqual([false, true]);
    expect(evaluate(crit, { overshoot: 3.3, stable: true })[0]).toMatchObject({ value: 3.3, target: 5, passed: true });
  });
});

describe('locks', () => {
  const ex = { base: clone(DEFAULT_SCENARIO), free: ['controller.outer_pole'] };
  it('locks every control outside free', () => {
    expect(lockedControls(ex, ['controller.outer_pole', 'plant.tip_mass'])).toEqual(['plant.tip_mass']);
    expect(lockedControls(null, ['plant.tip_mass'])).toEqual([]);
  });
  it('finds changed locked leaves, moves count included', () => {
    const sc = clone(DEFAULT_SCENARIO);
    sc.controller.outer_pole = 20;
    expect(lockedDiffs(ex, sc)).toEqual([]);
    sc.plant.tip_mass = 0.09;
    sc.reference.moves.push({ to: 0, start: 2, duration: 0.5 });
    expect(lockedDiffs(ex, sc)).toEqual(['plant.tip_mass', 'reference.moves', 'reference.moves.1.duration', 'reference.moves.1.start', 'reference.moves.1.to']);
    expect(leafPaths({ a: { b: 1 }, c: [{ d: 2 }] })).toEqual(['a.b', 'c', 'c.0.d']);
  });
});

describe('browser storage', () => {
  it('checks names as the server does', () => {
    expect(checkName('  Ann ')).toEqual({ name: 'Ann' });
    expect(checkName('   ').error).toBeTruthy();
    expect(checkName('x'.repeat(81)).error).toMatch(/80/);
    expect(checkName('<b>Bo</b>')).toEqual({ name: '<b>Bo</b>' });
  });
  it('saves, replaces, lists and deletes named designs', () => {
    const s = new MemStorage();
    expect(saveDesign(s, '', {}).ok).toBe(false);
    saveDesign(s, 'fast', { controller: { outer_pole: 20 } }, { now: 1 });
    saveDesign(s, 'slow', { controller: { outer_pole: 6 } }, { now: 2 });
    saveDesign(s, 'fast', { controller: { outer_pole: 25 } }, { now: 3 });
    const list = listDesigns(s);
    expect(list.map((d) => d.name)).toEqual(['fast', 'slow']);
    expect(list[0].scenario.controller.outer_pole).toBe(25);
    expect(deleteDesign(s, 'fast').map((d) => d.name)).toEqual(['slow']);
    s.setItem('flexarm.designs', '{broken');
    expect(listDesigns(s)).toEqual([]);
  });
  it('imports a bare scenario or an exported run', () => {
    expect(scenarioFromImport('{"plant": {"tip_mass": 0.09}}').scenario.plant.tip_mass).toBe(0.09);
    const run = scenarioFromImport('{"scenario": {"duration": 4}, "exercise": "windup", "metrics": {}}');
    expect(run).toEqual({ scenario: { duration: 4 }, exercise: 'windup' });
    expect(scenarioFromImport('nope').error).toMatch(/JSON/);
    expect(scenarioFromImport('[1]').error).toBeTruthy();
    expect(scenarioFromImport('{"plant": {}, "evil": 1}').error).toMatch(/evil/);
  });
});
