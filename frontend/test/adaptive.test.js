import { describe, it, expect } from 'vitest';
import {
  ADAPTIVE_PATHS,
  ADAPTIVE_SETTINGS,
  ENABLED_PATH,
  adaptiveFieldOf,
  checkSetting,
  compareSummary,
  estimateCaption,
  estimateOf,
  estimatePlotData,
  firstMove,
  isAdaptive,
  markerLabel,
  pairRuns,
  pctText,
  serverReason,
  withAdaptive,
} from '../src/adaptive.js';
import { ALL_PATHS } from '../src/controls.js';
import { DEFAULT_SCENARIO, buildScenario, clone, valuesFromScenario } from '../src/scenario.js';
import { decodeState, encodeState } from '../src/urlstate.js';

const def = (path) => ADAPTIVE_SETTINGS.find((d) => d.path === path);
// the bounds GET /api/v1/fields gives for these settings (flexarm_core/adaptive.py)
const MIN_WINDOW = { ge: 0.01, le: 10 };
const THRESHOLD = { gt: 0, le: 1 };

describe('adaptive settings', () => {
  it('are every adaptive field the page controls, and ride the share link', () => {
    expect(ADAPTIVE_PATHS).toEqual([ENABLED_PATH, ...ADAPTIVE_SETTINGS.map((d) => d.path)]);
    for (const p of ADAPTIVE_PATHS) expect(ALL_PATHS).toContain(p);
  });

  it('accept a value inside the API bounds', () => {
    expect(checkSetting(def('controller.adaptive.min_window'), '0.3', MIN_WINDOW, 0.25)).toEqual({ ok: true, value: 0.3, why: '' });
    expect(checkSetting(def('controller.adaptive.threshold'), '1', THRESHOLD, 0.5).ok).toBe(true);
  });

  it('reject one outside with a reason naming the field, its bounds and the value kept', () => {
    const r = checkSetting(def('controller.adaptive.min_window'), '0', MIN_WINDOW, 0.25);
    expect(r.ok).toBe(false);
    expect(r.why).toBe('Shortest window (controller.adaptive.min_window) must be ≥ 0.01 and ≤ 10 s; the last valid value (0.25 s) is used');
    const t = checkSetting(def('controller.adaptive.threshold'), '0', THRESHOLD, 0.5);
    expect(t.why).toContain('controller.adaptive.threshold');
    expect(t.why).toContain('> 0 and ≤ 1');
    expect(checkSetting(def('controller.adaptive.threshold'), '', THRESHOLD, 0.5).ok).toBe(false);
    expect(checkSetting(def('controller.adaptive.threshold'), 'abc', THRESHOLD, 0.5).ok).toBe(false);
  });

  it('find the adaptive field a rejection names, by field or by the start of the detail', () => {
    expect(adaptiveFieldOf({ field: 'scenario.controller.adaptive.max_window', detail: 'x' })).toBe('controller.adaptive.max_window');
    expect(adaptiveFieldOf({ detail: 'controller.adaptive.max_tip_mass: must be > min_tip_mass (0.005 kg), got 0.001' }))
      .toBe('controller.adaptive.max_tip_mass');
    expect(adaptiveFieldOf({ field: 'plant.tip_mass', detail: 'plant.tip_mass: must be > 0' })).toBe(null);
    expect(adaptiveFieldOf({ field: 'controller.adaptive.nope' })).toBe(null);
    expect(adaptiveFieldOf(null)).toBe(null);
    const msg = { detail: 'scenario.controller.adaptive.max_window: must be >= min_window (0.25 s), got 0.2' };
    expect(serverReason(msg, 'controller.adaptive.max_window')).toBe('controller.adaptive.max_window: must be >= min_window (0.25 s), got 0.2');
    expect(serverReason({ detail: 'must be > 0' }, 'controller.adaptive.blend')).toBe('controller.adaptive.blend: must be > 0');
  });

  it('round-trip the toggle and a setting through the share link', () => {
    const values = valuesFromScenario(DEFAULT_SCENARIO, ALL_PATHS);
    values[ENABLED_PATH] = true;
    values['controller.adaptive.blend'] = 0.2;
    const q = encodeState({ preset: 'paper', values }, DEFAULT_SCENARIO);
    const p = new URLSearchParams(q);
    expect(p.get(ENABLED_PATH)).toBe('1');
    const back = decodeState(q, DEFAULT_SCENARIO, ALL_PATHS).values;
    expect(back[ENABLED_PATH]).toBe(true);
    expect(back['controller.adaptive.blend']).toBe(0.2);
    const sc = buildScenario(DEFAULT_SCENARIO, back);
    expect(sc.controller.adaptive).toEqual({ ...DEFAULT_SCENARIO.controller.adaptive, enabled: true, blend: 0.2 });
    // off stays off (a boolean, not the string '0')
    values[ENABLED_PATH] = false;
    expect(decodeState(encodeState({ values }, DEFAULT_SCENARIO), DEFAULT_SCENARIO, ALL_PATHS).values[ENABLED_PATH]).toBe(false);
  });
});

describe('the two runs of a comparison', () => {
  it('are the scenario with the toggle on and off, the original untouched', () => {
    const sc = clone(DEFAULT_SCENARIO);
    const on = withAdaptive(sc, true);
    expect(isAdaptive(on)).toBe(true);
    expect(isAdaptive(sc)).toBe(false);
    expect(isAdaptive(withAdaptive(on, false))).toBe(false);
    expect({ ...on, controller: { ...on.controller, adaptive: { ...on.controller.adaptive, enabled: false } } }).toEqual(sc);
  });

  it('pair the streamed run with its twin by the toggle', () => {
    const a = { scenario: withAdaptive(DEFAULT_SCENARIO, true), name: 'a' };
    const f = { scenario: withAdaptive(DEFAULT_SCENARIO, false), name: 'f' };
    expect(pairRuns(a, f)).toEqual({ fixed: f, adaptive: a });
    expect(pairRuns(f, a)).toEqual({ fixed: f, adaptive: a });
  });

  it('summarise overshoot, settling and the tip-mass estimate side by side', () => {
    // the unknown_payload preset's two runs (POST /api/v1/simulate)
    const fixed = { overshoot: 19.470313786470616, settling_time: 2.262, tip_mass_estimate: null, omega0_estimate: null, identified_at: null };
    const adaptive = { overshoot: 0.017805588302599595, settling_time: 0.82, tip_mass_estimate: 0.08934165387492206, omega0_estimate: 8.423985973510664, identified_at: 0.756 };
    const { rows, text } = compareSummary(fixed, adaptive, 0.09);
    const row = (k) => rows.find((r) => r.key === k);
    expect(row('overshoot')).toMatchObject({ fixed: 19.470313786470616, adaptive: 0.017805588302599595, fixedText: '19.47', adaptiveText: '0.01781' });
    expect(row('tip_mass_estimate')).toMatchObject({ fixedText: '—', adaptiveText: '0.08934' });
    expect(row('settling_time').fixedText).toBe('2.262');
    expect(compareSummary({ settling_time: null }, {}, 0.09).rows.find((r) => r.key === 'settling_time').fixedText).toBe('never');
    expect(text).toBe('Overshoot 19.5 % with the fixed design against 0.0178 % adaptive. The tip really carries 0.09 kg.');
  });
});

describe('the estimate', () => {
  // omega0_hat as the kernel writes it: NaN until declared, then the frozen estimate
  const n = 10;
  const t = Float64Array.from({ length: n }, (_, i) => i * 0.002);
  const hat = new Float64Array(n).fill(NaN);
  for (let i = 6; i < n; i++) hat[i] = 8.424;

  it('is found where it is first defined', () => {
    expect(estimateOf(hat)).toEqual({ index: 6, first: 8.424, last: 8.424 });
    expect(estimateOf(hat, 6)).toEqual({ index: -1, first: NaN, last: NaN }); // not received yet
    expect(estimateOf(new Float64Array(4).fill(NaN)).index).toBe(-1);
  });

  it('is plotted null until identified, beside the constant true and design ω0', () => {
    const [x, est, tru, des] = estimatePlotData(t, hat, 8, 8.3931, 14.5373);
    expect(x).toEqual(Array.from(t));
    expect(est).toEqual([null, null, null, null, null, null, 8.424, 8.424, null, null]);
    expect(tru).toEqual(new Array(n).fill(8.3931));
    expect(des).toEqual(new Array(n).fill(14.5373));
    expect(estimatePlotData(t, hat, n, undefined, null)[2]).toEqual(new Array(n).fill(null));
  });

  const preset = () => {
    const sc = withAdaptive(DEFAULT_SCENARIO, true);
    sc.plant.tip_mass = 0.09;
    return sc;
  };
  const design = { true_omega0: 8.393118874676114, omega0: 14.53730832490435 };

  it('says when it was identified and how close it is to the true ω0', () => {
    const m = { identified_at: 0.756, omega0_estimate: 8.423985973510664, tip_mass_estimate: 0.08934165387492206 };
    const c = estimateCaption(preset(), m, design);
    expect(c.kind).toBe('identified');
    // (8.42399 - 8.39312) / 8.39312 = +0.368 %
    expect(c.text).toContain('Identified at t = 0.756 s (0.256 s into the move)');
    expect(c.text).toContain('ω̂0 = 8.424 rad/s against the true 8.3931 rad/s (+0.37 %)');
    expect(c.text).toContain('a tip mass of 0.08934 kg');
    expect(markerLabel(0.756)).toBe('identified at 0.756 s');
    expect(pctText(-8e-4)).toBe('within 0.01 %');
    expect(pctText(-1.234)).toBe('−1.23 %');
    expect(markerLabel(null)).toBe('');
  });

  it('says the design was kept, and why, when nothing excites the arm', () => {
    const none = { identified_at: null, omega0_estimate: null, tip_mass_estimate: null };
    const still = preset();
    still.reference.moves = [];
    const c = estimateCaption(still, none, design);
    expect(c.kind).toBe('kept');
    expect(c.text).toContain('The controller kept its design (ω0 = 14.54 rad/s for 0.03 kg)');
    expect(c.text).toContain('no excitation — the reference has no move');
    const zero = preset();
    zero.reference.moves[0].to = 0;
    expect(firstMove(zero)).toEqual({ start: 0.5, amplitude: 0 });
    expect(estimateCaption(zero, none, design).text).toContain('the move goes nowhere (0 rad)');
    const small = preset();
    small.reference.moves[0].to = 1e-4;
    expect(estimateCaption(small, none, design).text).toContain('within 1 s of its start the estimator’s denominator never became well conditioned');
  });

  it('says nothing for a fixed controller and waits while the run streams', () => {
    expect(estimateCaption(DEFAULT_SCENARIO, {}, design)).toEqual({ kind: 'off', text: '' });
    expect(estimateCaption(preset(), null, design).kind).toBe('running');
  });
});
