import { describe, it, expect } from 'vitest';
import { encodeState, decodeState, presetFromQuery } from '../src/urlstate.js';
import { DEFAULT_SCENARIO, valuesFromScenario, buildScenario } from '../src/scenario.js';
import { ALL_PATHS } from '../src/controls.js';

const base = DEFAULT_SCENARIO;

describe('URL state', () => {
  it('encodes every control', () => {
    const values = valuesFromScenario(base, ALL_PATHS);
    const p = new URLSearchParams(encodeState({ preset: 'paper', values }, base));
    expect(p.get('preset')).toBe('paper');
    for (const path of ALL_PATHS) expect(p.has(path)).toBe(true);
    expect(p.get('sensors.encoder_resolution')).toBe('0.00007');
    expect(p.get('controller.discretization')).toBe('tustin');
    expect(p.get('controller.anti_windup')).toBe('0');
    expect(p.has('lock')).toBe(false);
  });

  it('can encode only what differs from the preset', () => {
    const values = valuesFromScenario(base, ALL_PATHS);
    expect(encodeState({ preset: 'paper', values }, base, { minimal: true })).toBe('preset=paper');
    values['plant.tip_mass'] = 0.061;
    values['controller.anti_windup'] = true;
    const q = encodeState({ preset: 'paper', values, lockMass: true }, base, { minimal: true });
    const p = new URLSearchParams(q);
    expect(p.get('plant.tip_mass')).toBe('0.061');
    expect(p.get('controller.anti_windup')).toBe('1');
    expect(p.get('lock')).toBe('1');
    expect(p.has('controller.outer_pole')).toBe(false);
  });

  it('round-trips every control', () => {
    const values = valuesFromScenario(base, ALL_PATHS);
    Object.assign(values, {
      'controller.outer_pole': 17.5, 'controller.inner_pole': 250, 'controller.design_tip_mass': 0.045, 'plant.tip_mass': 0.08,
      'plant.coulomb_friction': 0.05, 'sensors.torque_noise': 0.002, 'sensors.encoder_resolution': 0.00012,
      'reference.moves.0.to': -1.25, 'reference.moves.0.duration': 0.4, duration: 5.5, sample_time: 0.001, 'plant.voltage_limit': 12,
      'controller.discretization': 'zoh', 'controller.anti_windup': true,
    });
    const q = encodeState({ preset: 'heavy_payload', values, lockMass: false }, base);
    expect(presetFromQuery(`?${q}`)).toBe('heavy_payload');
    const dec = decodeState(`?${q}`, base, ALL_PATHS);
    expect(dec.preset).toBe('heavy_payload');
    expect(dec.lockMass).toBe(false);
    expect({ ...valuesFromScenario(base, ALL_PATHS), ...dec.values }).toEqual(values);
    expect(buildScenario(base, dec.values).controller.discretization).toBe('zoh');
  });

  it('drops garbage and unknown keys', () => {
    const dec = decodeState('?plant.tip_mass=abc&controller.outer_pole=&duration=Infinity&evil=1&sample_time=0.004&controller.anti_windup=false', base, ALL_PATHS);
    expect(dec.values).toEqual({ sample_time: 0.004, 'controller.anti_windup': false });
    expect(dec.preset).toBeNull();
  });

  it('survives URL encoding of the dotted keys', () => {
    const values = { ...valuesFromScenario(base, ALL_PATHS), 'reference.moves.0.to': 2 };
    const url = new URL(`http://x/?${encodeState({ preset: 'paper', values }, base)}`);
    expect(decodeState(url.search, base, ALL_PATHS).values['reference.moves.0.to']).toBe(2);
  });
});
